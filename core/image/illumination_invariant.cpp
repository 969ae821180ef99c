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

}  // namespace dub4
