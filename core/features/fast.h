#pragma once
// FAST-9 corners (Rosten & Drummond 2006), the detector of the thesis's VO front end (§2.3.1).
// A pixel p is a corner at threshold t when 9 contiguous pixels of the 16-pixel Bresenham circle of
// radius 3 are all brighter than p + t, or all darker than p - t.
//
// Score: the largest t at which the pixel is still a corner, i.e.
//   max over 9-arcs of min over the arc of |I - p| (one polarity per arc) - 1.
// It is monotone by construction: the pixel is a corner at threshold t exactly when score >= t,
// so the corners at threshold t are those of any lower threshold with score >= t.
#include <cstddef>

#include "core/common/fixed_vector.h"
#include "core/features/keypoint.h"
#include "core/image/image_view.h"

namespace dub4 {

struct FastConfig {
  int threshold = 20;  // clamped to 1 .. 254 so that score 0 can mean "no corner"; with `adaptive`,
                       // the threshold while the image has enough contrast (the highest it gets)
  int border = 16;     // pixels nearer the edge are not tested; at least 3 (the circle radius)
  bool nonmax = true;  // 3x3 non-maximum suppression on the score
  // Adaptive threshold from the image's own corner scores. Fog, dusk and night scale local contrast
  // down (fog by exp(-distance / visibility)), and every FAST score with it, so a fixed threshold
  // starves exactly when contrast is low. With `adaptive`, the threshold is reference_ratio x the
  // score of the image's reference_rank-th strongest corner, clamped to [min_threshold, threshold]:
  // scaling an image's contrast by a scales that score by a, so the same corners survive (down to
  // min_threshold, which stays above the corners sensor noise alone makes: scores 1-3 at 1-2 grey
  // levels of noise). An image with contrast enough for `threshold` keeps it, for one extra pass
  // over the score map.
  bool adaptive = false;
  int min_threshold = 5;
  int reference_rank = 50;
  float reference_ratio = 0.2f;
};

// Detects corners of `img` (one channel) into `out`, which is cleared first; keypoints are in
// raster order. `score` is caller-owned scratch of the image's size: afterwards it holds each
// tested pixel's score, 0 for non-corners.
//
// With cfg.adaptive the threshold is chosen per image (see FastConfig); the score map then holds
// the scores at or above the threshold scored at (`threshold` or min_threshold).
//
// Non-maximum suppression keeps a corner whose score is > its left and upper three neighbours and
// >= its right and lower three: of two adjacent equal scores only the earlier in raster order
// survives (equal scores are common at the corners of sharp synthetic shapes). When more corners are found than `out` holds, it keeps the strongest: higher
// score first, and among equal scores the earlier in raster order.
//
// Returns the number of corners found (which may exceed out.capacity()), or 0 if the shapes of
// `img` and `score` differ.
std::size_t detect_fast(ConstImageU8 img, const FastConfig& cfg, ImageU8 score, IVector<Keypoint>& out);

// The score above at one pixel (at least 3 from every edge), -1 if it is no corner even at t = 0.
int fast_corner_score(ConstImageU8 img, int x, int y);

}  // namespace dub4
