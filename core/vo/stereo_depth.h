#pragma once
// Stereo depth of left-image keypoints, for every point cue (thesis §2.3.1 step 3): SAD matching along
// the row (match_stereo), Lucas-Kanade refinement of the disparity on the smoothed pair, triangulation
// into the vehicle frame. VO's BRIEF-gray features and the other cues' features get their 3-D
// landmarks from this one function. Allocates nothing.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/common/fixed_vector.h"
#include "core/features/keypoint.h"
#include "core/image/image_view.h"
#include "core/vo/stereo_matcher.h"
#include "core/vo/subpixel_alignment.h"

namespace dub4 {

struct StereoDepthConfig {
  StereoConfig stereo;
  bool lk_alignment = true;  // refine each disparity by 1-D Lucas-Kanade on the smoothed images
  AlignConfig align;
};

// left/right: the images the keypoints were found on (or the same scene in the same cue's image);
// smooth_left/smooth_right: their smoothed versions (only read with lk_alignment). landmark[i] receives
// keypoint i's point in the vehicle frame, w = 1, or (0, 0, 0, 0) when it has no stereo match;
// disparity[i] (nullable) its disparity, 0 without a match. Both arrays hold kps.size() entries.
// scratch holds the stereo matches (its capacity bounds how many keypoints get depth).
void stereo_landmarks(ConstImageU8 left, ConstImageU8 right, ConstImageU8 smooth_left, ConstImageU8 smooth_right,
                      const IVector<Keypoint>& kps, const StereoDepthConfig& cfg, const StereoGeometry& geometry,
                      const Eigen::Isometry3d& T_vehicle_camera, IVector<StereoMatch>& scratch,
                      Eigen::Vector4d* landmark, float* disparity);

}  // namespace dub4
