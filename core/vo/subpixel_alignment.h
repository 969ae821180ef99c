#pragma once
// Sub-pixel patch alignment by inverse-compositional Lucas-Kanade with a brightness offset: the
// template (a patch around an integer pixel of one image) is slid over another image, sampled
// bilinearly, until the residual's gradient vanishes. Unlike a parabola through integer costs, this
// has no pull towards whole pixels, and VO drift is made of such sub-pixel biases.
#include "core/image/image_view.h"

namespace dub4 {

struct AlignConfig {
  int half = 4;              // (2 half + 1)^2 window
  int iterations = 6;
  float max_shift_px = 1.5f; // from the start position: further means it slid off the feature
  float min_gradient = 4.0f; // mean squared gradient (grey levels^2): flat patches do not align
};

// Template centred at integer (tx, ty) in `tmpl`; (x, y) in `img` is the start and the result.
// False (x, y unchanged) when the patch leaves an image, is flat, or does not converge nearby.
bool align_patch_2d(ConstImageU8 tmpl, int tx, int ty, ConstImageU8 img, float& x, float& y, const AlignConfig& cfg);

// The same along x only (stereo on a rectified pair: the row is known).
bool align_patch_1d(ConstImageU8 tmpl, int tx, int ty, ConstImageU8 img, float& x, int y, const AlignConfig& cfg);

}  // namespace dub4
