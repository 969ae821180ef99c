#include "core/image/integral_image.h"

#include <algorithm>

namespace dub4 {

bool integral_image(ConstImageU8 src, ImageU32 ii) {
  if (src.empty() || src.channels != 1 || ii.data == nullptr || ii.channels != 1 ||
      ii.width != src.width + 1 || ii.height != src.height + 1)
    return false;
  std::fill(ii.row(0), ii.row(0) + ii.width, 0u);
  for (int y = 0; y < src.height; ++y) {
    const std::uint8_t* in = src.row(y);
    const std::uint32_t* above = ii.row(y);
    std::uint32_t* out = ii.row(y + 1);
    out[0] = 0;
    // The running row sum is inherently serial; adding the row above is the cheap part.
    std::uint32_t run = 0;
    for (int x = 0; x < src.width; ++x) {
      run += in[x];
      out[x + 1] = above[x + 1] + run;
    }
  }
  return true;
}

bool integral_image_deinterleaved(ConstImageU8 src, ImageU32 even, ImageU32 odd) {
  if (src.empty() || src.channels != 1 || even.data == nullptr || odd.data == nullptr ||
      even.channels != 1 || odd.channels != 1 || even.width != src.width / 2 + 1 ||
      odd.width != (src.width + 1) / 2 || even.height != src.height + 1 || odd.height != src.height + 1)
    return false;
  std::fill(even.row(0), even.row(0) + even.width, 0u);
  std::fill(odd.row(0), odd.row(0) + odd.width, 0u);
  const int pairs = src.width / 2;
  for (int y = 0; y < src.height; ++y) {
    const std::uint8_t* in = src.row(y);
    const std::uint32_t* above_even = even.row(y);
    const std::uint32_t* above_odd = odd.row(y);
    std::uint32_t* out_even = even.row(y + 1);
    std::uint32_t* out_odd = odd.row(y + 1);
    out_even[0] = 0;
    std::uint32_t run = 0;  // sum of in[0, x) for the column x being written
    for (int i = 0; i < pairs; ++i) {
      run += in[2 * i];
      out_odd[i] = above_odd[i] + run;
      run += in[2 * i + 1];
      out_even[i + 1] = above_even[i + 1] + run;
    }
    if (src.width % 2 != 0) out_odd[pairs] = above_odd[pairs] + run + in[src.width - 1];
  }
  return true;
}

}  // namespace dub4
