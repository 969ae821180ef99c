#pragma once
// Raw stereo rigs: two pinhole cameras with radial-tangential distortion and their relative pose,
// rectified to the shared-K, baseline-along-x StereoCalib the rest of dub4 works in.
// Everything heavy (rotations, K, maps) is computed once at init; per frame only remap_bilinear runs,
// on caller-owned buffers, allocating nothing.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "core/camera/stereo_calib.h"
#include "core/image/image_view.h"

namespace dub4 {

// Pinhole intrinsics (pixels; integer coordinates are pixel centres) and radial-tangential distortion
// of normalized coordinates (x, y) = (X/Z, Y/Z), r^2 = x^2 + y^2 (the OpenCV / Kalibr convention):
//   xd = x (1 + k1 r^2 + k2 r^4) + 2 p1 x y + p2 (r^2 + 2 x^2)
//   yd = y (1 + k1 r^2 + k2 r^4) + p1 (r^2 + 2 y^2) + 2 p2 x y
struct PinholeDistorted {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0;
};

struct RawStereoRig {
  int width = 0, height = 0;  // both cameras; the rectified images have the same size
  PinholeDistorted left, right;
  Eigen::Isometry3d T_right_left = Eigen::Isometry3d::Identity();    // left-camera coords -> right-camera coords
  Eigen::Isometry3d T_vehicle_left = Eigen::Isometry3d::Identity();  // left-camera coords -> vehicle coords
};

enum class StereoSide { left, right };

// What rectification gives: the rectified calibration and the rotation of each raw camera into its
// rectified camera (same centre). calib carries the default wavelengths and their alpha; a caller
// with other channels overwrites both.
struct StereoRectification {
  StereoCalib calib;
  Eigen::Matrix3d R_rect_left = Eigen::Matrix3d::Identity();   // raw left coords -> rectified left coords
  Eigen::Matrix3d R_rect_right = Eigen::Matrix3d::Identity();  // raw right coords -> rectified right coords
  const Eigen::Matrix3d& rotation(StereoSide side) const {
    return side == StereoSide::left ? R_rect_left : R_rect_right;
  }
};

// Checks that a rig is physically usable and rectifiable; nullptr if so, else what is wrong.
const char* validate_raw_rig(const RawStereoRig& rig);

// Bouguet-style rectification: each camera turns by half the relative rotation, then both turn so the
// baseline lies along +x (the right camera at +x of the left). The shared K has fx = fy and is chosen
// so that every rectified pixel sees the inside of both raw images (no black border, "alpha 0"): the
// largest axis-aligned rectangle inside both undistorted image outlines is scaled and centred onto the
// full width x height image. Returns nullptr, or what is wrong (then `out` is untouched).
const char* compute_rectification(const RawStereoRig& rig, StereoRectification& out);

// The distortion model on normalized coordinates, and its inverse by a fixed number of Newton steps
// (converges to < 1e-12 for EuRoC-strength distortion inside the image).
Eigen::Vector2d distort_normalized(const PinholeDistorted& cam, const Eigen::Vector2d& undistorted);
Eigen::Vector2d undistort_normalized(const PinholeDistorted& cam, const Eigen::Vector2d& distorted);

// Raw pixel <-> ray in that camera's (raw) coordinates.
Eigen::Vector2d project_distorted(const PinholeDistorted& cam, const Eigen::Vector3d& point_camera);  // needs z > 0
Eigen::Vector3d unproject_distorted(const PinholeDistorted& cam, const Eigen::Vector2d& raw_pixel);   // z = 1

// A raw pixel of one camera in rectified pixel coordinates of the same side.
Eigen::Vector2d rectify_point(const RawStereoRig& rig, const StereoRectification& rect, StereoSide side,
                              const Eigen::Vector2d& raw_pixel);

// For each rectified pixel (row-major, width x height) the raw pixel it samples; -1 where none.
struct RectifyMaps {
  int width = 0, height = 0;
  std::vector<float> map_x, map_y;
};

// Init only (allocates the maps).
void build_rectify_maps(const RawStereoRig& rig, const StereoRectification& rect, StereoSide side, RectifyMaps& out);

// dst(x, y) = bilinear src(map_x[i], map_y[i]), i = y * dst.width + x; a sample outside
// [0, src.width - 1] x [0, src.height - 1] gives 0. src and dst have the same channels (1 or 3); with
// anything else dst is left as it was. Allocates nothing.
void remap_bilinear(ConstImageU8 src, const float* map_x, const float* map_y, ImageU8 dst);

}  // namespace dub4
