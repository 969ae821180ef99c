#pragma once
// Aggregated channel features (Dollar et al. 2014; thesis §6.2.3, fig. 6.4): an RGB image becomes
// ten channels at a quarter of its resolution, in cells of 4x4 pixels:
//   0..2  LUV colour (CIE L*u*v* of the RGB pixel, scaled to 0..255),
//   3     normalised gradient magnitude, M / (S(M) + eps), S a box smoothing of M,
//   4..9  that magnitude binned by gradient orientation, six bins over [0, pi).
// Each channel is the mean over its cell, quantised to 0..255. The output is cell-interleaved:
// channel k of cell (cx, cy) is data[(cy * cells_w + cx) * kAcfChannels + k], so one row of a
// detector's cells is contiguous (patch_detector.h convolves along it).
// Everything is allocated by the constructor; compute() allocates nothing.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/image/image_view.h"

namespace dub4 {

constexpr int kAcfChannels = 10;
constexpr int kAcfCell = 4;  // pixels per cell side

struct AcfConfig {
  int smooth_radius = 5;        // of the box S(M) that normalises the gradient magnitude
  float norm_eps = 0.005f;      // M / (S(M) + eps), with M in [0, 1] units of intensity
  float magnitude_gain = 0.4f;  // channel value = gain * 255 * normalised magnitude, clamped (1: an eighth of real frames saturate)
};

// A read-only view of one frame's channels (caller-owned buffer).
struct AcfView {
  const std::uint8_t* data = nullptr;
  int cells_w = 0, cells_h = 0;
  const std::uint8_t* cell(int cx, int cy) const {
    return data + (std::ptrdiff_t(cy) * cells_w + cx) * kAcfChannels;
  }
  bool empty() const { return data == nullptr || cells_w <= 0 || cells_h <= 0; }
};

class AcfExtractor {
 public:
  // width, height: the images compute() will be given (cells: width / 4 x height / 4, remainder dropped).
  AcfExtractor(int width, int height, const AcfConfig& cfg = {});
  // What the constructor allocates (the pod's memory budget), without the output buffer.
  static std::uint64_t buffer_bytes(int width, int height);
  static std::size_t output_bytes(int width, int height) {
    return std::size_t(width / kAcfCell) * std::size_t(height / kAcfCell) * kAcfChannels;
  }
  int cells_w() const { return cw_; }
  int cells_h() const { return ch_; }

  // image: width x height, 3 channels (order as rgb_order says: true R,G,B; false B,G,R) or 1 channel
  // (gray: L from it, u and v neutral). out: output_bytes(). Returns the view of out; empty on a size
  // or channel mismatch (nothing written).
  AcfView compute(ConstImageU8 image, bool rgb_order, std::uint8_t* out);

 private:
  AcfConfig cfg_;
  int w_, h_, cw_, ch_;
  std::vector<float> L_, U_, V_, mag_, ori_, smooth_, tmp_;  // full-resolution scratch
};

}  // namespace dub4
