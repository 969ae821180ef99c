#pragma once
// Synthetic pose problems for the geometry tests and bench: a camera on the vehicle, a true
// T_live_ref and landmarks seen by the live camera (optionally at infinity, noisy, or replaced by
// random outliers).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "core/geometry/association.h"
#include "core/geometry/camera.h"
#include "core/geometry/euler.h"

namespace dub4::test {

constexpr double kImageWidth = 640, kImageHeight = 480;

// A forward camera 1.5 m ahead, 0.3 m left and 1.2 m up on the vehicle, pitched down 5 degrees.
inline MonoCamera test_camera() {
  MonoCamera cam;
  cam.fx = 520;
  cam.fy = 510;
  cam.cx = 322;
  cam.cy = 238;
  Eigen::Matrix3d vehicle_from_camera_axes;  // columns: camera x (right), y (down), z (forward) in vehicle axes
  vehicle_from_camera_axes << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  const Eigen::Matrix3d tilt = rotation_from_euler(EulerZYX{0.0, -5 * std::numbers::pi / 180, 0.0});
  Eigen::Isometry3d T_vehicle_camera = Eigen::Isometry3d::Identity();
  T_vehicle_camera.linear() = tilt * vehicle_from_camera_axes;
  T_vehicle_camera.translation() = Eigen::Vector3d(1.5, -0.3, -1.2);
  cam.T_camera_vehicle = T_vehicle_camera.inverse();
  return cam;
}

inline double uniform(std::mt19937& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

// Yaw, pitch, roll up to max_angle and translation up to max_translation per axis.
inline Eigen::Isometry3d random_pose(std::mt19937& rng, double max_translation, double max_angle) {
  PoseDelta d;
  for (int i = 0; i < 3; ++i) d[i] = uniform(rng, -max_translation, max_translation);
  for (int i = 3; i < 6; ++i) d[i] = uniform(rng, -max_angle, max_angle);
  return transform_from_delta(d);
}

inline Eigen::Vector2d project(const MonoCamera& cam, const Eigen::Vector3d& p_camera) {
  return {cam.fx * p_camera.x() / p_camera.z() + cam.cx, cam.fy * p_camera.y() / p_camera.z() + cam.cy};
}

struct SceneOptions {
  int count = 100;
  double min_depth = 3, max_depth = 40;  // metres along the optical axis
  double fraction_at_infinity = 0;
  double noise_px = 0;        // Gaussian, per axis, scaled by sigma_scale[type]
  double fraction_patch = 0;  // the rest are Brief
  double patch_noise_scale = 1;
};

// Landmarks seen by the live camera at random pixels and depths, expressed in the reference frame.
// Finite points get a random homogeneous scale w in [0.5, 2] to exercise the homogeneous maths.
inline std::vector<Association> make_scene(std::mt19937& rng, const MonoCamera& cam,
                                           const Eigen::Isometry3d& T_live_ref, const SceneOptions& o) {
  const Eigen::Isometry3d T_ref_camera = (cam.T_camera_vehicle * T_live_ref).inverse();
  std::normal_distribution<double> noise(0, 1);
  std::vector<Association> out;
  for (int i = 0; i < o.count; ++i) {
    const Eigen::Vector2d uv(uniform(rng, 0, kImageWidth), uniform(rng, 0, kImageHeight));
    const Eigen::Vector3d ray((uv.x() - cam.cx) / cam.fx, (uv.y() - cam.cy) / cam.fy, 1);
    Association a;
    if (uniform(rng, 0, 1) < o.fraction_at_infinity) {
      a.X << T_ref_camera.linear() * ray.normalized(), 0;
    } else {
      const double w = uniform(rng, 0.5, 2);
      a.X << w * (T_ref_camera * (uniform(rng, o.min_depth, o.max_depth) * ray)), w;
    }
    const bool patch = uniform(rng, 0, 1) < o.fraction_patch;
    a.type = patch ? FeatureType::Patch : FeatureType::BriefGray;
    const double sigma = o.noise_px * (patch ? o.patch_noise_scale : 1);
    a.uv = uv + sigma * Eigen::Vector2d(noise(rng), noise(rng));
    out.push_back(a);
  }
  return out;
}

// Wrong data associations for i in [first, a.size()): the landmark is real, the pixel is random.
inline void make_outliers(std::mt19937& rng, std::vector<Association>& a, std::size_t first) {
  for (std::size_t i = first; i < a.size(); ++i)
    a[i].uv = Eigen::Vector2d(uniform(rng, 0, kImageWidth), uniform(rng, 0, kImageHeight));
}

// Translation and rotation-angle difference between two poses.
inline double translation_error(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm();
}
inline double rotation_error(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear() * b.linear().transpose()).angle();
}

}  // namespace dub4::test
