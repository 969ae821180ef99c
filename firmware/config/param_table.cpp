// The pod's parameter table: every name, default, range and meaning, declared once. Ranges bound what
// the modules accept (or clamp to) and keep capacities within what the OpenCV YAML reader can hold
// (32-bit signed integers).
#include "firmware/config/param_table.h"

#include <array>

namespace dub4::config {
namespace {

using C = PodConfig&;
constexpr double kMaxInt = 2147483647.0;

// Strings are one line of printable text, so the YAML writer never needs more than \" and \\.
const char* printable(const std::string& s) {
  for (unsigned char ch : s)
    if (ch < 0x20 || ch == 0x7f) return "must be one line of printable text";
  return nullptr;
}

bool has_argument(const std::string& s, std::string_view prefix) {
  return s.size() > prefix.size() && s.compare(0, prefix.size(), prefix) == 0;
}

// The forms hal's factories accept (hal/can/can_bus_factory.h); they parse it again at open.
const char* camera_form(const std::string& s) {
  if (const char* why = printable(s)) return why;
  return s.empty() || has_argument(s, "log:") ? nullptr : "must be log:DIR (or empty: not set)";
}

const char* can_form(const std::string& s) {
  if (const char* why = printable(s)) return why;
  return s == "none" || has_argument(s, "socketcan:") || has_argument(s, "candump:")
             ? nullptr
             : "must be socketcan:IFACE, candump:FILE or none";
}

constexpr Range kPositive{0, 1000, true};   // rates, radii, pixel windows
constexpr Range kPixels{0, 100, true};      // thresholds and noise in pixels
constexpr Range kRatio{0, 1, true};         // (0, 1]
constexpr Range kHamming{0, 256};           // BRIEF-256 distance
constexpr Range kCount16{1, 65536};         // per-frame feature and landmark capacities
constexpr Range kMinPoints{3, 65536};       // a pose needs three points
constexpr Range kIterations{1, 1000};

const std::array kParams = {
    // Pod loop.
    Param{"pod.rate_hz", [](C c) -> FieldRef { return &c.pod.rate_hz; }, "16", {0, 1000},
          "camera frames per second the frame loop runs at (frame deadline = 1 / rate; 0: as fast as frames come, 1/16 s)"},
    Param{"pod.status_rate_hz", [](C c) -> FieldRef { return &c.pod.status_rate_hz; }, "10", kPositive,
          "status frames per second on CAN"},
    Param{"pod.sensor_timeout_periods", [](C c) -> FieldRef { return &c.pod.sensor_timeout_periods; }, "3",
          {1, 1000}, "frame periods without a frame before the camera counts as lost"},
    Param{"pod.start_node", [](C c) -> FieldRef { return &c.pod.start_node; }, "0", {0, kMaxInt},
          "bundle node where the pod starts (no place recognition yet)"},
    Param{"pod.camera", [](C c) -> FieldRef { return &c.pod.camera; }, "", {}, "camera source: log:DIR; empty: not set",
          camera_form},
    Param{"pod.can", [](C c) -> FieldRef { return &c.pod.can; }, "none", {},
          "CAN output: socketcan:IFACE, candump:FILE or none", can_form},
    Param{"pod.mlockall", [](C c) -> FieldRef { return &c.pod.mlockall; }, "true", {},
          "lock all pages after init so no frame waits on a page fault"},
    Param{"pod.publish_margin_ms", [](C c) -> FieldRef { return &c.pod.publish_margin_ms; }, "2", {0, 1000},
          "kept free at the end of the frame period for CAN output, milliseconds"},
    Param{"pod.clock", [](C c) -> FieldRef { return &c.pod.clock; }, "wall", {},
          "frame clock: wall (a vehicle) or virtual (modelled costs against the same budget: deterministic replay)"},
    Param{"pod.pose_records", [](C c) -> FieldRef { return &c.pod.pose_records; }, "4096", {1, 1 << 24},
          "capacity: the last poses kept in memory, and the queue in front of the pose log file"},
    Param{"pod.latency_bin_us", [](C c) -> FieldRef { return &c.pod.latency_bin_us; }, "50", {1, 1000000},
          "frame latency histogram: bin width (median and p99 are exact to it), microseconds"},
    Param{"pod.latency_range_ms", [](C c) -> FieldRef { return &c.pod.latency_range_ms; }, "1000", {1, 3600000},
          "frame latency histogram: range; longer frames count in its last bin (the maximum is exact), milliseconds"},

    // Visual odometry (core/vo/visual_odometry.h).
    Param{"vo.max_raw_corners", [](C c) -> FieldRef { return &c.vo.max_raw_corners; }, "8000", {1, 1 << 20},
          "capacity: FAST corners kept before bucketing"},
    Param{"vo.max_features", [](C c) -> FieldRef { return &c.vo.max_features; }, "1500", kCount16,
          "capacity: features per frame after bucketing"},
    Param{"vo.fast.threshold", [](C c) -> FieldRef { return &c.vo.fast.threshold; }, "20", {1, 254},
          "FAST-9 intensity threshold, grey levels"},
    Param{"vo.fast.border", [](C c) -> FieldRef { return &c.vo.fast.border; }, "16", {3, 256},
          "pixels at the image edge not tested for corners"},
    Param{"vo.fast.nonmax", [](C c) -> FieldRef { return &c.vo.fast.nonmax; }, "true", {},
          "3x3 non-maximum suppression of FAST scores"},
    Param{"vo.buckets.cols", [](C c) -> FieldRef { return &c.vo.buckets.cols; }, "12", {1, kMaxBucketCells},
          "bucketing grid columns"},
    Param{"vo.buckets.rows", [](C c) -> FieldRef { return &c.vo.buckets.rows; }, "8", {1, kMaxBucketCells},
          "bucketing grid rows"},
    Param{"vo.buckets.per_cell", [](C c) -> FieldRef { return &c.vo.buckets.per_cell; }, "14", kCount16,
          "strongest corners kept per grid cell"},
    Param{"vo.brief_blur.kernel", [](C c) -> FieldRef { return &c.vo.brief_blur.kernel; }, "binomial", {},
          "smoothing kernel before BRIEF"},
    Param{"vo.brief_blur.radius", [](C c) -> FieldRef { return &c.vo.brief_blur.radius; }, "2", {0, kMaxBlurRadius},
          "smoothing radius before BRIEF, pixels (0: none)"},
    Param{"vo.window_px", [](C c) -> FieldRef { return &c.vo.window_px; }, "20", kPositive,
          "search window around the motion prior's prediction, pixels"},
    Param{"vo.wide_window_px", [](C c) -> FieldRef { return &c.vo.wide_window_px; }, "90", kPositive,
          "search window when the prior failed, pixels"},
    Param{"vo.max_hamming", [](C c) -> FieldRef { return &c.vo.max_hamming; }, "70", kHamming,
          "largest BRIEF distance of a frame-to-frame match"},
    Param{"vo.ratio", [](C c) -> FieldRef { return &c.vo.ratio; }, "0.85", kRatio,
          "ratio test: best < ratio * second best"},
    Param{"vo.subpixel", [](C c) -> FieldRef { return &c.vo.subpixel; }, "true", {},
          "refine live observations against the previous patch"},
    Param{"vo.stereo_refinement", [](C c) -> FieldRef { return &c.vo.stereo_refinement; }, "true", {},
          "final solve also uses the right image's observations"},
    Param{"vo.two_view_ba", [](C c) -> FieldRef { return &c.vo.two_view_ba; }, "true", {},
          "refine motion and points together over both stereo frames"},
    Param{"vo.lk_alignment", [](C c) -> FieldRef { return &c.vo.lk_alignment; }, "true", {},
          "Lucas-Kanade sub-pixel alignment of stereo and temporal matches"},
    Param{"vo.two_view.iterations", [](C c) -> FieldRef { return &c.vo.two_view.iterations; }, "6", {1, 100},
          "two-view bundle adjustment: Gauss-Newton iterations"},
    Param{"vo.two_view.sigma_px", [](C c) -> FieldRef { return &c.vo.two_view.sigma_px; }, "1", kPixels,
          "two-view bundle adjustment: observation noise, pixels"},
    Param{"vo.two_view.huber_k_px", [](C c) -> FieldRef { return &c.vo.two_view.huber_k_px; }, "1.5", kPixels,
          "two-view bundle adjustment: Huber threshold, pixels"},
    Param{"vo.two_view.inlier_threshold_px", [](C c) -> FieldRef { return &c.vo.two_view.inlier_threshold_px; },
          "3", kPixels, "two-view bundle adjustment: inlier threshold, pixels"},
    Param{"vo.align.half", [](C c) -> FieldRef { return &c.vo.align.half; }, "4", {1, 7},
          "Lucas-Kanade window half size: (2 half + 1)^2 pixels"},
    Param{"vo.align.iterations", [](C c) -> FieldRef { return &c.vo.align.iterations; }, "6", {1, 100},
          "Lucas-Kanade iterations"},
    Param{"vo.align.max_shift_px", [](C c) -> FieldRef { return &c.vo.align.max_shift_px; }, "1.5", kPixels,
          "Lucas-Kanade: further from the start means it slid off the feature"},
    Param{"vo.align.min_gradient", [](C c) -> FieldRef { return &c.vo.align.min_gradient; }, "4", {0, 1e6},
          "Lucas-Kanade: mean squared gradient below which a patch is flat"},
    Param{"vo.stereo.min_disparity", [](C c) -> FieldRef { return &c.vo.stereo.min_disparity; }, "1", {0, 4096},
          "stereo search: smallest disparity, pixels"},
    Param{"vo.stereo.max_disparity", [](C c) -> FieldRef { return &c.vo.stereo.max_disparity; }, "128", {1, 4096},
          "stereo search: largest disparity, pixels"},
    Param{"vo.stereo.row_search", [](C c) -> FieldRef { return &c.vo.stereo.row_search; }, "0", {0, 4},
          "stereo search: rows tried either side (imperfect rectification)"},
    Param{"vo.stereo.off_row_gain", [](C c) -> FieldRef { return &c.vo.stereo.off_row_gain; }, "0.3", {0, 1},
          "stereo: another row wins only if its SAD is this much lower"},
    Param{"vo.stereo.max_mean_sad", [](C c) -> FieldRef { return &c.vo.stereo.max_mean_sad; }, "24", {0, 255},
          "stereo: largest mean SAD per pixel, grey levels"},
    Param{"vo.stereo.uniqueness", [](C c) -> FieldRef { return &c.vo.stereo.uniqueness; }, "0.85", kRatio,
          "stereo: best SAD < uniqueness * second best"},
    Param{"vo.stereo.lr_tolerance_px", [](C c) -> FieldRef { return &c.vo.stereo.lr_tolerance_px; }, "1", {0, 100},
          "stereo: left-right consistency tolerance, pixels"},
    Param{"vo.stereo.max_half_disagreement", [](C c) -> FieldRef { return &c.vo.stereo.max_half_disagreement; },
          "1", {0, 255}, "stereo: left and right patch halves must agree (depth edges fail)"},
    Param{"vo.stereo.sigma_px", [](C c) -> FieldRef { return &c.vo.stereo.sigma_px; }, "0.5", kPixels,
          "stereo: pixel noise for the landmark covariance"},
    Param{"vo.stereo.sigma_disparity_px", [](C c) -> FieldRef { return &c.vo.stereo.sigma_disparity_px; }, "0.3",
          kPixels, "stereo: disparity noise for the landmark covariance"},
    Param{"vo.ransac.inlier_threshold_px", [](C c) -> FieldRef { return &c.vo.ransac.inlier_threshold_px; }, "2",
          kPixels, "VO RANSAC: inlier reprojection threshold, pixels"},
    Param{"vo.ransac.confidence", [](C c) -> FieldRef { return &c.vo.ransac.confidence; }, "0.999", kRatio,
          "VO RANSAC: probability of drawing one all-inlier sample"},
    Param{"vo.ransac.max_iterations", [](C c) -> FieldRef { return &c.vo.ransac.max_iterations; }, "300",
          {1, 1000000}, "VO RANSAC: most samples drawn"},
    Param{"vo.ransac.min_inliers", [](C c) -> FieldRef { return &c.vo.ransac.min_inliers; }, "8", kMinPoints,
          "VO RANSAC: fewer inliers and the model is refused"},
    Param{"vo.solver.max_iterations", [](C c) -> FieldRef { return &c.vo.solver.max_iterations; }, "15",
          kIterations, "VO pose solve: Gauss-Newton iterations"},
    Param{"vo.solver.huber_k_px.brief", [](C c) -> FieldRef { return &c.vo.solver.huber_k[0]; }, "1.5", kPixels,
          "VO pose solve: Huber threshold for BRIEF features, pixels"},
    Param{"vo.solver.huber_k_px.surf", [](C c) -> FieldRef { return &c.vo.solver.huber_k[1]; }, "1.5", kPixels,
          "VO pose solve: Huber threshold for SURF features, pixels"},
    Param{"vo.solver.huber_k_px.patch", [](C c) -> FieldRef { return &c.vo.solver.huber_k[2]; }, "3", kPixels,
          "VO pose solve: Huber threshold for patch features, pixels"},
    Param{"vo.solver.sigma_px.brief", [](C c) -> FieldRef { return &c.vo.solver.sigma_px[0]; }, "1", kPixels,
          "VO pose solve: BRIEF measurement noise, pixels"},
    Param{"vo.solver.sigma_px.surf", [](C c) -> FieldRef { return &c.vo.solver.sigma_px[1]; }, "1", kPixels,
          "VO pose solve: SURF measurement noise, pixels"},
    Param{"vo.solver.sigma_px.patch", [](C c) -> FieldRef { return &c.vo.solver.sigma_px[2]; }, "4", kPixels,
          "VO pose solve: patch measurement noise, pixels"},
    Param{"vo.solver.step_tolerance", [](C c) -> FieldRef { return &c.vo.solver.step_tolerance; }, "1e-06",
          kRatio, "VO pose solve: converged below this step (metres, radians)"},
    Param{"vo.solver.inlier_threshold_px", [](C c) -> FieldRef { return &c.vo.solver.inlier_threshold_px; }, "3",
          kPixels, "VO pose solve: inlier threshold for counts and RMS, pixels"},
    Param{"vo.solver.min_associations", [](C c) -> FieldRef { return &c.vo.solver.min_associations; }, "6",
          kMinPoints, "VO pose solve: fewer associations and it is not tried"},
    Param{"vo.min_inliers", [](C c) -> FieldRef { return &c.vo.min_inliers; }, "15", kCount16,
          "VO: fewer inliers and the frame's motion is refused"},
    Param{"vo.node_spacing_m", [](C c) -> FieldRef { return &c.vo.node_spacing_m; }, "1", kPositive,
          "distance between map nodes, metres"},
    Param{"vo.keyframe_distance_m", [](C c) -> FieldRef { return &c.vo.keyframe_distance_m; }, "0.8", {0, 1000},
          "new keyframe after this distance, metres"},
    Param{"vo.keyframe_angle_deg", [](C c) -> FieldRef { return &c.vo.keyframe_angle_deg; }, "3", {0, 180},
          "new keyframe after this rotation, degrees"},
    Param{"vo.keyframe_min_inlier_ratio", [](C c) -> FieldRef { return &c.vo.keyframe_min_inlier_ratio; }, "0.6",
          {0, 1}, "new keyframe when inliers fall below this share of the first match"},

    // Localisation (core/localise/localiser.h, node_matcher.h).
    Param{"localiser.max_nodes", [](C c) -> FieldRef { return &c.localiser.max_nodes; }, "131072", {1, 1 << 26},
          "capacity: graph indices below this (path memory, recent attempts)"},
    Param{"localiser.max_candidates", [](C c) -> FieldRef { return &c.localiser.max_candidates; }, "512", kCount16,
          "capacity: candidate nodes per frame |Y|"},
    Param{"localiser.max_attempts", [](C c) -> FieldRef { return &c.localiser.max_attempts; }, "16", {1, 4096},
          "capacity: attempts per frame, at least N_p * N_r"},
    Param{"localiser.max_workers", [](C c) -> FieldRef { return &c.localiser.max_workers; }, "4",
          {1, runtime::WorkerPool::kMaxThreads}, "capacity: node matchers, at least one per pool thread"},
    Param{"localiser.max_live", [](C c) -> FieldRef { return &c.localiser.max_live; }, "1500", kCount16,
          "capacity: live features per attempt"},
    Param{"localiser.max_landmarks", [](C c) -> FieldRef { return &c.localiser.max_landmarks; }, "2000", kCount16,
          "capacity: map landmarks per attempt"},
    Param{"localiser.max_path_edges", [](C c) -> FieldRef { return &c.localiser.max_path_edges; }, "262144",
          {1, 1 << 26}, "capacity: path memory edges, loaded and recorded"},
    Param{"localiser.max_paths", [](C c) -> FieldRef { return &c.localiser.max_paths; }, "1024", {1, 1 << 20},
          "capacity: paths in path memory"},
    Param{"localiser.search_radius_m", [](C c) -> FieldRef { return &c.localiser.search_radius_m; }, "12",
          kPositive, "r of the breadth-first search for candidate nodes, metres"},
    Param{"localiser.policy", [](C c) -> FieldRef { return &c.localiser.policy; }, "path", {},
          "candidate ranking: path (path memory) or distance"},
    Param{"localiser.window_T", [](C c) -> FieldRef { return &c.localiser.window_T; }, "20", kIterations,
          "iterations remembered for ranking (T of thesis 5.5.3)"},
    Param{"localiser.match.window_px", [](C c) -> FieldRef { return &c.localiser.match.window_px; }, "40",
          kPositive, "node match: window around a landmark's predicted position, pixels"},
    Param{"localiser.match.max_hamming", [](C c) -> FieldRef { return &c.localiser.match.max_hamming; }, "64",
          kHamming, "node match: largest BRIEF distance"},
    Param{"localiser.match.ratio", [](C c) -> FieldRef { return &c.localiser.match.ratio; }, "0.85", kRatio,
          "node match: best < ratio * second best"},
    Param{"localiser.match.min_inliers", [](C c) -> FieldRef { return &c.localiser.match.min_inliers; }, "25",
          kMinPoints, "node match: fewer inliers fail (check iii)"},
    Param{"localiser.match.max_inlier_rms_px", [](C c) -> FieldRef { return &c.localiser.match.max_inlier_rms_px; },
          "1.5", kPixels, "node match: larger inlier RMS fails (check ii), pixels"},
    Param{"localiser.match.max_range_m", [](C c) -> FieldRef { return &c.localiser.match.max_range_m; }, "60",
          {0, 10000, true}, "node match: landmarks further from the camera are not tried, metres"},
    Param{"localiser.match.ransac.inlier_threshold_px",
          [](C c) -> FieldRef { return &c.localiser.match.ransac.inlier_threshold_px; }, "2", kPixels,
          "node match RANSAC: inlier reprojection threshold, pixels"},
    Param{"localiser.match.ransac.confidence", [](C c) -> FieldRef { return &c.localiser.match.ransac.confidence; },
          "0.999", kRatio, "node match RANSAC: probability of drawing one all-inlier sample"},
    Param{"localiser.match.ransac.max_iterations",
          [](C c) -> FieldRef { return &c.localiser.match.ransac.max_iterations; }, "200", {1, 1000000},
          "node match RANSAC: most samples drawn"},
    Param{"localiser.match.ransac.min_inliers", [](C c) -> FieldRef { return &c.localiser.match.ransac.min_inliers; },
          "12", kMinPoints, "node match RANSAC: fewer inliers and the model is refused"},
    Param{"localiser.match.solver.max_iterations",
          [](C c) -> FieldRef { return &c.localiser.match.solver.max_iterations; }, "15", kIterations,
          "node match pose solve: Gauss-Newton iterations"},
    Param{"localiser.match.solver.huber_k_px.brief",
          [](C c) -> FieldRef { return &c.localiser.match.solver.huber_k[0]; }, "1.5", kPixels,
          "node match pose solve: Huber threshold for BRIEF features, pixels"},
    Param{"localiser.match.solver.huber_k_px.surf",
          [](C c) -> FieldRef { return &c.localiser.match.solver.huber_k[1]; }, "1.5", kPixels,
          "node match pose solve: Huber threshold for SURF features, pixels"},
    Param{"localiser.match.solver.huber_k_px.patch",
          [](C c) -> FieldRef { return &c.localiser.match.solver.huber_k[2]; }, "3", kPixels,
          "node match pose solve: Huber threshold for patch features, pixels"},
    Param{"localiser.match.solver.sigma_px.brief",
          [](C c) -> FieldRef { return &c.localiser.match.solver.sigma_px[0]; }, "1", kPixels,
          "node match pose solve: BRIEF measurement noise, pixels"},
    Param{"localiser.match.solver.sigma_px.surf",
          [](C c) -> FieldRef { return &c.localiser.match.solver.sigma_px[1]; }, "1", kPixels,
          "node match pose solve: SURF measurement noise, pixels"},
    Param{"localiser.match.solver.sigma_px.patch",
          [](C c) -> FieldRef { return &c.localiser.match.solver.sigma_px[2]; }, "4", kPixels,
          "node match pose solve: patch measurement noise, pixels"},
    Param{"localiser.match.solver.step_tolerance",
          [](C c) -> FieldRef { return &c.localiser.match.solver.step_tolerance; }, "1e-06", kRatio,
          "node match pose solve: converged below this step (metres, radians)"},
    Param{"localiser.match.solver.inlier_threshold_px",
          [](C c) -> FieldRef { return &c.localiser.match.solver.inlier_threshold_px; }, "3", kPixels,
          "node match pose solve: inlier threshold for counts and RMS, pixels"},
    Param{"localiser.match.solver.min_associations",
          [](C c) -> FieldRef { return &c.localiser.match.solver.min_associations; }, "6", kMinPoints,
          "node match pose solve: fewer associations and it is not tried"},
    Param{"localiser.vo_agreement_m", [](C c) -> FieldRef { return &c.localiser.vo_agreement_m; }, "0.5",
          {0, 100, true}, "check iv: allowed disagreement with VO, metres (plus per metre open loop)"},
    Param{"localiser.vo_agreement_deg", [](C c) -> FieldRef { return &c.localiser.vo_agreement_deg; }, "3",
          {0, 180, true}, "check iv: allowed disagreement with VO, degrees"},
    Param{"localiser.vo_agreement_per_m", [](C c) -> FieldRef { return &c.localiser.vo_agreement_per_m; }, "0.05",
          {0, 10}, "check iv: extra allowed disagreement per metre of open loop, metres"},
    Param{"localiser.lost_after_m", [](C c) -> FieldRef { return &c.localiser.lost_after_m; }, "40",
          {0, 100000, true}, "open loop this long reports LOST (the search continues), metres"},

    // Frame pipeline (firmware/pipeline/frame_pipeline.h): coasting when VO fails.
    Param{"pipeline.coast_sigma_fraction", [](C c) -> FieldRef { return &c.pipeline.coast_sigma_fraction; }, "0.2",
          {0, 10}, "VO failed: per-frame uncertainty added to the last motion, as a share of it (1 sigma)"},
    Param{"pipeline.coast_sigma_m", [](C c) -> FieldRef { return &c.pipeline.coast_sigma_m; }, "0.02", {0, 100},
          "VO failed: per-frame uncertainty floor of the constant-velocity motion, metres (1 sigma)"},
    Param{"pipeline.coast_sigma_deg", [](C c) -> FieldRef { return &c.pipeline.coast_sigma_deg; }, "0.2", {0, 180},
          "VO failed: per-frame rotation uncertainty floor of the constant-velocity motion, degrees (1 sigma)"},

    // Map bundle (mapstore/map_bundle.h).
    Param{"map.path", [](C c) -> FieldRef { return &c.map.path; }, "", {}, "pod map bundle file; empty: not set",
          printable},
    Param{"map.cache_nodes", [](C c) -> FieldRef { return &c.map.capacity.cache_nodes; }, "1024", {1, 1 << 20},
          "capacity: map nodes held in memory at once"},
    Param{"map.max_landmarks_per_node", [](C c) -> FieldRef { return &c.map.capacity.max_landmarks_per_node; },
          "1500", kCount16, "capacity: landmarks per cached node; a bundle with larger nodes is refused"},
    Param{"map.max_region_nodes", [](C c) -> FieldRef { return &c.map.capacity.max_region_nodes; }, "4096",
          {1, 1 << 20}, "capacity: nodes one prefetch region may hold"},
    Param{"map.prefetch_radius_m", [](C c) -> FieldRef { return &c.map.prefetch_radius_m; }, "17", kPositive,
          "nodes within this distance of the robot are loaded, metres"},

    // Worker pool (firmware/runtime/worker_pool.h).
    Param{"pool.threads", [](C c) -> FieldRef { return &c.pool.threads; }, "2", {1, runtime::WorkerPool::kMaxThreads},
          "N_p: localisation worker threads (1: inline on the frame thread)"},
    Param{"pool.max_rounds", [](C c) -> FieldRef { return &c.pool.max_rounds; }, "2", kIterations,
          "N_r: most rounds of attempts per frame"},
    Param{"pool.max_jobs_per_round", [](C c) -> FieldRef { return &c.pool.max_jobs_per_round; }, "0",
          {0, runtime::WorkerPool::kMaxThreads}, "attempts per round, at most N_p (0: one per thread)"},
    Param{"pool.first_round_estimate_us", [](C c) -> FieldRef { return &c.pool.first_round_estimate; }, "10000",
          {0, 10000000}, "predicted length of the first round, microseconds"},
    Param{"pool.pin_cpus", [](C c) -> FieldRef { return &c.pool.pin_cpus; }, "false", {},
          "pin worker k to CPU first_cpu + k (a failure is counted, not fatal)"},
    Param{"pool.first_cpu", [](C c) -> FieldRef { return &c.pool.first_cpu; }, "0", {0, 1023},
          "CPU of worker 0 when pinning"},

    // Journal of new experiences.
    Param{"journal.path", [](C c) -> FieldRef { return &c.journal.path; }, "", {},
          "on-board journal of new experiences; empty: none", printable},
    Param{"journal.max_pending_experiences",
          [](C c) -> FieldRef { return &c.journal.capacity.max_pending_experiences; }, "4", {1, 1024},
          "capacity: ended experiences waiting for the writer (one more can be recording)"},
    Param{"journal.max_nodes_per_experience",
          [](C c) -> FieldRef { return &c.journal.capacity.max_nodes_per_experience; }, "256", {1, 1 << 20},
          "capacity: nodes per recorded experience"},
    Param{"journal.max_landmarks_per_node", [](C c) -> FieldRef { return &c.journal.capacity.max_landmarks_per_node; },
          "1500", kCount16, "capacity: landmarks per recorded node"},
    Param{"journal.max_landmarks_per_experience",
          [](C c) -> FieldRef { return &c.journal.capacity.max_landmarks_per_experience; }, "128000", {1, 1 << 26},
          "capacity: one experience slot's landmark arena"},
    Param{"journal.max_path_edges", [](C c) -> FieldRef { return &c.journal.capacity.max_path_edges; }, "8192",
          {1, 1 << 26}, "capacity: path edges waiting for the writer"},
    Param{"journal.path_batch", [](C c) -> FieldRef { return &c.journal.capacity.path_batch; }, "64", {1, 1 << 26},
          "the writer wakes once this many path edges wait"},
    Param{"journal.flush_interval_ms", [](C c) -> FieldRef { return &c.journal.capacity.flush_interval_ms; }, "1000",
          {1, 3600000}, "...or after this long, so path memory reaches the flash anyway, milliseconds"},
    Param{"journal.max_file_bytes", [](C c) -> FieldRef { return &c.journal.capacity.max_file_bytes; }, "0",
          {0, 9007199254740992.0}, "journal size limit on the pod's flash, bytes (0: none)"},
    Param{"journal.sqlite_heap_bytes", [](C c) -> FieldRef { return &c.journal.capacity.sqlite_heap_bytes; },
          "8388608", {0, 1 << 30}, "the journal writer's SQLite memory, allocated at init, bytes (0: the process heap)"},
    Param{"journal.min_experience_m", [](C c) -> FieldRef { return &c.journal.min_experience_m; }, "5",
          {0, 10000}, "shorter failed stretches are bridged by VO, not recorded, metres"},
};

}  // namespace

std::span<const Param> pod_params() { return kParams; }

const Param* find_param(std::string_view name) {
  for (const Param& p : kParams)
    if (name == p.name) return &p;
  return nullptr;
}

}  // namespace dub4::config
