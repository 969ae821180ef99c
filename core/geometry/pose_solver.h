#pragma once
// Gauss-Newton pose refinement with Huber M-estimation (thesis §2.2.2-2.2.4). The state is T_live_ref,
// mapping reference-frame vehicle coordinates into the live vehicle frame; each iteration solves the
// normal equations (eq. 2.17) for the perturbation Delta (euler.h) and folds it in: T <- T(Delta) * T.
// Prediction (eq. 2.22, homogeneous X): h(X) = K(T_camera_vehicle * T_live_ref * X).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>

#include "core/geometry/association.h"
#include "core/geometry/camera.h"
#include "core/geometry/euler.h"

namespace dub4 {

struct SolverConfig {
  int max_iterations = 15;
  // Huber threshold on the pixel error norm per FeatureType; weight 1 below it, k/|e| above it.
  // Per FeatureType (brief-gray, brief-inv, surf-gray, surf-inv, patch); a cue's weight in the joint
  // solve is 1 / sigma^2. SURF's blob centres are interpolated over scale, so they sit less exactly
  // than a corner; the invariant image is noisier than the grayscale one in dark regions.
  double huber_k[kFeatureTypeCount] = {1.5, 1.5, 2.0, 2.0, 3.0};    // px
  double sigma_px[kFeatureTypeCount] = {1.0, 1.2, 1.5, 1.5, 4.0};  // isotropic measurement noise, P_C = sigma^2 I
  double step_tolerance = 1e-6;                          // converged when |Delta| falls below this (1 um, 1 urad)
  double inlier_threshold_px = 3.0;                      // for the reported inlier count, RMS and mask
  // Per FeatureType: an inlier is within inlier_threshold_px times this, and its error counts in the
  // RMS divided by it (in corner pixels): a patch detection sits to a few pixels (a quarter-resolution
  // ACF cell), so the failure checks judge it by its own accuracy. RANSAC takes the same scales.
  double tolerance_scale[kFeatureTypeCount] = {1, 1, 1, 1, 4};
  int min_associations = 6;
};

enum class SolveStatus { Converged, MaxIterations, TooFewAssociations, Degenerate, NotFinite };

struct PoseSolution {
  Eigen::Isometry3d T_live_ref = Eigen::Isometry3d::Identity();
  // (J^T W P^-1 J)^-1 at the solution, in Delta coordinates, W the final Huber weights (eq. 2.18).
  // Only meaningful when status is Converged or MaxIterations; zero otherwise.
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  int inliers = 0;           // associations with pixel error <= inlier_threshold_px
  double inlier_rms_px = 0;  // RMS pixel error norm over those (each divided by its tolerance_scale)
  int iterations = 0;        // Gauss-Newton steps taken
  double cost = 0;           // sum of Huber costs rho(r) (1/2 r^2 form) of the Mahalanobis errors
  SolveStatus status = SolveStatus::NotFinite;
};

// Pinhole projection of a camera-frame point (x right, y down, z forward). False when the point is
// behind the camera or nearly perpendicular to the optical axis, where the projection is meaningless.
inline bool project_to_image(const MonoCamera& cam, const Eigen::Vector3d& p, Eigen::Vector2d& uv) {
  if (!(p.z() > 0) || !(p.z() * p.z() > 1e-6 * p.squaredNorm())) return false;
  const double iz = 1.0 / p.z();
  uv = Eigen::Vector2d(cam.fx * p.x() * iz + cam.cx, cam.fy * p.y() * iz + cam.cy);
  return true;
}

// Error e = uv - h(T(Delta) * T_live_ref * X) at Delta = 0 (eq. 2.10) and, if jacobian is non-null,
// the prediction Jacobian J = dh/dDelta (eqs. 2.23, 2.29-2.39; translation columns scaled by w), so
// de/dDelta = -J. Returns false, leaving the outputs untouched, when X does not project.
bool association_error(const Association& a, const MonoCamera& cam, const Eigen::Isometry3d& T_live_ref,
                       Eigen::Vector2d& error, Eigen::Matrix<double, 2, 6>* jacobian);

// Refines T_init over associations a[0..n). inlier_mask (nullable) receives n flags (1 = inlier at
// the returned pose). All inputs must be finite, else NotFinite and nothing is solved.
PoseSolution solve_pose(const Association* a, int n, const MonoCamera& cam, const Eigen::Isometry3d& T_init,
                        const SolverConfig& cfg, std::uint8_t* inlier_mask);

// The same over a rig: association i is seen by cams[a[i].camera] (e.g. left and right of a stereo
// pair, each with its own T_camera_vehicle); associations naming a camera >= ncams are ignored. The
// single-camera form above is this with ncams = 1.
PoseSolution solve_pose(const Association* a, int n, const MonoCamera* cams, int ncams, const Eigen::Isometry3d& T_init,
                        const SolverConfig& cfg, std::uint8_t* inlier_mask);

}  // namespace dub4
