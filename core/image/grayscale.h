#pragma once
// Colour to gray for the feature front end. Integer BT.601 weights in 8.8 fixed point,
//   gray = (77 R + 150 G + 29 B + 128) >> 8,
// which sum to 256 so white stays 255 and the result is within 1 of the float formula.
#include "core/image/image_view.h"

namespace dub4 {

// rgb: 3 interleaved channels in R, G, B order; gray: 1 channel, same width and height.
// False (nothing written) if the shapes do not match.
bool rgb_to_gray(ConstImageU8 rgb, ImageU8 gray);

// One-channel copy between views of the same size (strides may differ).
bool copy_gray(ConstImageU8 src, ImageU8 dst);

// Dispatch on src.channels: 3 -> rgb_to_gray, 1 -> copy_gray, anything else -> false.
bool to_gray(ConstImageU8 src, ImageU8 gray);

}  // namespace dub4
