#include "core/image/pyramid.h"

#include <opencv2/core/hal/intrin.hpp>

namespace dub4 {
namespace {

void downsample_row(const std::uint8_t* r0, const std::uint8_t* r1, std::uint8_t* out, int out_width) {
  int x = 0;
#if CV_SIMD
  constexpr int kLanes = cv::v_uint8::nlanes;
  for (; x + kLanes <= out_width; x += kLanes) {
    cv::v_uint8 e0, o0, e1, o1;  // even and odd columns of both rows
    cv::v_load_deinterleave(r0 + 2 * x, e0, o0);
    cv::v_load_deinterleave(r1 + 2 * x, e1, o1);
    cv::v_uint16 a0, a1, b0, b1, c0, c1, d0, d1;
    cv::v_expand(e0, a0, a1);
    cv::v_expand(o0, b0, b1);
    cv::v_expand(e1, c0, c1);
    cv::v_expand(o1, d0, d1);
    cv::v_store(out + x, cv::v_rshr_pack<2>(a0 + b0 + c0 + d0, a1 + b1 + c1 + d1));
  }
#endif
  for (; x < out_width; ++x)
    out[x] = std::uint8_t((r0[2 * x] + r0[2 * x + 1] + r1[2 * x] + r1[2 * x + 1] + 2) >> 2);
}

// Every level down to `levels` - 1 keeps at least one pixel.
bool valid_shape(int width, int height, int levels) {
  if (levels < 1 || levels > kMaxPyramidLevels) return false;
  return (width >> (levels - 1)) > 0 && (height >> (levels - 1)) > 0;
}

}  // namespace

bool downsample_half(ConstImageU8 src, ImageU8 dst) {
  if (src.empty() || src.channels != 1 || dst.channels != 1 || dst.data == nullptr ||
      dst.width != src.width / 2 || dst.height != src.height / 2 || dst.width == 0 || dst.height == 0)
    return false;
  for (int y = 0; y < dst.height; ++y)
    downsample_row(src.row(2 * y), src.row(2 * y + 1), dst.row(y), dst.width);
  return true;
}

std::size_t pyramid_storage_size(int width, int height, int levels) {
  if (!valid_shape(width, height, levels)) return 0;
  std::size_t bytes = 0;
  for (int l = 1; l < levels; ++l) bytes += std::size_t(width >> l) * std::size_t(height >> l);
  return bytes;
}

bool build_pyramid(ConstImageU8 base, int levels, std::span<std::uint8_t> storage, Pyramid& out) {
  out.count = 0;
  if (base.empty() || base.channels != 1) return false;
  if (!valid_shape(base.width, base.height, levels)) return false;
  if (storage.size() < pyramid_storage_size(base.width, base.height, levels)) return false;
  out.levels[0] = base;
  std::uint8_t* next = storage.data();
  for (int l = 1; l < levels; ++l) {
    const ConstImageU8 above = out.levels[l - 1];
    const ImageU8 level = make_view(next, above.width / 2, above.height / 2);
    downsample_half(above, level);
    out.levels[l] = as_const(level);
    next += level.pixel_count();
  }
  out.count = levels;
  return true;
}

}  // namespace dub4
