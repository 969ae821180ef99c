#pragma once
// Summed-area table: any axis-aligned box sum in four lookups (box filters, patch means).
#include <cstdint>

#include "core/image/image_view.h"

namespace dub4 {

using ImageU32 = ImageView<std::uint32_t>;
using ConstImageU32 = ImageView<const std::uint32_t>;

// ii must be (src.width + 1) x (src.height + 1), one channel:
//   ii(x, y) = sum of src over columns [0, x) and rows [0, y); row 0 and column 0 are zero.
// Sums wrap modulo 2^32 past 16.8 Mpixel of white, but box_sum() stays exact for any box whose
// true sum fits 32 bits, because the wrap cancels in its differences. False on a shape mismatch.
bool integral_image(ConstImageU8 src, ImageU32 ii);

// Sum of src over columns [x0, x1) and rows [y0, y1); 0 <= x0 <= x1 <= width, same for y.
inline std::uint32_t box_sum(ConstImageU32 ii, int x0, int y0, int x1, int y1) {
  const std::uint32_t* top = ii.row(y0);
  const std::uint32_t* bottom = ii.row(y1);
  return bottom[x1] - bottom[x0] - top[x1] + top[x0];
}

// The same table split by column parity, for filters sampled at every second pixel (SURF's
// Fast-Hessian, core/features/surf.h): even(i, y) = ii(2i, y) and odd(i, y) = ii(2i + 1, y), so
// that the lookups ii(2j + d, y) of consecutive samples j are contiguous in one of the two.
// even must be (src.width / 2 + 1) x (src.height + 1), odd (src.width + 1) / 2 x (src.height + 1).
// Same wrap-around rule as integral_image(). False on a shape mismatch.
bool integral_image_deinterleaved(ConstImageU8 src, ImageU32 even, ImageU32 odd);

}  // namespace dub4
