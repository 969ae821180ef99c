#include "tools/sim/camera_response.h"

#include <algorithm>
#include <cmath>

#include "tools/sim/random.h"

namespace dub4::sim {

using Vec3 = Eigen::Vector3f;

CameraResponse::CameraResponse(int width, int height, std::uint64_t seed, bool rain_on_lens, double noise_scale)
    : width_(width), height_(height), seed_(seed), rain_(rain_on_lens), noise_scale_(noise_scale) {
  vignette_.resize(std::size_t(width) * height);
  const float cx = 0.5f * (width - 1), cy = 0.5f * (height - 1), r2max = cx * cx + cy * cy;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const float r2 = ((x - cx) * (x - cx) + (y - cy) * (y - cy)) / r2max;
      vignette_[std::size_t(y) * width + x] = 1.0f - 0.22f * r2;  // natural fall-off, ~cos^4 at this FOV
    }
  if (rain_) {
    for (int cam = 0; cam < 2; ++cam) {
      Rng rng(hash_combine(seed, 0xD809ull + cam));
      const int n = rng.integer(10, 18);
      for (int i = 0; i < n; ++i)
        drops_[cam].push_back({float(rng.uniform(0, width)), float(rng.uniform(0, height)), float(rng.uniform(7, 24))});
    }
  }
}

void CameraResponse::meter(const std::vector<Vec3>& radiance, bool first_frame) {
  double sum = 0;
  for (std::size_t i = 0; i < radiance.size(); i += 3) sum += std::min(radiance[i].y(), 1e5f);
  const double mean = std::max(1e-9, sum / double((radiance.size() + 2) / 3));
  const double target = 0.33;  // mean signal as a fraction of full scale
  const double wanted = std::clamp(target / mean, kMinExposure, kMaxExposureNoGain * kMaxGain);
  exposure_ = first_frame ? wanted : std::exp(0.6 * std::log(exposure_) + 0.4 * std::log(wanted));
}

void CameraResponse::apply_optics(int camera, int frame, std::vector<Vec3>& rad,
                                  const std::vector<GlareSource>& glare) const {
  const int W = width_, H = height_;
  // Glare: a bright halo with a long tail around each light in view (scatter in the lens).
  for (const auto& g : glare) {
    const int r = 64;  // the tail beyond adds under half a grey level
    for (int y = std::max(0, int(g.y) - r); y < std::min(H, int(g.y) + r); ++y)
      for (int x = std::max(0, int(g.x) - r); x < std::min(W, int(g.x) + r); ++x) {
        const float d2 = (x - g.x) * (x - g.x) + (y - g.y) * (y - g.y);
        rad[std::size_t(y) * W + x] += g.intensity * (1.0f / (1.0f + d2 / 4.0f) + 0.02f / (1.0f + d2 / 900.0f));
      }
  }
  if (!rain_) return;
  // Water film: a slight blur of the whole image.
  std::vector<Vec3>& src = scratch_[camera];
  src = rad;
  for (int y = 1; y < H - 1; ++y)
    for (int x = 1; x < W - 1; ++x) {
      const std::size_t i = std::size_t(y) * W + x;
      rad[i] = 0.25f * src[i] + 0.125f * (src[i - 1] + src[i + 1] + src[i - W] + src[i + W]) +
               0.0625f * (src[i - W - 1] + src[i - W + 1] + src[i + W - 1] + src[i + W + 1]);
    }
  // Drops: each shows a small inverted, blurred view of what lies behind it, with a dark rim.
  src = rad;
  for (const auto& d0 : drops_[camera]) {
    const float dy = std::fmod(d0.y + 0.4f * frame * (d0.radius / 16.0f), float(H) + 2 * d0.radius) - d0.radius;
    const int r = int(d0.radius) + 1;
    for (int y = std::max(0, int(dy) - r); y < std::min(H, int(dy) + r); ++y)
      for (int x = std::max(0, int(d0.x) - r); x < std::min(W, int(d0.x) + r); ++x) {
        const float ex = (x - d0.x) / d0.radius, ey = (y - dy) / d0.radius, e2 = ex * ex + ey * ey;
        if (e2 >= 1) continue;
        const int sx = std::clamp(int(d0.x - ex * d0.radius * 2.5f), 2, W - 3);
        const int sy = std::clamp(int(dy - ey * d0.radius * 2.5f), 2, H - 3);
        Vec3 acc = Vec3::Zero();
        for (int k = -2; k <= 2; ++k)
          for (int j = -2; j <= 2; ++j) acc += src[std::size_t(sy + k) * W + sx + j];
        rad[std::size_t(y) * W + x] = acc * (1.0f / 25.0f) * (e2 > 0.8f ? 0.55f : 0.95f);
      }
  }
}

void CameraResponse::expose(int camera, int frame, const std::vector<Vec3>& rad, ImageU8 out) const {
  const double gain = std::max(1.0, exposure_ / kMaxExposureNoGain);
  const float X = float(exposure_);
  const float full_well = 15000.0f, read_e = 8.0f;
  const float shot_k = float(noise_scale_ * gain / full_well);                 // variance per unit signal
  const float read_s = float(noise_scale_ * gain * read_e / full_well);        // sigma, full-scale units
  const std::uint64_t key0 = hash_combine(hash_combine(seed_, std::uint64_t(frame)), 0xCA3ull + camera);
  for (int y = 0; y < height_; ++y) {
    std::uint8_t* row = out.row(y);
    for (int x = 0; x < width_; ++x) {
      const std::size_t i = std::size_t(y) * width_ + x;
      const float v = vignette_[i] * X;
      // One hash per pixel: 21 bits per channel, three 7-bit uniforms summed (Irwin-Hall, then scaled
      // to unit variance): close enough to normal for sensor noise, and cheap.
      const std::uint64_t h = mix64(key0 + i * 0x9E3779B97F4A7C15ull);
      for (int c = 0; c < 3; ++c) {
        const float s = std::min(4.0f, rad[i][c] * v);
        const std::uint32_t b = std::uint32_t(h >> (21 * c));
        const float g = (float(b & 127) + float((b >> 7) & 127) + float((b >> 14) & 127) - 190.5f) * (2.0f / 127.0f);
        const float sigma = std::sqrt(std::max(0.0f, s) * shot_k + read_s * read_s);
        const float dn = 255.0f * (s + sigma * g) + 0.5f;
        row[x * 3 + c] = std::uint8_t(std::clamp(dn, 0.0f, 255.0f));
      }
    }
  }
}

}  // namespace dub4::sim
