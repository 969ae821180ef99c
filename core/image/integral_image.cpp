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

}  // namespace dub4
