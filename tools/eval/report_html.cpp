// The HTML report: one self-contained page (inline CSS and SVG; no scripts, fonts, images or links),
// so that it opens from disk anywhere and can be archived with the run it describes.
#include <string>

#include "tools/eval/eval_report.h"
#include "tools/eval/report_aggregate.h"
#include "tools/eval/report_figures.h"
#include "tools/eval/report_svg.h"

namespace dub4::eval {

namespace {

using svg::escape;
using svg::fmt;

constexpr const char* kStyle = R"(
body { font: 14px/1.4 sans-serif; color: #222; margin: 24px auto; max-width: 1180px; padding: 0 12px; }
h1 { font-size: 24px; margin-bottom: 4px; } h2 { font-size: 18px; margin-top: 32px; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; font-size: 13px; }
th, td { border: 1px solid #ccc; padding: 3px 8px; text-align: right; } th { background: #f2f2f2; }
td.text { text-align: left; }
.map, .caption { color: #555; }
.headline { background: #f6f8fa; padding: 8px 12px; border-left: 4px solid #0072b2; }
.grid-figs { display: flex; flex-wrap: wrap; gap: 12px; }
figure { margin: 0; } figcaption { font-size: 13px; color: #444; }
.swatch { display: inline-block; width: 22px; height: 4px; vertical-align: middle; margin: 0 4px 0 12px; }
svg text { font: 11px sans-serif; fill: #222; } svg text.label { font-size: 12px; } svg text.note { fill: #777; }
svg text.legend { font-size: 12px; } svg text.on-dark { fill: #fff; }
svg .grid { stroke: #e4e4e4; stroke-width: 1; } svg .frame { fill: none; stroke: #888; stroke-width: 1; }
svg .bar { fill: #0072b2; }
)";

std::string cell(const std::string& s, bool text = false) {
  return (text ? "<td class=\"text\">" : "<td>") + escape(s) + "</td>";
}

std::string inliers_by_cue(const TraverseResult& t) {
  std::string s;
  for (std::size_t c = 0; c < t.cues.size() && c < t.mean_inliers_by_cue.size(); ++c)
    s += (s.empty() ? "" : ", ") + t.cues[c] + " " + fmt("%.1f", t.mean_inliers_by_cue[c]);
  return s;
}

std::string summary_table(const EvalReport& r) {
  std::string out =
      "<table>\n<tr><th>Traverse</th><th>Condition</th><th>Policy</th><th>N_p</th><th>N_r</th><th>Length (m)</th>"
      "<th>P(x&gt;5 m)</th><th>P(x&gt;20 m)</th><th>RMS lateral (m)</th><th>RMS lateral, global (m)</th>"
      "<th>RMS longitudinal (m)</th><th>RMS longitudinal, global (m)</th><th>RMS heading (&deg;)</th>"
      "<th>RMS heading, global (&deg;)</th><th>Frames localised</th><th>Frames with no reference</th>"
      "<th>Mean inliers per localised frame, by cue</th></tr>\n";
  for (const TraverseResult& t : r.traverses) {
    const double pct = t.frames > 0 ? 100.0 * t.localised_frames / t.frames : 0;
    out += "<tr>" + cell(t.name, true) + cell(t.condition, true) + cell(t.policy, true) + cell(std::to_string(t.np)) +
           cell(std::to_string(t.nr)) + cell(fmt("%.1f", t.length_m)) + cell(fmt("%.4f", t.p_fail_5m)) +
           cell(fmt("%.4f", t.p_fail_20m)) + cell(fmt("%.3f", t.rms_lateral_m)) + cell(fmt("%.3f", t.rms_lateral_global_m)) +
           cell(fmt("%.3f", t.rms_longitudinal_m)) + cell(fmt("%.3f", t.rms_longitudinal_global_m)) +
           cell(fmt("%.3f", t.rms_heading_deg)) + cell(fmt("%.3f", t.rms_heading_global_deg)) +
           cell(std::to_string(t.localised_frames) + " / " + std::to_string(t.frames) + " (" + fmt("%.1f", pct) + " %)") +
           cell(std::to_string(t.frames_without_reference)) + cell(inliers_by_cue(t), true) + "</tr>\n";
  }
  return out + "</table>\n";
}

std::string headline_paragraph(const EvalReport& r) {
  const Headline h = headline_of(r);
  return "<p class=\"headline\">Headline, " + escape(setting_label(h.setting)) + " over " + std::to_string(h.traverses) +
         " traverse(s), pooled by distance: P(x&gt;5 m) = " + fmt("%.4f", h.p_fail_5m) +
         ", P(x&gt;20 m) = " + fmt("%.4f", h.p_fail_20m) + "; RMS (pooled over frames) lateral " +
         fmt("%.3f", h.rms_lateral_m) + " m, longitudinal " + fmt("%.3f", h.rms_longitudinal_m) + " m, heading " +
         fmt("%.3f", h.rms_heading_deg) + "&deg; node-local; lateral " + fmt("%.3f", h.rms_lateral_global_m) +
         " m, longitudinal " + fmt("%.3f", h.rms_longitudinal_global_m) + " m, heading " +
         fmt("%.3f", h.rms_heading_global_deg) + "&deg; global, relative to experience " +
         std::to_string(h.reference_experience) + " through the graph (" + std::to_string(h.frames_without_reference) +
         " frame(s) with no reference reachable).</p>\n";
}

std::string section(const char* heading, const std::string& caption, const std::string& body) {
  return std::string("<h2>") + heading + "</h2>\n<p class=\"caption\">" + caption + "</p>\n" + body;
}

std::string trajectories(const EvalReport& r) {
  std::string figs;
  for (const TraverseResult& t : r.traverses) {
    const std::string plot = trajectory_svg(t);
    if (plot.empty()) continue;
    figs += "<figure>" + plot + "<figcaption>" + escape(t.name + " \xE2\x80\x94 " + t.condition + ", " +
                                                        setting_label(setting_of(t))) + "</figcaption></figure>\n";
  }
  if (figs.empty()) return "";
  const std::string legend = std::string("<span class=\"swatch\" style=\"background:") + kLocalisedColour +
                             "\"></span>localised <span class=\"swatch\" style=\"background:" + kOpenLoopColour +
                             "\"></span>not localised (open loop); the black dot is the start.";
  return section("Trajectories (fig. 6.9)", "Ground-truth position of every frame. " + legend,
                 "<div class=\"grid-figs\">\n" + figs + "</div>\n");
}

}  // namespace

std::string report_html(const EvalReport& r) {
  const std::string title = r.title.empty() ? "dub4 evaluation" : r.title;
  std::string out = "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" + escape(title) +
                    "</title>\n<style>" + kStyle + "</style>\n</head>\n<body>\n<h1>" + escape(title) + "</h1>\n";
  out += "<p class=\"map\">Map: " + escape(r.map_description.empty() ? "(not described)" : r.map_description) + "</p>\n";
  if (r.traverses.empty()) {
    out += "<p>No traverses were evaluated.</p>\n";
  } else {
    out += headline_paragraph(r);
    out += section("Summary", "One row per localisation run. P(x&gt;X) is the distance driven in open-loop stretches "
                              "longer than X, over the distance driven (thesis &sect;3.2.1). RMS errors are in the "
                              "true vehicle frame. Node-local: the reported pose composed with its node's own ground "
                              "truth. Global (&sect;7.4.3): carried through the experience graph (odometry and loop "
                              "closures, errors included) to the nearest node of the reference experience, whose log's "
                              "ground truth is the world frame, so graph drift counts; frames whose node reaches no "
                              "reference node are counted, not scored.",
                   summary_table(r));
    out += section("Probability of travelling further than X without localising (fig. 5.11)",
                   "One curve per traverse, or per setting (traverses pooled by distance) when the report holds "
                   "several settings.",
                   p_fail_curves_svg(r));
  }
  if (const std::string sweep = np_sweep_svg(r); !sweep.empty()) {
    out += section("P(x&gt;5 m) against the number of worker threads (fig. 5.10)",
                   "Traverses of the same setting pooled by distance.", sweep);
  }
  if (const std::string heat = nvsn_svg(r.nvsn); !heat.empty()) {
    out += section("N-vs-N (&sect;6.4.1)",
                   "Cell (map i, live j): portion of live traverse j driven more than 20 m without localising, "
                   "with a map of experience i alone. Grey: not run. Mean of the off-diagonal cells: " +
                       fmt("%.3f", mean_offdiag(r.nvsn)) + ".",
                   heat);
  }
  out += trajectories(r);
  if (const std::string growth = growth_svg(r.growth); !growth.empty()) {
    out += section("Lifelong growth (&sect;4.3.3)", "New experiences added by each successive traverse.", growth);
  }
  return out + "</body>\n</html>\n";
}

}  // namespace dub4::eval
