#pragma once
// Pooling traverses for the report. P(x > X) pools as the thesis extends it to many runs (§3.2.1):
// every run appends its d_i to D and adds its y, so P = sum over runs of sum_{d_i > X} d_i / sum y
// (distance-weighted). RMS errors pool over frames: sqrt(sum frames * rms^2 / sum frames).
#include <string>
#include <vector>

#include "tools/eval/eval_report.h"
#include "tools/eval/report_svg.h"

namespace dub4::eval {

// A localiser setting: ranking policy, worker threads N_p, rounds N_r.
struct Setting {
  std::string policy;
  int np = 0, nr = 0;
  bool operator==(const Setting&) const = default;
};

Setting setting_of(const TraverseResult& t);
// Every distinct setting of the report, in order of first appearance.
std::vector<Setting> settings_of(const EvalReport& r);
std::vector<const TraverseResult*> traverses_with(const EvalReport& r, const Setting& s);

using TraverseSet = std::vector<const TraverseResult*>;

double pooled_p_fail(const TraverseSet& ts, double X);
// Pooled RMS of one node-local error field, e.g. &TraverseResult::rms_lateral_m, over all frames.
double pooled_rms(const TraverseSet& ts, double TraverseResult::*field);
// Pooled RMS of one global error field, e.g. &TraverseResult::rms_lateral_global_m, over the frames
// each traverse scored globally (frames - frames_without_reference).
double pooled_global_rms(const TraverseSet& ts, double TraverseResult::*field);

// The pooled P(x > X) for X in [0, x_max] as the corners of its exact step function: it is constant
// between the distinct d_i and drops at each (strictly greater, so the drop happens at X = d_i).
std::vector<svg::Point> p_fail_curve(const TraverseSet& ts, double x_max);

// The headline numbers: every traverse that shares the first traverse's setting.
struct Headline {
  Setting setting;
  int traverses = 0;
  double p_fail_5m = 0, p_fail_20m = 0;
  double rms_lateral_m = 0, rms_longitudinal_m = 0, rms_heading_deg = 0;
  // NaN when no frame of the setting was scored globally.
  double rms_lateral_global_m = 0, rms_longitudinal_global_m = 0, rms_heading_global_deg = 0;
  int frames_without_reference = 0;  // summed over the setting's traverses
  std::int64_t reference_experience = 0;  // the first traverse's
};
Headline headline_of(const EvalReport& r);

}  // namespace dub4::eval
