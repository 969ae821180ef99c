#include "core/image/illumination_invariant.h"

#include <array>
#include <cmath>

namespace dub4 {

void illumination_invariant(ConstImageU8 rgb, ImageF32 out, const InvariantConfig& cfg) {
  // log of every 8-bit value once; the per-pixel work is then three lookups.
  std::array<float, 256> lut;
  for (int i = 0; i < 256; ++i) lut[i] = std::log(float(i) + cfg.floor);
  const float a = float(cfg.alpha), b = float(1.0 - cfg.alpha);
  for (int y = 0; y < rgb.height; ++y) {
    const std::uint8_t* src = rgb.row(y);
    float* dst = out.row(y);
    for (int x = 0; x < rgb.width; ++x) {
      const std::uint8_t* p = src + x * rgb.channels;
      dst[x] = lut[p[cfg.channel_mid]] - a * lut[p[cfg.channel_short]] - b * lut[p[cfg.channel_long]];
    }
  }
}

InvariantTables make_invariant_tables(const InvariantConfig& cfg, float gain) {
  InvariantTables t;
  const double a = cfg.alpha, b = 1.0 - cfg.alpha, s = double(gain) * 256.0;
  for (int i = 0; i < 256; ++i) {
    const double l = std::log(double(i) + double(cfg.floor));
    t.mid[i] = std::int32_t(std::lround(s * l));
    t.shortw[i] = std::int32_t(std::lround(s * a * l));
    t.longw[i] = std::int32_t(std::lround(s * b * l));
  }
  return t;
}

bool illumination_invariant_u8(ConstImageU8 rgb, ImageU8 out, const InvariantConfig& cfg, const InvariantTables& t) {
  if (rgb.channels != 3 || out.channels != 1 || rgb.width != out.width || rgb.height != out.height) return false;
  constexpr std::int32_t kOffset = 128 * 256 + 128;  // 128 grey, + 0.5 to round
  for (int y = 0; y < rgb.height; ++y) {
    const std::uint8_t* src = rgb.row(y);
    std::uint8_t* dst = out.row(y);
    for (int x = 0; x < rgb.width; ++x) {
      const std::uint8_t* p = src + 3 * x;
      const std::int32_t v =
          (t.mid[p[cfg.channel_mid]] - t.shortw[p[cfg.channel_short]] - t.longw[p[cfg.channel_long]] + kOffset) >> 8;
      dst[x] = std::uint8_t(v < 0 ? 0 : v > 255 ? 255 : v);
    }
  }
  return true;
}

}  // namespace dub4
