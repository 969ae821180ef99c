#pragma once
// Rectified stereo calibration, as read from a log's calib.yml (hal parses it; core only uses it).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>

#include "core/geometry/camera.h"

namespace dub4 {

struct StereoCalib {
  int width = 0;
  int height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;  // rectified intrinsics K, shared by both cameras
  double baseline = 0;                    // metres, left to right camera along camera +x
  // Left camera frame (x right, y down, z forward) into vehicle frame (X forward, Y right, Z down).
  Eigen::Isometry3d T_vehicle_camera = Eigen::Isometry3d::Identity();
  // Peak wavelengths (nm) of the image channels in file order: channel 0 = R, 1 = G, 2 = B.
  std::array<double, 3> channel_wavelength_nm{620.0, 540.0, 470.0};
  double invariance_alpha = 0;            // eq. 2.46, from the wavelengths

  Eigen::Matrix3d K() const;
};

// alpha of eq. 2.46: 1/l2 = alpha/l1 + (1 - alpha)/l3 with l1 < l2 < l3 (blue, green, red).
double invariance_alpha_from_wavelengths(double l1_nm, double l2_nm, double l3_nm);

// Checks that a calibration is physically usable; returns nullptr if so, else what is wrong.
const char* validate_calib(const StereoCalib& calib);

// A fingerprint of what makes a map usable with a camera: image size, intrinsics, baseline and the
// camera-to-vehicle transform, each rounded (1e-6 px / m / rad) so that a calibration written as text
// and read back hashes the same. Maps record it; the pod refuses a map made with another camera.
std::uint64_t calib_hash(const StereoCalib& calib);

// The left camera as the pose solver sees it.
MonoCamera left_camera(const StereoCalib& calib);

// True when channel 0 holds the longest wavelength (R, G, B order), false for B, G, R.
inline bool rgb_channel_order(const StereoCalib& c) { return c.channel_wavelength_nm[0] >= c.channel_wavelength_nm[2]; }

// Rotation taking camera axes (x right, y down, z forward) to vehicle axes (X fwd, Y right, Z down).
Eigen::Matrix3d camera_to_vehicle_axes();

}  // namespace dub4
