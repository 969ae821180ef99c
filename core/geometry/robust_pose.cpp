#include "core/geometry/robust_pose.h"

namespace dub4 {

RobustPoseEstimator::RobustPoseEstimator(int capacity)
    : mask_(std::size_t(capacity)), selected_(std::size_t(capacity)) {}

PoseSolution RobustPoseEstimator::estimate(const Association* a, int n, const MonoCamera& cam,
                                           const RansacConfig& ransac, const SolverConfig& solver,
                                           std::uint64_t seed, std::uint8_t* inlier_mask, bool& ok) {
  PoseSolution sol;
  ok = false;
  if (n <= 0 || std::size_t(n) > mask_.capacity()) {
    sol.status = SolveStatus::TooFewAssociations;
    return sol;
  }
  mask_.resize(std::size_t(n));
  const RansacResult rr = ransac_pose(a, n, cam, ransac, seed, mask_.data());
  if (!rr.ok) {
    sol.status = SolveStatus::TooFewAssociations;
    return sol;
  }
  Eigen::Isometry3d T = rr.T_live_ref;
  for (int pass = 0; pass < 2; ++pass) {
    selected_.clear();
    for (int i = 0; i < n; ++i)
      if (mask_[std::size_t(i)]) selected_.push_back(a[i]);
    sol = solve_pose(selected_.data(), int(selected_.size()), cam, T, solver, nullptr);
    if (sol.status != SolveStatus::Converged && sol.status != SolveStatus::MaxIterations) return sol;
    T = sol.T_live_ref;
    if (pass == 1) break;
    // Re-select over all associations at the refined pose, with RANSAC's threshold.
    for (int i = 0; i < n; ++i) {
      Eigen::Vector2d e;
      const int type = int(a[i].type) < kFeatureTypeCount ? int(a[i].type) : 0;
      mask_[std::size_t(i)] =
          association_error(a[i], cam, T, e, nullptr) && e.norm() <= ransac.inlier_threshold_px * ransac.tolerance_scale[type]
              ? 1
              : 0;
    }
  }
  if (inlier_mask)
    for (int i = 0; i < n; ++i) inlier_mask[i] = mask_[std::size_t(i)];
  ok = true;
  return sol;
}

}  // namespace dub4
