#pragma once
// What dub4-eval measured, in the form the HTML report and the JSON output are written from. Plain
// data: the evaluation fills it, report_html() and report_json() only present it.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace dub4::eval {

// One localised traverse (thesis §3.2.1, §7.4.3).
struct TraverseResult {
  std::string name;       // e.g. the log directory's base name
  std::string condition;  // e.g. "sunny-morning"
  std::string policy;     // "path" or "distance"
  int np = 0, nr = 0;     // worker threads, rounds
  double length_m = 0;    // y: distance driven (ground truth)
  // d_i: the length of every stretch driven without a successful localisation (open loop), metres.
  std::vector<double> open_loop_m;
  // Per frame: ground-truth position in the world (x, y), and whether the frame localised.
  std::vector<double> x, y;
  std::vector<std::uint8_t> localised;
  double p_fail_5m = 0, p_fail_20m = 0;  // P(x > X) = sum_{d_i > X} d_i / y
  // RMS pose errors in the true vehicle frame, node-local: through the reported node's own ground truth.
  double rms_lateral_m = 0, rms_longitudinal_m = 0, rms_heading_deg = 0;
  // The same, global (§7.4.3): through the experience graph to the reference experience, whose log's
  // ground truth is the world frame, so graph drift counts (tools/eval/global_accuracy.h). Over the
  // frames whose node reaches a reference node; NaN (JSON null) when none did.
  double rms_lateral_global_m = 0, rms_longitudinal_global_m = 0, rms_heading_global_deg = 0;
  int frames_without_reference = 0;     // frames left out of the global RMS: no reference node reachable
  std::int64_t reference_experience = 0;  // host id of the reference experience
  int frames = 0, localised_frames = 0, attempts = 0, new_experiences = 0;
  int deadline_frames = 0;       // frames whose rounds the budget cut short (virtual clock: the pod's budget)
  int experiences_dropped = 0;   // experiences the pod's journal could not hold (its capacity)
  double latency_ms_median = 0, latency_ms_p99 = 0;  // per-frame localisation time on this machine
  // The point cues the live frames were matched with ("brief-gray", ...), and for each the mean number
  // of inliers it gave the joint solve per localised frame.
  std::vector<std::string> cues;
  std::vector<double> mean_inliers_by_cue;
  // Frames that attempted the map and did not localise, by why the best-ranked attempt failed
  // ("too few associations", "ransac failed", ...): what to look at when a traverse fails.
  std::vector<std::pair<std::string, int>> failures;
};

// P(x > X) for X in metres, from a traverse's open-loop stretches.
double p_fail(const TraverseResult& t, double X);

// The N-vs-N matrix (thesis §6.4.1): cell (i, j) is the portion of live traverse j's route driven
// more than 20 m without localising, with a map of experience i alone.
struct NvsN {
  std::vector<std::string> map_names, live_names;
  std::vector<double> cells;  // row-major, map_names.size() x live_names.size(); < 0: not run (diagonal)
};
// The mean of the cells that were run (the off-diagonal ones); NaN when there are none.
double mean_offdiag(const NvsN& n);

// Lifelong growth (§4.3.3): new experiences added per successive traverse, with its condition.
struct GrowthPoint {
  std::string condition;
  int new_experiences = 0;
  double new_metres = 0;
};

struct EvalReport {
  std::string title;
  std::string map_description;  // e.g. "2 experiences (overcast, sunny-afternoon), 2028 nodes"
  std::vector<TraverseResult> traverses;  // every run, including sweep settings
  NvsN nvsn;                              // empty when not run
  std::vector<GrowthPoint> growth;        // empty when not run
};

// A self-contained HTML page (inline SVG and CSS, no scripts or external resources): a summary table,
// P(x > X) curves per traverse/setting (X from 0 to 50 m), P(x > 5 m) against N_p for both ranking
// policies (fig. 5.10) when the report holds a sweep, the N-vs-N heatmap, each traverse's trajectory
// coloured green (localised) and red (open loop) as in fig. 6.9, and the growth curve.
std::string report_html(const EvalReport& r);
// The same numbers as one JSON object: {"title", "map", "traverses": [...], "nvsn": {...},
// "growth": [...], and the headline "p_fail_20m", "p_fail_5m", "rms_lateral_m",
// "rms_longitudinal_m", "rms_heading_deg", "rms_lateral_global_m", "rms_longitudinal_global_m",
// "rms_heading_global_deg", "frames_without_reference" over all traverses of the first setting}. Deterministic:
// fixed number formatting, no timestamps; per-frame arrays (x, y, localised) are left out and so is
// latency (it depends on the machine) unless include_timing is set.
std::string report_json(const EvalReport& r, bool include_timing);

}  // namespace dub4::eval
