#include "core/geometry/ransac_pose.h"

#include "core/common/splitmix64.h"

#include <algorithm>
#include <cmath>

#include "core/geometry/p3p.h"
#include "core/geometry/pose_solver.h"

namespace dub4 {
namespace {

bool can_be_sampled(const Association& a) { return a.X[3] != 0 && a.X.allFinite() && a.uv.allFinite(); }

// Three distinct samplable indices by rejection; false if they are too rare to find quickly.
bool draw_sample(SplitMix64& rng, const Association* a, int n, int idx[3]) {
  if (n <= 0) return false;
  for (int k = 0; k < 3; ++k) {
    bool found = false;
    for (int attempt = 0; attempt < 64 && !found; ++attempt) {
      const int i = rng.below(n);
      found = can_be_sampled(a[i]) && (k < 1 || idx[0] != i) && (k < 2 || idx[1] != i);
      if (found) idx[k] = i;
    }
    if (!found) return false;
  }
  return true;
}

struct Score {
  int inliers = 0;
  int samplable_inliers = 0;  // the inlier ratio that matters for the trial count excludes w = 0
  double error = 0;           // sum of min(e^2, threshold^2): breaks ties between equal counts
  bool better_than(const Score& o) const { return inliers > o.inliers || (inliers == o.inliers && error < o.error); }
};

// Squared pixel error of a[i] under camera-from-reference (R, t); false if it does not project.
bool squared_error(const Association& a, const MonoCamera& cam, const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                   double& e2) {
  Eigen::Vector2d uv;
  if (!project_to_image(cam, R * a.X.head<3>() + t * a.X[3], uv)) return false;
  e2 = (a.uv - uv).squaredNorm();
  return e2 == e2;  // false for NaN
}

// Stops early once the model can no longer reach best.inliers.
Score score_model(const Association* a, int n, const MonoCamera& cam, const Eigen::Matrix3d& R,
                  const Eigen::Vector3d& t, const double* threshold2, int best_inliers) {
  Score s;
  for (int i = 0; i < n; ++i) {
    double e2;
    const double th2 = threshold2[int(a[i].type) < kFeatureTypeCount ? int(a[i].type) : 0];
    if (squared_error(a[i], cam, R, t, e2) && e2 <= th2) {
      ++s.inliers;
      s.samplable_inliers += a[i].X[3] != 0;
      s.error += e2 * (threshold2[0] / th2);  // in the first cue's pixels
    } else {
      s.error += threshold2[0];
      if (s.inliers + (n - 1 - i) < best_inliers) break;
    }
  }
  return s;
}

int trials_needed(double inlier_ratio, double confidence, int cap) {
  const double all_inlier = inlier_ratio * inlier_ratio * inlier_ratio;
  if (all_inlier >= 1) return 0;
  const double k = std::log(1 - confidence) / std::log(1 - all_inlier);
  return k < cap ? static_cast<int>(std::ceil(k)) : cap;  // NaN or infinite -> cap
}

}  // namespace

RansacResult ransac_pose(const Association* a, int n, const MonoCamera& cam, const RansacConfig& cfg,
                         std::uint64_t seed, std::uint8_t* inlier_mask) {
  RansacResult result;
  for (int i = 0; inlier_mask && i < n; ++i) inlier_mask[i] = 0;
  int samplable = 0;
  for (int i = 0; i < n; ++i) samplable += can_be_sampled(a[i]);
  if (samplable < 3 || !cam.T_camera_vehicle.matrix().allFinite()) return result;

  const Eigen::Matrix3d K_inv_scale = Eigen::Vector3d(1 / cam.fx, 1 / cam.fy, 1).asDiagonal();
  const Eigen::Vector3d principal(cam.cx, cam.cy, 0);
  double threshold2[kFeatureTypeCount];
  for (int k = 0; k < kFeatureTypeCount; ++k) {
    const double th = cfg.inlier_threshold_px * (cfg.tolerance_scale[k] > 0 ? cfg.tolerance_scale[k] : 1.0);
    threshold2[k] = th * th;
  }
  const auto th2_of = [&threshold2](const Association& x) {
    return threshold2[int(x.type) < kFeatureTypeCount ? int(x.type) : 0];
  };
  int prefix_samplable = 0;
  for (int i = 0; i < std::min(cfg.sample_prefix, n); ++i) prefix_samplable += can_be_sampled(a[i]);
  const int prefix = prefix_samplable >= 3 ? std::min(cfg.sample_prefix, n) : 0;
  SplitMix64 rng(seed);

  Score best;
  best.error = INFINITY;
  Eigen::Matrix3d best_R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d best_t = Eigen::Vector3d::Zero();
  bool have_model = false;
  int needed = cfg.max_iterations;
  while (result.iterations < needed) {
    ++result.iterations;
    int idx[3];
    const bool from_prefix = prefix > 0 && result.iterations <= cfg.prefix_iterations;
    if (!draw_sample(rng, a, from_prefix ? prefix : n, idx)) continue;
    Eigen::Vector3d bearings[3], points[3];
    for (int k = 0; k < 3; ++k) {
      const Association& s = a[idx[k]];
      bearings[k] = K_inv_scale * (Eigen::Vector3d(s.uv.x(), s.uv.y(), 1) - principal);  // camera-frame ray
      points[k] = s.X.head<3>() / s.X[3];
    }
    Eigen::Matrix3d R[kMaxP3PSolutions];
    Eigen::Vector3d t[kMaxP3PSolutions];
    const int solutions = solve_p3p(bearings, points, R, t);
    for (int m = 0; m < solutions; ++m) {
      const Score s = score_model(a, n, cam, R[m], t[m], threshold2, best.inliers);
      if (!s.better_than(best)) continue;
      best = s;
      best_R = R[m];
      best_t = t[m];
      have_model = true;
      needed =
          trials_needed(static_cast<double>(best.samplable_inliers) / samplable, cfg.confidence, cfg.max_iterations);
    }
  }
  if (!have_model) return result;

  // P3P found the camera pose x_cam = R X + t = T_camera_vehicle * T_live_ref * X.
  Eigen::Isometry3d T_camera_ref = Eigen::Isometry3d::Identity();
  T_camera_ref.linear() = best_R;
  T_camera_ref.translation() = best_t;
  result.T_live_ref = cam.T_camera_vehicle.inverse() * T_camera_ref;
  for (int i = 0; i < n; ++i) {
    double e2;
    const bool inlier = squared_error(a[i], cam, best_R, best_t, e2) && e2 <= th2_of(a[i]);
    if (inlier_mask) inlier_mask[i] = inlier ? 1 : 0;
    result.inliers += inlier;
  }
  result.ok = result.inliers >= cfg.min_inliers;
  return result;
}

}  // namespace dub4
