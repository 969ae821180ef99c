#pragma once
// The camera after the lens: auto-exposure, lens effects (rain drops, water film, glare, vignetting),
// and a linear sensor with shot and read noise, quantised to 8 bits. Linear response on purpose: the
// illumination-invariant transform (thesis eq. 2.45) needs responses proportional to irradiance.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/image/image_view.h"

namespace dub4::sim {

struct GlareSource {
  float x, y;                 // image position, pixels
  Eigen::Vector3f intensity;  // radiance-times-area scale of the halo
};

struct LensDrop {
  float x, y, radius;
};

class CameraResponse {
 public:
  CameraResponse(int width, int height, std::uint64_t seed, bool rain_on_lens, double noise_scale);
  // Chooses this frame's exposure from the metered radiance (mean of the middle channel), smoothed
  // over frames as a real auto-exposure loop is.
  void meter(const std::vector<Eigen::Vector3f>& radiance, bool first_frame);
  double exposure() const { return exposure_; }
  // Optics: glare halos and, in rain, the water film and drops. Works in place on radiance.
  void apply_optics(int camera, int frame, std::vector<Eigen::Vector3f>& radiance,
                    const std::vector<GlareSource>& glare) const;
  // Sensor: exposure, vignetting, noise, 8-bit quantisation into an RGB image.
  void expose(int camera, int frame, const std::vector<Eigen::Vector3f>& radiance, ImageU8 out) const;

  static constexpr double kMinExposure = 2e-6, kMaxExposureNoGain = 6e-3, kMaxGain = 8;

 private:
  int width_, height_;
  std::uint64_t seed_;
  bool rain_;
  double noise_scale_;
  double exposure_ = 3e-4;
  std::vector<LensDrop> drops_[2];
  std::vector<float> vignette_;
  mutable std::vector<Eigen::Vector3f> scratch_[2];  // per camera: optics run for both in parallel
};

}  // namespace dub4::sim
