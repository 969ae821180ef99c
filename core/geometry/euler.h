#pragma once
// Z-Y-X Euler angles (thesis eq. 2.1) and the perturbation transform T(Delta) of eq. 2.25.
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace dub4 {

// Yaw about Z, pitch about Y, roll about X (vehicle axes X forward, Y right, Z down); R = Rz*Ry*Rx.
struct EulerZYX {
  double yaw = 0, pitch = 0, roll = 0;
};

// Pose perturbation Delta = [dx, dy, dz, d_roll, d_pitch, d_yaw] (thesis order: [dx dy dz dθr dθp dθq]).
// The angle order follows the generator matrices of eq. 2.28 (columns 4-6 rotate about X, Y, Z);
// eq. 2.25 writes Rz(θr) but pairs θr with the X generator, so we read θr as roll about X.
using PoseDelta = Eigen::Matrix<double, 6, 1>;

Eigen::Matrix3d rotation_from_euler(const EulerZYX& e);  // eq. 2.1
// Inverse of eq. 2.1 with pitch in [-pi/2, pi/2]; at gimbal lock roll is set to 0.
EulerZYX euler_from_rotation(const Eigen::Matrix3d& R);

// T(Delta) = [Rz(d_yaw) Ry(d_pitch) Rx(d_roll) | (dx, dy, dz)], eq. 2.25.
Eigen::Isometry3d transform_from_delta(const PoseDelta& delta);
// Inverse of transform_from_delta: the Delta with transform_from_delta(Delta) == T.
PoseDelta delta_from_transform(const Eigen::Isometry3d& T);

// Covariance of a left-perturbed pose (T_true = T(Delta) * T, Delta ~ N(0, cov)) carried through a motion:
// for T_k_x = M * T_km1_x, with M = T_k_km1 of covariance motion_cov (also left-perturbed), to first order
// cov_k = Ad(M) cov Ad(M)^T + motion_cov, Ad(M) = [R, [t]x R; 0, R] in (translation, rotation) order.
Eigen::Matrix<double, 6, 6> propagate_pose_covariance(const Eigen::Matrix<double, 6, 6>& cov, const Eigen::Isometry3d& M,
                                                      const Eigen::Matrix<double, 6, 6>& motion_cov);

}  // namespace dub4
