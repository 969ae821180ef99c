#pragma once
// Two-frame stereo bundle adjustment for VO: the motion T_live_prev and every tracked point are
// refined together against all four observations (previous left/right, live left/right), so depth
// errors from triangulation are estimated rather than frozen into the motion. Triangulated depth is
// biased (Z = f b / d is convex in the noisy disparity d), and freezing it tilts and shrinks the
// estimated motion; this removes that bias. Gauss-Newton with Huber weights; the points are
// eliminated with the Schur complement, so each iteration is one 6x6 solve plus 3x3 blocks.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>

#include "core/common/fixed_vector.h"
#include "core/geometry/camera.h"
#include "core/geometry/pose_solver.h"

namespace dub4 {

struct TrackedPoint {
  Eigen::Vector3d X;                     // previous vehicle frame (refined in place)
  Eigen::Vector2d prev_left, prev_right;  // pixel observations in the previous frame
  Eigen::Vector2d live_left, live_right;  // in the live frame; live_right valid if has_live_right
  bool has_live_right = false;
};

struct TwoViewConfig {
  int iterations = 6;
  double sigma_px = 1.0, huber_k_px = 1.5;
  double inlier_threshold_px = 3.0;
};

struct TwoViewResult {
  Eigen::Isometry3d T_live_prev = Eigen::Isometry3d::Identity();
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();  // Schur complement^-1
  int inliers = 0;            // points whose live-left error is within the threshold
  double inlier_rms_px = 0;   // live-left RMS over those
  bool ok = false;
};

class TwoViewRefiner {
 public:
  explicit TwoViewRefiner(int capacity);
  // rig[0] left, rig[1] right. Points are refined in place. Allocates nothing.
  TwoViewResult refine(IVector<TrackedPoint>& points, const MonoCamera rig[2], const Eigen::Isometry3d& T_init,
                       const TwoViewConfig& cfg);

 private:
  BoundedVector<Eigen::Matrix3d> Hll_inv_;
  BoundedVector<Eigen::Matrix<double, 6, 3>> Hpl_;
  BoundedVector<Eigen::Vector3d> gl_;
};

}  // namespace dub4
