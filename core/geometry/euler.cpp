#include "core/geometry/euler.h"

#include <cmath>

namespace dub4 {

Eigen::Matrix3d rotation_from_euler(const EulerZYX& e) {
  const double ca = std::cos(e.yaw), sa = std::sin(e.yaw);
  const double cb = std::cos(e.pitch), sb = std::sin(e.pitch);
  const double cp = std::cos(e.roll), sp = std::sin(e.roll);
  Eigen::Matrix3d R;
  R << ca * cb, ca * sb * sp - sa * cp, ca * sb * cp + sa * sp,  //
      sa * cb, sa * sb * sp + ca * cp, sa * sb * cp - sp * ca,   //
      -sb, cb * sp, cb * cp;
  return R;
}

EulerZYX euler_from_rotation(const Eigen::Matrix3d& R) {
  EulerZYX e;
  const double cb = std::hypot(R(0, 0), R(1, 0));
  e.pitch = std::atan2(-R(2, 0), cb);
  if (cb > 1e-12) {
    e.yaw = std::atan2(R(1, 0), R(0, 0));
    e.roll = std::atan2(R(2, 1), R(2, 2));
  } else {
    // Gimbal lock: only yaw -/+ roll is observable; put it all in yaw (R01 = -sin(yaw), R11 = cos(yaw)).
    e.yaw = std::atan2(-R(0, 1), R(1, 1));
    e.roll = 0;
  }
  return e;
}

Eigen::Isometry3d transform_from_delta(const PoseDelta& d) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = rotation_from_euler(EulerZYX{d[5], d[4], d[3]});
  T.translation() = d.head<3>();
  return T;
}

PoseDelta delta_from_transform(const Eigen::Isometry3d& T) {
  const EulerZYX e = euler_from_rotation(T.linear());
  PoseDelta d;
  d << T.translation(), e.roll, e.pitch, e.yaw;
  return d;
}

Eigen::Matrix<double, 6, 6> propagate_pose_covariance(const Eigen::Matrix<double, 6, 6>& cov, const Eigen::Isometry3d& M,
                                                      const Eigen::Matrix<double, 6, 6>& motion_cov) {
  const Eigen::Matrix3d R = M.linear();
  const Eigen::Vector3d t = M.translation();
  Eigen::Matrix3d tx;
  tx << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
  Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
  A.topLeftCorner<3, 3>() = R;
  A.topRightCorner<3, 3>() = tx * R;
  A.bottomRightCorner<3, 3>() = R;
  return A * cov * A.transpose() + motion_cov;
}

}  // namespace dub4
