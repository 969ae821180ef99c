#pragma once
// RANSAC over P3P hypotheses (thesis §2.2.1): every P3P solution is a candidate model, scored by its
// inlier count (ties broken by the truncated squared error). The trial count adapts to the best
// inlier ratio w seen so far, k = log(1 - z) / log(1 - w^3), capped at max_iterations.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>

#include "core/geometry/association.h"
#include "core/geometry/camera.h"

namespace dub4 {

struct RansacConfig {
  double inlier_threshold_px = 2.0;
  double confidence = 0.999;  // z: probability of drawing at least one all-inlier sample
  int max_iterations = 300;   // hard cap on samples drawn
  int min_inliers = 8;        // fewer than this and the result is not ok
  // Per FeatureType: an association is an inlier within inlier_threshold_px times its cue's scale
  // (a patch sits to a few pixels, a corner to one).
  double tolerance_scale[kFeatureTypeCount] = {1, 1, 1, 1, 1};
  // The first prefix_iterations samples are drawn only from associations [0, sample_prefix): a caller
  // puts its most reliable cue first (thesis fig. 7.10: the patches' pose finds the point inliers).
  int sample_prefix = 0, prefix_iterations = 0;
};

struct RansacResult {
  Eigen::Isometry3d T_live_ref = Eigen::Isometry3d::Identity();
  int inliers = 0;
  int iterations = 0;  // samples drawn
  bool ok = false;     // a model with at least min_inliers inliers was found
};

// Samples only associations with finite values and w != 0 (points at infinity fix no position) but
// scores all of them. Deterministic: the random stream depends only on seed. inlier_mask (nullable)
// receives n flags for the returned model. Allocates nothing.
RansacResult ransac_pose(const Association* a, int n, const MonoCamera& cam, const RansacConfig& cfg,
                         std::uint64_t seed, std::uint8_t* inlier_mask);

}  // namespace dub4
