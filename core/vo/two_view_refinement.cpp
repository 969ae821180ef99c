#include "core/vo/two_view_refinement.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>

#include "core/geometry/euler.h"

namespace dub4 {
namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

// Projection of a point given in the observing vehicle frame (v), with its derivative d(uv)/dv.
bool project(const MonoCamera& cam, const Eigen::Vector3d& v, Eigen::Vector2d& uv, Eigen::Matrix<double, 2, 3>& dv) {
  const Eigen::Matrix3d& R = cam.T_camera_vehicle.linear();
  const Eigen::Vector3d p = R * v + cam.T_camera_vehicle.translation();
  if (!project_to_image(cam, p, uv)) return false;
  const double iz = 1.0 / p.z(), x = p.x() * iz, y = p.y() * iz;
  dv.row(0) = (cam.fx * iz) * (R.row(0) - x * R.row(2));
  dv.row(1) = (cam.fy * iz) * (R.row(1) - y * R.row(2));
  return true;
}

double huber_weight(double e2, double k) { return e2 <= k * k ? 1.0 : k / std::sqrt(e2); }

}  // namespace

TwoViewRefiner::TwoViewRefiner(int capacity)
    : Hll_inv_(std::size_t(capacity)), Hpl_(std::size_t(capacity)), gl_(std::size_t(capacity)) {}

TwoViewResult TwoViewRefiner::refine(IVector<TrackedPoint>& pts, const MonoCamera rig[2], const Eigen::Isometry3d& T_init,
                                     const TwoViewConfig& cfg) {
  TwoViewResult res;
  Eigen::Isometry3d T = T_init;
  const std::size_t n = pts.size();
  if (n < 6 || n > Hll_inv_.capacity()) return res;
  Hll_inv_.resize(n);
  Hpl_.resize(n);
  gl_.resize(n);
  const double info = 1.0 / (cfg.sigma_px * cfg.sigma_px);
  Matrix6d S;
  for (int it = 0; it < cfg.iterations; ++it) {
    Matrix6d Hpp = Matrix6d::Zero();
    Vector6d gp = Vector6d::Zero();
    S.setZero();
    Vector6d b = Vector6d::Zero();
    int used = 0;
    for (std::size_t i = 0; i < n; ++i) {
      TrackedPoint& tp = pts[i];
      Eigen::Matrix3d Hll = Eigen::Matrix3d::Zero();
      Eigen::Matrix<double, 6, 3> Hpl = Eigen::Matrix<double, 6, 3>::Zero();
      Eigen::Vector3d gl = Eigen::Vector3d::Zero();
      Eigen::Vector2d uv;
      Eigen::Matrix<double, 2, 3> dv;
      // Previous frame: the reference, so only the point moves the prediction.
      for (int c = 0; c < 2; ++c) {
        if (!project(rig[c], tp.X, uv, dv)) continue;
        const Eigen::Vector2d e = (c == 0 ? tp.prev_left : tp.prev_right) - uv;
        const double w = info * huber_weight(e.squaredNorm(), cfg.huber_k_px);
        Hll += w * dv.transpose() * dv;
        gl += w * dv.transpose() * e;
      }
      // Live frame: v = T X; d v / d Delta = [I | [v]x] (thesis eq. 2.31), d v / d X = R_T.
      const Eigen::Vector3d v = T * tp.X;
      for (int c = 0; c < 2; ++c) {
        if (c == 1 && !tp.has_live_right) continue;
        if (!project(rig[c], v, uv, dv)) continue;
        const Eigen::Vector2d e = (c == 0 ? tp.live_left : tp.live_right) - uv;
        const double w = info * huber_weight(e.squaredNorm(), cfg.huber_k_px);
        Eigen::Matrix<double, 2, 6> Jp;
        Jp.leftCols<3>() = dv;
        for (int r = 0; r < 2; ++r) Jp.row(r).tail<3>() = v.cross(Eigen::Vector3d(dv.row(r).transpose())).transpose();
        const Eigen::Matrix<double, 2, 3> Jl = dv * T.linear();
        Hpp += w * Jp.transpose() * Jp;
        gp += w * Jp.transpose() * e;
        Hpl += w * Jp.transpose() * Jl;
        Hll += w * Jl.transpose() * Jl;
        gl += w * Jl.transpose() * e;
      }
      bool invertible = false;
      Eigen::Matrix3d inv;
      Hll.computeInverseWithCheck(inv, invertible, 1e-12);
      if (!invertible) {
        Hll_inv_[i].setZero();
        Hpl_[i].setZero();
        gl_[i].setZero();
        continue;
      }
      Hll_inv_[i] = inv;
      Hpl_[i] = Hpl;
      gl_[i] = gl;
      S.noalias() -= Hpl * inv * Hpl.transpose();
      b.noalias() -= Hpl * (inv * gl);
      ++used;
    }
    if (used < 6) return res;
    S += Hpp;
    b += gp;
    const Eigen::LDLT<Matrix6d> ldlt(S);
    if (ldlt.info() != Eigen::Success) return res;
    const Vector6d dp = ldlt.solve(b);
    if (!dp.allFinite()) return res;
    for (std::size_t i = 0; i < n; ++i) pts[i].X += Hll_inv_[i] * (gl_[i] - Hpl_[i].transpose() * dp);
    T = transform_from_delta(dp) * T;
  }
  const Eigen::LDLT<Matrix6d> ldlt(S);
  if (ldlt.info() == Eigen::Success) res.covariance = ldlt.solve(Matrix6d::Identity());
  double sum = 0;
  for (std::size_t i = 0; i < n; ++i) {
    Eigen::Vector2d uv;
    Eigen::Matrix<double, 2, 3> dv;
    if (!project(rig[0], T * pts[i].X, uv, dv)) continue;
    const double e2 = (pts[i].live_left - uv).squaredNorm();
    if (e2 <= cfg.inlier_threshold_px * cfg.inlier_threshold_px) {
      ++res.inliers;
      sum += e2;
    }
  }
  res.inlier_rms_px = res.inliers ? std::sqrt(sum / res.inliers) : 0;
  res.T_live_prev = T;
  res.ok = T.matrix().allFinite();
  return res;
}

}  // namespace dub4
