#include "tools/eval/report_aggregate.h"

#include <algorithm>
#include <cmath>

namespace dub4::eval {

Setting setting_of(const TraverseResult& t) { return {t.policy, t.np, t.nr}; }

std::vector<Setting> settings_of(const EvalReport& r) {
  std::vector<Setting> out;
  for (const TraverseResult& t : r.traverses) {
    const Setting s = setting_of(t);
    if (std::find(out.begin(), out.end(), s) == out.end()) out.push_back(s);
  }
  return out;
}

std::vector<const TraverseResult*> traverses_with(const EvalReport& r, const Setting& s) {
  std::vector<const TraverseResult*> out;
  for (const TraverseResult& t : r.traverses) {
    if (setting_of(t) == s) out.push_back(&t);
  }
  return out;
}

namespace {

double total_length(const TraverseSet& ts) {
  double y = 0;
  for (const TraverseResult* t : ts) y += t->length_m > 0 ? t->length_m : 0;
  return y;
}

}  // namespace

// Pooled over traverses: sum of every d_i > X over the summed y, i.e. each traverse's P weighted by its y.
double pooled_p_fail(const TraverseSet& ts, double X) {
  const double y = total_length(ts);
  if (y <= 0) return 0;
  double sum = 0;
  for (const TraverseResult* t : ts)
    if (t->length_m > 0) sum += p_fail(*t, X) * t->length_m;  // a run with no y adds no d_i either
  return sum / y;
}

namespace {

// sqrt(sum frames * rms^2 / sum frames), skipping traverses with no frames or a non-finite RMS;
// `empty` when nothing was pooled.
template <class Frames>
double pool_rms(const TraverseSet& ts, double TraverseResult::*field, Frames frames_of, double empty) {
  double weighted = 0, frames = 0;
  for (const TraverseResult* t : ts) {
    const double rms = t->*field;
    const int n = frames_of(*t);
    if (n <= 0 || !std::isfinite(rms)) continue;
    weighted += n * rms * rms;
    frames += n;
  }
  return frames > 0 ? std::sqrt(weighted / frames) : empty;
}

}  // namespace

double pooled_rms(const TraverseSet& ts, double TraverseResult::*field) {
  return pool_rms(ts, field, [](const TraverseResult& t) { return t.frames; }, 0.0);
}

double pooled_global_rms(const TraverseSet& ts, double TraverseResult::*field) {
  return pool_rms(ts, field, [](const TraverseResult& t) { return t.frames - t.frames_without_reference; },
                  std::nan(""));
}

// P(x > X) for X from 0 to x_max, as steps: at each distinct stretch length x the curve drops from
// P(x > previous length) to P(x > x). Every value is pooled_p_fail's (core/localise/open_loop.h).
std::vector<svg::Point> p_fail_curve(const TraverseSet& ts, double x_max) {
  std::vector<double> d;
  for (const TraverseResult* t : ts) {
    if (t->length_m <= 0) continue;
    for (double di : t->open_loop_m)
      if (di > 0 && std::isfinite(di)) d.push_back(di);
  }
  std::sort(d.begin(), d.end());
  d.erase(std::unique(d.begin(), d.end()), d.end());
  double prev = 0;
  std::vector<svg::Point> pts{{0, pooled_p_fail(ts, 0)}};
  for (double x : d) {
    if (x > x_max) break;
    pts.push_back({x, pooled_p_fail(ts, prev)});
    pts.push_back({x, pooled_p_fail(ts, x)});
    prev = x;
  }
  pts.push_back({x_max, pooled_p_fail(ts, prev)});
  return pts;
}

Headline headline_of(const EvalReport& r) {
  Headline h;
  if (r.traverses.empty()) return h;
  h.setting = setting_of(r.traverses.front());
  const TraverseSet ts = traverses_with(r, h.setting);
  h.traverses = static_cast<int>(ts.size());
  h.p_fail_5m = pooled_p_fail(ts, 5);
  h.p_fail_20m = pooled_p_fail(ts, 20);
  h.rms_lateral_m = pooled_rms(ts, &TraverseResult::rms_lateral_m);
  h.rms_longitudinal_m = pooled_rms(ts, &TraverseResult::rms_longitudinal_m);
  h.rms_heading_deg = pooled_rms(ts, &TraverseResult::rms_heading_deg);
  h.rms_lateral_global_m = pooled_global_rms(ts, &TraverseResult::rms_lateral_global_m);
  h.rms_longitudinal_global_m = pooled_global_rms(ts, &TraverseResult::rms_longitudinal_global_m);
  h.rms_heading_global_deg = pooled_global_rms(ts, &TraverseResult::rms_heading_global_deg);
  for (const TraverseResult* t : ts) h.frames_without_reference += t->frames_without_reference;
  h.reference_experience = ts.front()->reference_experience;
  return h;
}

}  // namespace dub4::eval
