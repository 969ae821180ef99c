#pragma once
// Synthetic raw stereo rigs (EuRoC-like distortion) shared by the rectification and EuRoC tests.
#include <Eigen/Geometry>
#include <cmath>

#include "core/camera/rectification.h"

namespace dub4::test {

// Two cameras ~1.5 deg apart, 0.11 m baseline, EuRoC-strength distortion. `scale` shrinks the
// 752 x 480 EuRoC geometry (intrinsics and image size) for fast file tests.
inline RawStereoRig euroc_like_rig(double scale = 1.0) {
  RawStereoRig rig;
  rig.width = int(std::lround(752 * scale));
  rig.height = int(std::lround(480 * scale));
  rig.left = {458.654 * scale, 457.296 * scale, 367.215 * scale, 248.375 * scale, -0.28, 0.07, 2e-4, 1e-5};
  rig.right = {457.587 * scale, 456.134 * scale, 379.999 * scale, 255.238 * scale, -0.283, 0.074, -1.2e-4, 3e-5};
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(1.5 * M_PI / 180.0, Eigen::Vector3d(0.3, 1.0, 0.2).normalized()).toRotationMatrix();
  const Eigen::Vector3d right_centre_in_left = 0.11 * Eigen::Vector3d(1.0, 0.012, -0.018).normalized();
  rig.T_right_left.linear() = R;
  rig.T_right_left.translation() = -R * right_centre_in_left;
  rig.T_vehicle_left.linear() =
      camera_to_vehicle_axes() * Eigen::AngleAxisd(0.04, Eigen::Vector3d(1, 0.5, 0).normalized()).toRotationMatrix();
  rig.T_vehicle_left.translation() = Eigen::Vector3d(0.3, -0.05, -1.2);
  return rig;
}

}  // namespace dub4::test
