#pragma once
// Separable smoothing of an 8-bit image, e.g. before BRIEF so that single-pixel noise does not flip
// its intensity tests. Border pixels are replicated. The vertical pass sums exactly in 16 bits, the
// horizontal pass in 32 bits, and the result is rounded once, so it equals the exact 2-D convolution
// rounded to nearest (binomial: halves round up; box: no halves exist, the divisor is odd).
#include <cstddef>
#include <cstdint>
#include <span>

#include "core/image/image_view.h"

namespace dub4 {

enum class BlurKernel {
  box,       // 2r+1 equal taps per axis
  binomial,  // taps C(2r, k): 1-2-1, 1-4-6-4-1, ... a close integer Gaussian with sigma = sqrt(r/2)
};

constexpr int kMaxBlurRadius = 4;

struct BlurConfig {
  BlurKernel kernel = BlurKernel::binomial;
  int radius = 2;  // 0 (copy) .. kMaxBlurRadius
};

// Scratch one padded row of 16-bit column sums needs, in elements; size it once at init.
constexpr std::size_t blur_scratch_size(int width, int radius = kMaxBlurRadius) {
  return std::size_t(width + 2 * radius);
}

// src and dst: one channel, same size, not overlapping. False (nothing written) on a shape
// mismatch, a radius outside 0..kMaxBlurRadius or scratch smaller than blur_scratch_size().
bool blur(ConstImageU8 src, ImageU8 dst, const BlurConfig& cfg, std::span<std::uint16_t> scratch);

}  // namespace dub4
