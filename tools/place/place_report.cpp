#include "tools/place/place_report.h"

#include <algorithm>
#include <cstdio>

#include "tools/eval/json_text.h"
#include "tools/eval/report_svg.h"

namespace dub4::place {

namespace svg = eval::svg;
using eval::json_number;
using eval::json_string;
using eval::ObjectWriter;
using svg::escape;
using svg::fmt;

namespace {

std::string sequence_json(const SequenceInfo& s) {
  std::string out = "{";
  ObjectWriter w(out);
  w.str("dir", s.dir);
  w.str("kind", s.log ? "log" : "folder");
  if (s.log) w.num("spacing_m", s.spacing_m);
  w.integer("images", s.images);
  w.num("mean_keypoints", s.mean_keypoints);
  w.num("mean_words", s.mean_words);
  return out + "}";
}

std::string model_json(const ModelResult& m) {
  std::string out = "{";
  ObjectWriter w(out);
  w.num("auc", m.curve.auc);
  w.num("recall_at_100_precision", m.curve.recall_at_100_precision);
  w.num("recall_at_1", m.curve.recall_at_1);
  w.integer("queries", m.curve.queries);
  w.integer("with_true_match", m.curve.with_true_match);
  w.integer("correct", m.curve.correct);
  std::string curve = "[";
  for (std::size_t k = 0; k < m.curve.points.size(); ++k) {
    const PrPoint& p = m.curve.points[k];
    curve += (k ? ", " : "") + std::string("{");
    ObjectWriter pw(curve);
    pw.num("threshold", p.threshold);
    pw.integer("accepted", p.accepted);
    pw.integer("correct", p.correct);
    pw.num("precision", p.precision);
    pw.num("recall", p.recall);
    curve += "}";
  }
  w.raw("curve", curve + "]");
  std::string matches = "[";
  for (std::size_t i = 0; i < m.matches.size(); ++i) {
    const QueryMatch& q = m.matches[i];
    matches += (i ? ", " : "") + std::string("{");
    ObjectWriter qw(matches);
    qw.integer("best", q.best);
    qw.num("probability", q.probability);
    qw.num("score", q.score);
    qw.raw("correct", is_correct(int(i), q.best, m.curve.tolerance) ? "true" : "false");
    matches += "}";
  }
  w.raw("matches", matches + "]");
  return out + "}";
}

}  // namespace

std::string place_json(const PlaceReport& r) {
  std::string out = "{\n  ";
  ObjectWriter w(out, ",\n  ");
  w.raw("ref", sequence_json(r.ref));
  w.raw("query", sequence_json(r.query));
  w.integer("tolerance", r.tolerance);
  {
    std::string v = "{";
    ObjectWriter vw(v);
    vw.str("file", r.vocabulary);
    vw.integer("words", r.vocabulary_words);
    w.raw("vocabulary", v + "}");
  }
  {
    std::string d = "{";
    ObjectWriter dw(d);
    dw.num("p_detect", r.p_detect);
    dw.num("p_false", r.p_false);
    dw.num("p_new_place", r.p_new_place);
    w.raw("fabmap_config", d + "}");
  }
  for (const ModelResult& m : r.models) w.raw(m.key.c_str(), model_json(m));
  return out + "\n}\n";
}

std::string place_text(const PlaceReport& r) {
  std::string out;
  char line[512];
  std::snprintf(line, sizeof line, "reference %s: %d images (%s), %.1f words per image\n", r.ref.dir.c_str(),
                r.ref.images, r.ref.log ? "log" : "folder", r.ref.mean_words);
  out += line;
  std::snprintf(line, sizeof line, "query     %s: %d images (%s), %.1f words per image\n", r.query.dir.c_str(),
                r.query.images, r.query.log ? "log" : "folder", r.query.mean_words);
  out += line;
  std::snprintf(line, sizeof line, "vocabulary %s (%d words), tolerance +-%d images\n", r.vocabulary.c_str(),
                r.vocabulary_words, r.tolerance);
  out += line;
  std::snprintf(line, sizeof line, "%-10s %8s %24s %12s %16s\n", "model", "auc", "recall_at_100_precision",
                "recall_at_1", "correct/matched");
  out += line;
  for (const ModelResult& m : r.models) {
    std::snprintf(line, sizeof line, "%-10s %8.4f %24.4f %12.4f %9d/%d\n", m.key.c_str(), m.curve.auc,
                  m.curve.recall_at_100_precision, m.curve.recall_at_1, m.curve.correct, m.curve.with_true_match);
    out += line;
  }
  return out;
}

namespace {

constexpr const char* kStyle = R"(
body { font: 14px/1.4 sans-serif; color: #222; margin: 24px auto; max-width: 1180px; padding: 0 12px; }
h1 { font-size: 24px; margin-bottom: 4px; } h2 { font-size: 18px; margin-top: 32px; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; font-size: 13px; }
th, td { border: 1px solid #ccc; padding: 3px 8px; text-align: right; } th { background: #f2f2f2; }
td.text { text-align: left; }
.caption { color: #555; }
.grid-figs { display: flex; flex-wrap: wrap; gap: 12px; }
figure { margin: 0; } figcaption { font-size: 13px; color: #444; }
svg text { font: 11px sans-serif; fill: #222; } svg text.label { font-size: 12px; } svg text.legend { font-size: 12px; }
svg .grid { stroke: #e4e4e4; stroke-width: 1; } svg .frame { fill: none; stroke: #888; stroke-width: 1; }
)";

constexpr const char* kCorrect = "#009e73";
constexpr const char* kWrong = "#d55e00";

// The step curve of average precision: precision_k holds from recall_{k-1} to recall_k.
std::vector<svg::Point> pr_steps(const PrCurve& c) {
  std::vector<svg::Point> pts;
  double r0 = 0;
  for (const PrPoint& p : c.points) {
    pts.push_back({r0, p.precision});
    pts.push_back({p.recall, p.precision});
    r0 = p.recall;
  }
  return pts;
}

std::string pr_figure(const PlaceReport& r) {
  svg::Plot plot(860, 420, {0, 1}, {0, 1.02}, {64, 340, 16, 48});
  plot.axes("recall", "precision", svg::nice_ticks(0, 1, 5), svg::nice_ticks(0, 1, 5));
  std::vector<svg::LegendEntry> legend;
  for (std::size_t i = 0; i < r.models.size(); ++i) {
    const ModelResult& m = r.models[i];
    const std::string colour = svg::series_colour(int(i));
    const std::vector<svg::Point> pts = pr_steps(m.curve);
    plot.polyline(pts, colour, "pr-curve", 2, svg::series_dash(int(i)));
    plot.marker({m.curve.recall_at_100_precision, 1}, colour, "r100-marker", 4);
    legend.push_back({svg::shorten(m.label, 34) + fmt(" (AUC %.3f)", m.curve.auc), colour, svg::series_dash(int(i)), true});
  }
  plot.legend(legend);
  return plot.str("precision-recall curves");
}

// Each query's best place against its index; the band of correct matches is shaded.
std::string matches_figure(const PlaceReport& r, const ModelResult& m) {
  const double nq = std::max(1, r.query.images), nr = std::max(1, r.ref.images);
  svg::Plot plot(560, 400, {-0.5, nq - 0.5}, {-0.5, nr - 0.5}, {64, 16, 16, 48});
  plot.axes("query image", "best reference image", svg::nice_ticks(0, nq - 1, 5), svg::nice_ticks(0, nr - 1, 5));
  const double t = r.tolerance + 0.5;
  // The correct band, |best - query| <= N, as a polygon between the lines best = query -+ (N + 0.5).
  std::string poly = "<polygon class=\"band\" fill=\"#e8f4ee\" points=\"";
  const double x0 = -0.5, x1 = nq - 0.5;
  const double ylo = -0.5, yhi = nr - 0.5;
  const auto cl = [&](double y) { return std::clamp(y, ylo, yhi); };
  poly += svg::coord(plot.px(x0)) + "," + svg::coord(plot.py(cl(x0 - t))) + " ";
  poly += svg::coord(plot.px(x1)) + "," + svg::coord(plot.py(cl(x1 - t))) + " ";
  poly += svg::coord(plot.px(x1)) + "," + svg::coord(plot.py(cl(x1 + t))) + " ";
  poly += svg::coord(plot.px(x0)) + "," + svg::coord(plot.py(cl(x0 + t))) + "\"/>";
  plot.raw(poly);
  for (std::size_t i = 0; i < m.matches.size(); ++i) {
    const QueryMatch& q = m.matches[i];
    if (q.best < 0) continue;
    const bool ok = is_correct(int(i), q.best, r.tolerance);
    plot.marker({double(i), double(q.best)}, ok ? kCorrect : kWrong, ok ? "match-correct" : "match-wrong", 2.2);
  }
  return plot.str(m.label + ": best place of each query");
}

std::string cell(const std::string& s, bool text = false) { return (text ? "<td class=\"text\">" : "<td>") + escape(s) + "</td>"; }

}  // namespace

std::string place_html(const PlaceReport& r) {
  std::string h = "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>dub4-place eval</title>\n<style>";
  h += kStyle;
  h += "</style>\n</head>\n<body>\n<h1>dub4-place eval: place recognition</h1>\n";
  const auto seq = [](const char* role, const SequenceInfo& s) {
    return std::string("<tr>") + cell(role, true) + cell(s.dir, true) +
           cell(s.log ? "log, an image every " + fmt("%g", s.spacing_m) + " m" : "image folder", true) +
           cell(std::to_string(s.images)) + cell(fmt("%.1f", s.mean_keypoints)) + cell(fmt("%.1f", s.mean_words)) +
           "</tr>\n";
  };
  h += "<table>\n<tr><th>Sequence</th><th>Directory</th><th>Kind</th><th>Images</th><th>SURF keypoints per image</th>"
       "<th>Words per image</th></tr>\n";
  h += seq("reference (places)", r.ref) + seq("query", r.query) + "</table>\n";
  h += "<p class=\"caption\">Vocabulary " + escape(r.vocabulary) + " (" + std::to_string(r.vocabulary_words) +
       " words). Detector model p(z=1|e=1) = " + fmt("%g", r.p_detect) + ", p(z=1|e=0) = " + fmt("%g", r.p_false) +
       ", new-place prior " + fmt("%g", r.p_new_place) + ". Query i is correct when its best place is within &plusmn;" +
       std::to_string(r.tolerance) + " of i.</p>\n";

  h += "<h2>Figures</h2>\n<table>\n<tr><th>Model</th><th>AUC (average precision)</th><th>Recall at 100 % precision</th>"
       "<th>Recall at 1</th><th>Correct / queries with a true match</th></tr>\n";
  for (const ModelResult& m : r.models)
    h += "<tr>" + cell(m.label, true) + cell(fmt("%.4f", m.curve.auc)) + cell(fmt("%.4f", m.curve.recall_at_100_precision)) +
         cell(fmt("%.4f", m.curve.recall_at_1)) +
         cell(std::to_string(m.curve.correct) + " / " + std::to_string(m.curve.with_true_match)) + "</tr>\n";
  h += "</table>\n";

  h += "<h2>Precision-recall</h2>\n<p class=\"caption\">Each query's best place, accepted when its posterior is at "
       "least the threshold, swept from the most confident query down; precision = correct accepted / accepted, "
       "recall = correct accepted / queries with a true match. The dot marks recall at 100 % precision.</p>\n";
  h += "<figure>" + pr_figure(r) + "<figcaption>Precision against recall, both models.</figcaption></figure>\n";

  h += "<h2>Best place of each query</h2>\n<p class=\"caption\">Green: correct (inside the shaded band "
       "|best &minus; query| &le; " + std::to_string(r.tolerance) + "), orange: wrong.</p>\n<div class=\"grid-figs\">\n";
  for (const ModelResult& m : r.models)
    h += "<figure>" + matches_figure(r, m) + "<figcaption>" + escape(m.label) + "</figcaption></figure>\n";
  h += "</div>\n</body>\n</html>\n";
  return h;
}

}  // namespace dub4::place
