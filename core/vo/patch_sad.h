#pragma once
// The 15x7 SAD kernel of stereo matching (core/vo/stereo_matcher) and of VO's sub-pixel refinement
// (core/vo/visual_odometry): the sum of absolute differences of the patch x in [-7, 7], y in [-3, 3]
// centred at (xa, ya) in `a` against the one at (xb, yb) in `b`, or of its left half [-7, 0] or
// right half [0, 7]. One 16-byte absolute difference per row through OpenCV's universal
// intrinsics (SSE2 on x86-64, NEON on aarch64), the 16th lane masked so the patch is symmetric about
// its centre. Integer and exact: tests/simd checks it against a scalar loop on both architectures.
// The caller keeps the 16-byte rows [x - 7, x + 9) and rows y - 3 .. y + 3 inside both images.
#include <opencv2/core/hal/intrin.hpp>

#include <cstddef>
#include <cstdint>

namespace dub4 {

enum class SadWindow : int { kFull = 0, kLeftHalf = 1, kRightHalf = 2 };

inline unsigned sad_15x7(const std::uint8_t* a, std::ptrdiff_t a_stride, int xa, int ya, const std::uint8_t* b,
                         std::ptrdiff_t b_stride, int xb, int yb, SadWindow window = SadWindow::kFull) {
  alignas(16) static constexpr std::uint8_t kMasks[3][16] = {
      {255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 0},
      {255, 255, 255, 255, 255, 255, 255, 255, 0, 0, 0, 0, 0, 0, 0, 0},
      {0, 0, 0, 0, 0, 0, 0, 255, 255, 255, 255, 255, 255, 255, 255, 0}};
  const cv::v_uint8x16 mask = cv::v_load(kMasks[int(window)]);
  unsigned sum = 0;
  for (int dy = -3; dy <= 3; ++dy) {
    const cv::v_uint8x16 pa = cv::v_load(a + std::ptrdiff_t(ya + dy) * a_stride + xa - 7);
    const cv::v_uint8x16 pb = cv::v_load(b + std::ptrdiff_t(yb + dy) * b_stride + xb - 7);
    sum += cv::v_reduce_sum(cv::v_absdiff(pa, pb) & mask);
  }
  return sum;
}

}  // namespace dub4
