#pragma once
// The live camera as the pose solver sees it: pinhole intrinsics (rectified) and where the camera sits
// on the vehicle. Projection follows thesis eq. 2.22: h = K(C(T * X)).
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace dub4 {

struct MonoCamera {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  Eigen::Isometry3d T_camera_vehicle = Eigen::Isometry3d::Identity();  // vehicle -> camera coordinates
};

}  // namespace dub4
