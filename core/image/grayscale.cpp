#include "core/image/grayscale.h"

#include <opencv2/core/hal/intrin.hpp>

#include <cstring>

namespace dub4 {
namespace {

constexpr int kWeightR = 77, kWeightG = 150, kWeightB = 29;

bool same_size(ConstImageU8 a, ImageU8 b) {
  return !a.empty() && a.width == b.width && a.height == b.height && b.channels == 1 &&
         b.data != nullptr;
}

std::uint8_t gray_of(const std::uint8_t* p) {
  return std::uint8_t((kWeightR * p[0] + kWeightG * p[1] + kWeightB * p[2] + 128) >> 8);
}

void rgb_row_to_gray(const std::uint8_t* src, std::uint8_t* dst, int width) {
  int x = 0;
#if CV_SIMD
  constexpr int kLanes = cv::v_uint8::nlanes;
  const cv::v_uint16 wr = cv::vx_setall_u16(kWeightR), wg = cv::vx_setall_u16(kWeightG),
                     wb = cv::vx_setall_u16(kWeightB);
  for (; x + kLanes <= width; x += kLanes) {
    cv::v_uint8 r, g, b;
    cv::v_load_deinterleave(src + 3 * x, r, g, b);
    cv::v_uint16 r0, r1, g0, g1, b0, b1;
    cv::v_expand(r, r0, r1);
    cv::v_expand(g, g0, g1);
    cv::v_expand(b, b0, b1);
    // 255 * 256 fits 16 bits, so the weighted sum cannot wrap (and operator*, which saturates
    // through a widening, is not needed).
    const cv::v_uint16 lo = cv::v_mul_wrap(r0, wr) + cv::v_mul_wrap(g0, wg) + cv::v_mul_wrap(b0, wb);
    const cv::v_uint16 hi = cv::v_mul_wrap(r1, wr) + cv::v_mul_wrap(g1, wg) + cv::v_mul_wrap(b1, wb);
    cv::v_store(dst + x, cv::v_rshr_pack<8>(lo, hi));
  }
#endif
  for (; x < width; ++x) dst[x] = gray_of(src + 3 * x);
}

}  // namespace

bool rgb_to_gray(ConstImageU8 rgb, ImageU8 gray) {
  if (rgb.channels != 3 || !same_size(rgb, gray)) return false;
  for (int y = 0; y < rgb.height; ++y) rgb_row_to_gray(rgb.row(y), gray.row(y), rgb.width);
  return true;
}

bool copy_gray(ConstImageU8 src, ImageU8 dst) {
  if (src.channels != 1 || !same_size(src, dst)) return false;
  for (int y = 0; y < src.height; ++y) std::memcpy(dst.row(y), src.row(y), std::size_t(src.width));
  return true;
}

bool to_gray(ConstImageU8 src, ImageU8 gray) {
  if (src.channels == 3) return rgb_to_gray(src, gray);
  if (src.channels == 1) return copy_gray(src, gray);
  return false;
}

}  // namespace dub4
