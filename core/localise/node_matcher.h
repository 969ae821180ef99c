#pragma once
// One localisation attempt (thesis §4.3.2): the live frame's features against one map node's
// landmarks. Associations come from descriptor matching, inside a window around each landmark's
// projection when a prior T_live_node is given, else over the whole frame (mutual best with a ratio
// test); then P3P-RANSAC and Gauss-Newton (RobustPoseEstimator) give T_live_node. Allocation-free
// after construction; one matcher per worker thread.
#include <Eigen/Geometry>
#include <cstdint>

#include "core/common/fixed_vector.h"
#include "core/geometry/camera.h"
#include "core/geometry/robust_pose.h"
#include "core/features/descriptor_distance.h"
#include "core/localise/map_landmark.h"
#include "core/patch/patch_detector.h"

namespace dub4 {

struct LiveFeature {
  Eigen::Vector2f uv = Eigen::Vector2f::Zero();  // live left image, pixels
  FeatureType type = FeatureType::BriefGray;
  FeatureDescriptor descriptor;
};

// A live feature matches only landmarks of its own cue. Distance (descriptor_distance): Hamming bits
// for BRIEF; for SURF the squared L2 distance of the int8 descriptors (unit vectors times 127), so
// SURF's ratio compares squared distances (0.72 is a ratio of 0.85 on distances).
struct CueMatchConfig {
  int max_distance = 64;
  float ratio = 0.85f;  // best < ratio * second best
};

// The patch cue (thesis §6.3, §7.3.4): each of the place's detectors searches the live ACF image in a
// window around its landmark's projection through the prior, as large as the prior's uncertainty
// makes that projection; its best score above `threshold` is one association.
struct PatchMatchConfig {
  // A low score (< 0, as the thesis): the training negatives score -1 and below, so anything above is
  // not clearly a negative; the best position inside the small window is taken, the solve rejects the rest.
  float threshold = -1.0f;
  // ... and at least this far above the lowest score of its window: a detector whose response is flat
  // over the window (a blank or saturated image scores its bias everywhere) has found nothing.
  float min_peak = 0.5f;
  float window_sigmas = 3;    // window radius: this many 1-sigma of the projected prior, in cells
  // Radius bounds in cells. VO's covariance is optimistic (it holds no drift), so the window the
  // prior's covariance gives is floored at 6 cells (24 px, about 4 ms for 200 detectors, bench_patch);
  // the largest is the miner's aliasing window.
  int min_window_cells = 6, max_window_cells = 8;
  // With at least this many patch associations RANSAC draws its first half of samples from them alone
  // (fig. 7.10: the patches' few outliers give a coarse pose that selects the point inliers).
  int sample_first = 6;
};

// One attempt's patch input: the live left image's ACF, the bank of the node's place, and the place
// frame's pose in the node's frame.
struct PatchInput {
  AcfView acf;
  const PatchLandmark* bank = nullptr;
  int count = 0;
  Eigen::Isometry3d T_node_place = Eigen::Isometry3d::Identity();
  const Eigen::Matrix<double, 6, 6>* prior_covariance = nullptr;  // of T_live_node (Delta coordinates); null: smallest window
};

struct NodeMatchConfig {
  float window_px = 40;      // around a landmark's predicted position, with a prior
  CueMatchConfig cue[kPointCueCount] = {{64, 0.85f}, {64, 0.85f}, {4000, 0.72f}, {4000, 0.72f}};
  int min_inliers = 25;      // failure check (iii) of §3.2.1
  // ... for the patch cue, whose detections are few and seldom wrong: check (iii) passes when
  // point_inliers / min_inliers + patch_inliers / min_patch_inliers >= 1 (with points alone, as before).
  int min_patch_inliers = 10;
  double max_inlier_rms_px = 1.5;  // failure check (ii)
  bool iteration_limit_fails = true;  // failure check (i): a solve stopped at max_iterations has not converged
  double max_range_m = 60;   // landmarks further than this from the live camera are not tried
  RansacConfig ransac{2.0, 0.999, 200, 12};  // tolerance_scale: match() takes the solver's
  SolverConfig solver;
  PatchMatchConfig patch;
};

enum class MatchStatus : std::uint8_t { Ok, TooFewAssociations, RansacFailed, NotConverged, HighRms, TooFewInliers };
const char* match_status_name(MatchStatus s);

struct NodeMatch {
  MatchStatus status = MatchStatus::TooFewAssociations;
  Eigen::Isometry3d T_live_node = Eigen::Isometry3d::Identity();
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  int associations = 0, inliers = 0;
  int inliers_by_type[kFeatureTypeCount] = {};  // of `inliers`, per cue
  double inlier_rms_px = 0;
  bool ok() const { return status == MatchStatus::Ok; }
};

class NodeMatcher {
 public:
  // max_patches: the most patch detectors one attempt may run (0: no patch cue).
  NodeMatcher(const MonoCamera& camera, int image_width, int image_height, int max_live, int max_landmarks,
              int max_patches = 0);

  // prior: T_live_node guess (nullptr: none). seed: the RANSAC stream (per frame and candidate, so
  // the result does not depend on which worker ran it). patches (nullable): the patch cue, used only
  // with a prior (detectors search near their predicted position only).
  NodeMatch match(const LiveFeature* live, int n_live, const MapLandmark* landmarks, int n_landmarks,
                  const Eigen::Isometry3d* prior, const NodeMatchConfig& cfg, std::uint64_t seed,
                  const PatchInput* patches = nullptr);

 private:
  void index_live(const LiveFeature* live, int n);
  // Fill lm_best_/lm_dist_ (-1: no acceptable match) for landmarks [0, m).
  void match_windowed(const LiveFeature* live, const MapLandmark* lms, int m, const Eigen::Isometry3d& prior,
                      const NodeMatchConfig& cfg);
  void match_global(const LiveFeature* live, int n, const MapLandmark* lms, int m, const NodeMatchConfig& cfg);
  // Keeps mutual best pairs and builds the associations.
  int build_associations(const LiveFeature* live, int n, const MapLandmark* lms, int m);
  // Appends the patch associations (before any point's); returns how many.
  int detect_patches(const PatchInput& in, const Eigen::Isometry3d& prior, const NodeMatchConfig& cfg);

  MonoCamera cam_;
  int width_, height_, cell_ = 32, grid_w_, grid_h_, max_patches_;
  // Live features bucketed by cue, then by cell: cue t's cell c is cell_start_[t * cells + c].
  BoundedVector<int> cell_start_, cell_fill_, cell_items_;
  BoundedVector<int> best_for_live_, best_dist_for_live_;  // mutual check: the landmark each live feature took
  BoundedVector<int> lm_best_, lm_dist_;                   // each landmark's best live feature and distance
  BoundedVector<Association> assoc_;
  BoundedVector<std::uint8_t> mask_;
  RobustPoseEstimator estimator_;
};

}  // namespace dub4
