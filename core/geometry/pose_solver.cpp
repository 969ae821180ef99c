#include "core/geometry/pose_solver.h"

#include <Eigen/Cholesky>
#include <cmath>

namespace dub4 {
namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Jacobian = Eigen::Matrix<double, 2, 6>;

struct NormalEquations {
  Matrix6d H = Matrix6d::Zero();    // J^T W P^-1 J
  PoseDelta g = PoseDelta::Zero();  // J^T W P^-1 e
  double cost = 0;
  int used = 0;  // associations that project
  int inliers = 0;        // error within cfg.inlier_threshold_px
  double inlier_sq = 0;   // their summed squared pixel error
};

// One IRLS pass: Huber weights from the current errors, then the weighted normal equations.
// Mahalanobis norm r = |e| / sigma, so the pixel threshold k is k / sigma in those units; weight 1
// while |e| <= k, else k / |e| (= (k/sigma) / r). Written without divisions on the common path.
NormalEquations accumulate(const Association* a, int n, const MonoCamera* cams, int ncams, const Eigen::Isometry3d& T,
                           const SolverConfig& cfg) {
  double inv_sigma[kFeatureTypeCount];
  for (int t = 0; t < kFeatureTypeCount; ++t) inv_sigma[t] = 1.0 / cfg.sigma_px[t];
  NormalEquations ne;
  for (int i = 0; i < n; ++i) {
    const int type = static_cast<int>(a[i].type);
    if (type >= kFeatureTypeCount || a[i].camera >= ncams) continue;
    Eigen::Vector2d e;
    Jacobian J;
    if (!association_error(a[i], cams[a[i].camera], T, e, &J)) continue;
    const double is = inv_sigma[type], k = cfg.huber_k[type], e2 = e.squaredNorm();
    const double ts2 = cfg.tolerance_scale[type] * cfg.tolerance_scale[type];
    if (e2 <= cfg.inlier_threshold_px * cfg.inlier_threshold_px * ts2) {
      ++ne.inliers;
      ne.inlier_sq += e2 / ts2;
    }
    double weight = 1;
    if (e2 <= k * k) {
      ne.cost += 0.5 * e2 * is * is;  // rho = r^2 / 2
    } else {
      const double norm = std::sqrt(e2);
      weight = k / norm;
      ne.cost += k * is * (norm - 0.5 * k) * is;  // rho = (k/sigma) (r - (k/sigma) / 2)
    }
    const double info = weight * is * is;  // W P^-1 for this association
    const Jacobian J_info = info * J;
    for (int r = 0; r < 6; ++r)  // lower triangle only: H is symmetric
      for (int c = 0; c <= r; ++c) ne.H(r, c) += J_info(0, r) * J(0, c) + J_info(1, r) * J(1, c);
    ne.g.noalias() += J_info.transpose() * e;
    ++ne.used;
  }
  for (int r = 0; r < 6; ++r)
    for (int c = r + 1; c < 6; ++c) ne.H(r, c) = ne.H(c, r);
  return ne;
}

// A fixed-size LDLT whose pivots are all clearly positive: the pose is observable.
bool well_posed(const Eigen::LDLT<Matrix6d>& ldlt) {
  if (ldlt.info() != Eigen::Success) return false;
  const PoseDelta d = ldlt.vectorD();
  return d.allFinite() && d.maxCoeff() > 0 && d.minCoeff() > 1e-12 * d.maxCoeff();
}

bool inputs_finite(const Association* a, int n, const MonoCamera* cams, int ncams, const Eigen::Isometry3d& T) {
  if (!T.matrix().allFinite()) return false;
  for (int c = 0; c < ncams; ++c) {
    const MonoCamera& cam = cams[c];
    if (!cam.T_camera_vehicle.matrix().allFinite()) return false;
    if (!std::isfinite(cam.fx) || !std::isfinite(cam.fy) || !std::isfinite(cam.cx) || !std::isfinite(cam.cy))
      return false;
  }
  for (int i = 0; i < n; ++i)
    if (!a[i].uv.allFinite() || !a[i].X.allFinite()) return false;
  return true;
}

}  // namespace

bool association_error(const Association& a, const MonoCamera& cam, const Eigen::Isometry3d& T_live_ref,
                       Eigen::Vector2d& error, Jacobian* jacobian) {
  const double w = a.X[3];
  const Eigen::Vector3d v = T_live_ref.linear() * a.X.head<3>() + T_live_ref.translation() * w;  // eq. 2.24
  const Eigen::Matrix3d& R_cv = cam.T_camera_vehicle.linear();
  const Eigen::Vector3d p = R_cv * v + cam.T_camera_vehicle.translation() * w;  // C, eq. 2.33
  Eigen::Vector2d h;
  if (!project_to_image(cam, p, h)) return false;
  error = a.uv - h;
  if (jacobian) {
    // Eq. 2.23 multiplied out: rows a_r of dK (eq. 2.39) * R_cv (dC/dp, eq. 2.34), times
    // dT/dDelta = [w I | [v]x] (eq. 2.31; T(Delta) moves X by w * dt). Row r of a_r^T [v]x is
    // (v x a_r)^T, since column k of [v]x is e_k x v.
    const double iz = 1.0 / p.z(), x = p.x() * iz, y = p.y() * iz;
    const Eigen::Vector3d a0 = (cam.fx * iz) * (R_cv.row(0) - x * R_cv.row(2)).transpose();
    const Eigen::Vector3d a1 = (cam.fy * iz) * (R_cv.row(1) - y * R_cv.row(2)).transpose();
    jacobian->row(0) << w * a0.transpose(), v.cross(a0).transpose();
    jacobian->row(1) << w * a1.transpose(), v.cross(a1).transpose();
  }
  return true;
}

PoseSolution solve_pose(const Association* a, int n, const MonoCamera& cam, const Eigen::Isometry3d& T_init,
                        const SolverConfig& cfg, std::uint8_t* inlier_mask) {
  return solve_pose(a, n, &cam, 1, T_init, cfg, inlier_mask);
}

PoseSolution solve_pose(const Association* a, int n, const MonoCamera* cams, int ncams, const Eigen::Isometry3d& T_init,
                        const SolverConfig& cfg, std::uint8_t* inlier_mask) {
  PoseSolution s;
  s.T_live_ref = T_init;
  for (int i = 0; inlier_mask && i < n; ++i) inlier_mask[i] = 0;
  if (n < cfg.min_associations || n <= 0) {
    s.status = SolveStatus::TooFewAssociations;
    return s;
  }
  if (ncams < 1 || !inputs_finite(a, n, cams, ncams, T_init)) {
    s.status = SolveStatus::NotFinite;
    return s;
  }

  Eigen::Isometry3d T = T_init;
  SolveStatus status = SolveStatus::MaxIterations;
  NormalEquations ne;
  for (int it = 0;; ++it) {
    ne = accumulate(a, n, cams, ncams, T, cfg);  // evaluated at the current T, so the last one is at the solution
    if (ne.used < cfg.min_associations) {
      status = SolveStatus::TooFewAssociations;
      break;
    }
    if (status == SolveStatus::Converged || it == cfg.max_iterations) break;
    const Eigen::LDLT<Matrix6d> ldlt(ne.H);
    if (!well_posed(ldlt)) {
      status = SolveStatus::Degenerate;
      break;
    }
    const PoseDelta delta = ldlt.solve(ne.g);  // eq. 2.17
    if (!delta.allFinite()) {
      status = SolveStatus::NotFinite;
      break;
    }
    T = transform_from_delta(delta) * T;  // keep Delta near zero: no gimbal lock
    ++s.iterations;
    // A step below tolerance changes cost and covariance only at second order: keep the ones just
    // evaluated instead of linearising once more (a sixth of the solve's time).
    if (delta.norm() < cfg.step_tolerance) {
      status = SolveStatus::Converged;
      break;
    }
  }

  if (status == SolveStatus::Converged || status == SolveStatus::MaxIterations) {
    const Eigen::LDLT<Matrix6d> ldlt(ne.H);
    if (well_posed(ldlt))
      s.covariance = ldlt.solve(Matrix6d::Identity());  // eq. 2.18
    else
      status = SolveStatus::Degenerate;
  }
  s.T_live_ref = T;
  s.cost = ne.cost;
  s.status = status;

  if (inlier_mask) {  // the mask is at the returned pose exactly
    for (int i = 0; i < n; ++i) {
      Eigen::Vector2d e;
      const int type = static_cast<int>(a[i].type);
      inlier_mask[i] = type < kFeatureTypeCount && a[i].camera < ncams &&
                               association_error(a[i], cams[a[i].camera], T, e, nullptr) &&
                               e.norm() <= cfg.inlier_threshold_px * cfg.tolerance_scale[type]
                           ? 1
                           : 0;
    }
  }
  s.inliers = ne.inliers;
  s.inlier_rms_px = ne.inliers > 0 ? std::sqrt(ne.inlier_sq / ne.inliers) : 0;
  return s;
}

}  // namespace dub4
