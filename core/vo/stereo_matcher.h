#pragma once
// Stereo matching on a rectified pair (thesis §2.3.1 step 3): for each left corner, SAD of a 16x7
// patch along the same row (and one row either side) over a disparity range; parabola sub-pixel
// refinement; uniqueness and left-right consistency checks. Triangulation gives 3-D points with a
// covariance propagated from pixel and disparity noise.
#include <Eigen/Core>
#include <cstdint>

#include "core/common/fixed_vector.h"
#include "core/features/keypoint.h"
#include "core/image/image_view.h"

namespace dub4 {

struct StereoConfig {
  int min_disparity = 1, max_disparity = 128;
  int row_search = 0;           // 1: also try rows y-1, y+1 (for imperfect rectification)
  float off_row_gain = 0.3f;    // ... but prefer row y unless another row's SAD is this much lower
  int max_mean_sad = 24;        // per pixel, grey levels
  float uniqueness = 0.85f;     // best SAD < uniqueness * second best (away from the best)
  float lr_tolerance_px = 1.0f; // left-right consistency
  int max_half_disagreement = 1; // left and right patch halves must agree (depth edges fail)
  float sigma_px = 0.5f, sigma_disparity_px = 0.3f;  // measurement noise for the covariance
};

struct StereoMatch {
  int left_index = -1;         // index into the left keypoints
  float disparity = 0;         // sub-pixel, > 0
  float right_y = 0;           // row of the match in the right image
};

// Matches left keypoints into the right image. Keypoints closer than 8 px to the border, or whose
// search would leave the image, are skipped. Allocates nothing.
void match_stereo(ConstImageU8 left, ConstImageU8 right, const IVector<Keypoint>& keypoints,
                  const StereoConfig& cfg, IVector<StereoMatch>& out);

struct StereoGeometry {
  double fx, fy, cx, cy, baseline;
};

// Point in left-camera coordinates (x right, y down, z forward) and its 3x3 covariance.
Eigen::Vector3d triangulate(const StereoGeometry& g, double u, double v, double disparity);
Eigen::Matrix3d triangulation_covariance(const StereoGeometry& g, double u, double v, double disparity,
                                         double sigma_px, double sigma_disparity_px);

}  // namespace dub4
