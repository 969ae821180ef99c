#pragma once
// The full 2-D/3-D pose pipeline: P3P-RANSAC for the inlier set, Gauss-Newton on it, then the inliers
// re-selected over all associations at the refined pose and solved once more. The re-selection
// matters: RANSAC's inliers are judged against a pose from three noisy points, so they miss true
// inliers near the threshold and the first refinement inherits that.
#include "core/common/fixed_vector.h"
#include "core/geometry/pose_solver.h"
#include "core/geometry/ransac_pose.h"

namespace dub4 {

class RobustPoseEstimator {
 public:
  explicit RobustPoseEstimator(int capacity);  // largest n it will be given
  // inlier_mask (nullable, n) receives the final inliers. ok is false when RANSAC fails.
  PoseSolution estimate(const Association* a, int n, const MonoCamera& cam, const RansacConfig& ransac,
                        const SolverConfig& solver, std::uint64_t seed, std::uint8_t* inlier_mask, bool& ok);

 private:
  BoundedVector<std::uint8_t> mask_;
  BoundedVector<Association> selected_;
};

}  // namespace dub4
