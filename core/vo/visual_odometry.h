#pragma once
// Stereo visual odometry (thesis §2.3.1) on the pod's fixed-memory path: every buffer is allocated
// in the constructor from VoConfig's capacities; process() allocates nothing.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "core/camera/stereo_calib.h"
#include "core/common/fixed_vector.h"
#include "core/features/brief.h"
#include "core/features/fast.h"
#include "core/features/grid_bucketing.h"
#include "core/features/keypoint.h"
#include "core/geometry/association.h"
#include "core/geometry/camera.h"
#include "core/geometry/pose_solver.h"
#include "core/geometry/ransac_pose.h"
#include "core/image/blur.h"
#include "core/image/image_view.h"
#include "core/vo/stereo_matcher.h"
#include "core/vo/subpixel_alignment.h"
#include "core/vo/two_view_refinement.h"

namespace dub4 {

struct VoConfig {
  // Capacities (the pod's memory budget for VO).
  int max_raw_corners = 8000;   // FAST output before bucketing
  int max_features = 1500;      // per frame after bucketing
  // Detection: FAST at 20, or a fifth of the 50th strongest corner's score when that is lower
  // (fast.h), so fog, dusk and night do not starve the front end.
  FastConfig fast{20, 16, true, true, 5, 50, 0.2f};
  BucketConfig buckets{12, 8, 14};
  BlurConfig brief_blur;  // smoothing before BRIEF
  // Association with the previous frame.
  float window_px = 20;         // around the motion-prior prediction
  float wide_window_px = 90;    // when the prior failed
  int max_hamming = 70;
  float ratio = 0.85f;          // best < ratio * second best
  bool subpixel = true;         // refine live observations against the previous patch
  bool stereo_refinement = true;  // final solve also uses the right image's observations
  bool two_view_ba = true;        // refine motion and points together over both stereo frames
  TwoViewConfig two_view;
  bool lk_alignment = true;       // Lucas-Kanade sub-pixel alignment of stereo and temporal matches
  // min_gradient 0.1 (grey levels^2 on the smoothed image, about twice what its noise alone gives):
  // a patch that weak still aligns to ~0.15 px, better than the SAD fit it would otherwise fall
  // back to, which pulls towards whole pixels (in fog that fallback shrank the motion by 1.3 %).
  AlignConfig align{4, 6, 1.5f, 0.1f};
  StereoConfig stereo;
  RansacConfig ransac;
  SolverConfig solver;
  int min_inliers = 15;
  double node_spacing_m = 1.0;  // one map node per metre travelled (thesis distance down-sampling)
  // Keyframes: frames are matched against the last keyframe until it is this far away, so slow
  // driving and stops do not pile up per-frame errors.
  double keyframe_distance_m = 0.8, keyframe_angle_deg = 3.0;
  double keyframe_min_inlier_ratio = 0.6;  // of the first match against the keyframe
};

enum class VoStatus : std::uint8_t { Ok, FirstFrame, TooFewMatches, RansacFailed, SolverFailed, BadInput };
const char* vo_status_name(VoStatus s);

struct VoResult {
  VoStatus status = VoStatus::FirstFrame;
  Eigen::Isometry3d T_k_km1 = Eigen::Isometry3d::Identity();  // previous vehicle frame -> this one
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Identity();
  int features = 0, stereo_matches = 0, associations = 0, inliers = 0;
  double inlier_rms_px = 0;
  bool new_node = false;        // this frame starts a new map node
  double distance_since_node = 0;
};

// Read-only view of the features of the frame process() last saw (valid until the next call): what a
// map node stores as its landmarks.
struct VoFrameView {
  std::size_t count = 0;
  const Keypoint* keypoints = nullptr;
  const Descriptor256* descriptors = nullptr;
  const std::uint8_t* has_descriptor = nullptr;
  const Eigen::Vector4d* landmarks = nullptr;  // vehicle frame of that frame; w = 0: no stereo depth
  // The images of that frame VO worked on (the point cues reuse them): grayscale left and right, the
  // smoothed left (BRIEF's) and the smoothed right (empty unless lk_alignment).
  ConstImageU8 gray_left, gray_right, smooth_left, smooth_right;
};

class VisualOdometry {
 public:
  VisualOdometry(const StereoCalib& calib, const VoConfig& cfg);
  // left/right: width x height, 1 (gray) or 3 (RGB) channels, as the calib says.
  VoResult process(ConstImageU8 left, ConstImageU8 right, std::uint64_t frame_index);
  void reset();  // forget the previous frame (e.g. after a gap in the stream)
  // A frame of the stream is missing (the camera delivered one that could not be read): the robot is
  // assumed to have moved by T_k_km1 over it (the caller's constant-velocity guess). The next frame is
  // matched against the keyframe with that motion added to its prior, and its T_k_km1 is relative to
  // where the guess put the missing frame, so a chain of VO motions stays exact across the gap.
  // Nothing to do before the first frame.
  void skip(const Eigen::Isometry3d& T_k_km1);
  VoFrameView last_frame() const;

 private:
  struct Frame {
    Frame(int capacity, int width, int height);
    std::vector<std::uint8_t> smooth;          // smoothed left image: BRIEF and sub-pixel refinement
    BoundedVector<Keypoint> keypoints;
    BoundedVector<Descriptor256> descriptors;
    BoundedVector<std::uint8_t> has_descriptor;
    BoundedVector<Eigen::Vector4d> landmark;   // vehicle frame; w = 0 if no stereo depth
    BoundedVector<float> disparity;            // 0 if no stereo match
  };
  void extract(ConstImageU8 left_gray, ConstImageU8 right_gray, Frame& f);
  int associate(const Frame& prev, const Frame& live, const Eigen::Isometry3d& prior, float window);
  // Moves each association's live observation to where the previous keypoint's patch lands, to a
  // fraction of a pixel (SAD parabola in x and y): integer corners alone limit accuracy.
  void refine_subpixel(const Frame& prev, const Frame& live);
  void index_live(const Frame& live);
  ConstImageU8 to_gray(ConstImageU8 img, std::vector<std::uint8_t>& buf) const;

  StereoCalib calib_;
  VoConfig cfg_;
  MonoCamera cam_;
  MonoCamera rig_[2];  // left and right cameras for the final stereo solve
  StereoGeometry stereo_geom_;
  BriefPattern pattern_;
  std::vector<std::uint8_t> gray_l_, gray_r_, fast_scratch_, smooth_right_;
  std::vector<std::uint16_t> blur_scratch_;
  BoundedVector<Keypoint> raw_;
  BoundedVector<StereoMatch> matches_;
  Frame frames_[2];
  int live_ = 0;
  int last_ = 0;  // slot of the frame process() last saw
  bool have_prev_ = false;
  ConstImageU8 last_gray_l_, last_gray_r_;  // the grayscale pair of the frame process() last saw
  Eigen::Isometry3d velocity_ = Eigen::Isometry3d::Identity();  // last T_k_km1: the motion prior
  Eigen::Isometry3d T_prev_key_ = Eigen::Isometry3d::Identity();  // previous frame relative to the keyframe
  int key_inliers_ = 0;                                            // first inlier count against it
  double since_node_ = 0;
  // Association scratch.
  BoundedVector<Association> assoc_;
  BoundedVector<Association> stereo_assoc_;  // left inliers plus their right-image twins
  BoundedVector<TrackedPoint> tracked_;
  TwoViewRefiner refiner_;
  BoundedVector<std::uint8_t> inlier_mask_;
  BoundedVector<int> assoc_live_;             // live keypoint index of each association
  BoundedVector<int> assoc_prev_;             // previous keypoint index of each association
  BoundedVector<int> best_prev_for_live_;     // mutual check
  BoundedVector<int> best_dist_for_live_;
  int grid_w_ = 0, grid_h_ = 0, cell_px_ = 16;
  BoundedVector<int> cell_start_, cell_fill_, cell_items_;
};

}  // namespace dub4
