// p_fail and the JSON form of the report. The JSON is for scripts and for diffing runs, so it is
// deterministic: keys in a fixed order, numbers as %.6g, non-finite numbers as null, no timestamps.
#include "tools/eval/eval_report.h"

#include "core/localise/open_loop.h"

#include <cmath>
#include <cstdio>

#include "tools/eval/json_text.h"
#include "tools/eval/report_aggregate.h"

namespace dub4::eval {

double p_fail(const TraverseResult& t, double X) { return p_open_loop(t.open_loop_m, t.length_m, X); }

double mean_offdiag(const NvsN& n) {
  double sum = 0;
  int count = 0;
  for (double v : n.cells)
    if (v >= 0) sum += v, ++count;
  return count ? sum / count : std::nan("");
}

std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (unsigned char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += static_cast<char>(c);
    } else if (c < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\u%04x", c);
      out += buf;
    } else {
      out += static_cast<char>(c);  // UTF-8 passes through unchanged
    }
  }
  return out + "\"";
}

std::string json_number(double v) {
  if (!std::isfinite(v)) return "null";  // JSON has no NaN or infinity
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

namespace {

std::string number_array(const std::vector<double>& v) {
  std::string out = "[";
  for (std::size_t i = 0; i < v.size(); ++i) out += (i ? ", " : "") + json_number(v[i]);
  return out + "]";
}

std::string string_array(const std::vector<std::string>& v) {
  std::string out = "[";
  for (std::size_t i = 0; i < v.size(); ++i) out += (i ? ", " : "") + json_string(v[i]);
  return out + "]";
}

std::string traverse_json(const TraverseResult& t, bool include_timing) {
  std::string out = "{";
  ObjectWriter w(out);
  w.str("name", t.name);
  w.str("condition", t.condition);
  w.str("policy", t.policy);
  w.integer("np", t.np);
  w.integer("nr", t.nr);
  w.num("length_m", t.length_m);
  w.num("p_fail_5m", t.p_fail_5m);
  w.num("p_fail_20m", t.p_fail_20m);
  w.num("rms_lateral_m", t.rms_lateral_m);
  w.num("rms_longitudinal_m", t.rms_longitudinal_m);
  w.num("rms_heading_deg", t.rms_heading_deg);
  w.num("rms_lateral_global_m", t.rms_lateral_global_m);
  w.num("rms_longitudinal_global_m", t.rms_longitudinal_global_m);
  w.num("rms_heading_global_deg", t.rms_heading_global_deg);
  w.integer("frames_without_reference", t.frames_without_reference);
  w.integer("reference_experience", t.reference_experience);
  w.integer("frames", t.frames);
  w.integer("localised_frames", t.localised_frames);
  w.integer("attempts", t.attempts);
  w.integer("new_experiences", t.new_experiences);
  w.integer("experiences_dropped", t.experiences_dropped);
  w.integer("deadline_frames", t.deadline_frames);
  // The d_i are per stretch, not per frame, and let a script recompute P(x > X) for any X.
  w.raw("open_loop_m", number_array(t.open_loop_m));
  {
    std::string by = "{";
    ObjectWriter bw(by);
    for (std::size_t c = 0; c < t.cues.size() && c < t.mean_inliers_by_cue.size(); ++c) bw.num(t.cues[c].c_str(), t.mean_inliers_by_cue[c]);
    w.raw("cues", string_array(t.cues));
    w.raw("mean_inliers_by_cue", by + "}");
    std::string f = "{";
    ObjectWriter fw(f);
    for (const auto& [why, n] : t.failures) fw.integer(why.c_str(), n);
    w.raw("failures", f + "}");
  }
  if (include_timing) {
    w.num("latency_ms_median", t.latency_ms_median);
    w.num("latency_ms_p99", t.latency_ms_p99);
  }
  return out + "}";
}

std::string nvsn_json(const NvsN& n) {
  const std::size_t rows = n.map_names.size(), cols = n.live_names.size();
  std::string cells = "[";
  for (std::size_t i = 0; i < rows; ++i) {
    cells += i ? ", [" : "[";
    for (std::size_t j = 0; j < cols; ++j) {
      const std::size_t k = i * cols + j;
      const double v = k < n.cells.size() ? n.cells[k] : -1;
      cells += (j ? ", " : "") + (v >= 0 ? json_number(v) : std::string("null"));  // null: not run
    }
    cells += "]";
  }
  cells += "]";
  std::string out = "{";
  ObjectWriter w(out);
  w.raw("map_names", string_array(n.map_names));
  w.raw("live_names", string_array(n.live_names));
  w.raw("cells", cells);
  w.raw("p_fail_20m", cells);  // the same matrix under the name the benchmarks read
  w.num("mean_offdiag_p_fail_20m", mean_offdiag(n));
  return out + "}";
}

std::string growth_json(const std::vector<GrowthPoint>& growth) {
  std::string out = "[";
  for (std::size_t i = 0; i < growth.size(); ++i) {
    out += i ? ",\n    {" : "\n    {";
    ObjectWriter w(out);
    w.str("condition", growth[i].condition);
    w.integer("new_experiences", growth[i].new_experiences);
    w.num("new_metres", growth[i].new_metres);
    out += "}";
  }
  return out + (growth.empty() ? "]" : "\n  ]");
}

}  // namespace

std::string report_json(const EvalReport& r, bool include_timing) {
  const Headline h = headline_of(r);
  std::string out = "{\n  ";
  ObjectWriter w(out, ",\n  ");
  w.str("title", r.title);
  w.str("map", r.map_description);
  std::string setting = "{";
  ObjectWriter s(setting);
  s.str("policy", h.setting.policy);
  s.integer("np", h.setting.np);
  s.integer("nr", h.setting.nr);
  s.integer("traverses", h.traverses);
  w.raw("headline_setting", setting + "}");
  w.num("p_fail_20m", h.p_fail_20m);
  w.num("p_fail_5m", h.p_fail_5m);
  w.num("rms_lateral_m", h.rms_lateral_m);
  w.num("rms_longitudinal_m", h.rms_longitudinal_m);
  w.num("rms_heading_deg", h.rms_heading_deg);
  w.num("rms_lateral_global_m", h.rms_lateral_global_m);
  w.num("rms_longitudinal_global_m", h.rms_longitudinal_global_m);
  w.num("rms_heading_global_deg", h.rms_heading_global_deg);
  w.integer("frames_without_reference", h.frames_without_reference);
  std::string traverses = "[";
  for (std::size_t i = 0; i < r.traverses.size(); ++i) {
    traverses += (i ? ",\n    " : "\n    ") + traverse_json(r.traverses[i], include_timing);
  }
  w.raw("traverses", traverses + (r.traverses.empty() ? "]" : "\n  ]"));
  if (!r.nvsn.map_names.empty() && !r.nvsn.live_names.empty()) w.raw("nvsn", nvsn_json(r.nvsn));
  if (!r.growth.empty()) w.raw("growth", growth_json(r.growth));
  return out + "\n}\n";
}

}  // namespace dub4::eval
