// report_html as text: self-contained (no scripts, no external references), escaped, every section
// present exactly when the report holds it, and valid numbers only (browsers reject NaN in SVG).
#include <gtest/gtest.h>

#include <regex>

#include "report_fixtures.h"
#include "tools/eval/report_figures.h"

using namespace dub4::eval;
using dub4::eval::test::count;

namespace {

int matches(const std::string& s, const std::string& pattern) {
  const std::regex re(pattern);
  return static_cast<int>(std::distance(std::sregex_iterator(s.begin(), s.end(), re), std::sregex_iterator()));
}

void expect_self_contained(const std::string& html) {
  for (const char* banned : {"<script", "http://", "https://", "javascript:", "<link", "<img", "<iframe", "url(",
                             "@import", "src=", "href="}) {
    EXPECT_EQ(html.find(banned), std::string::npos) << banned;
  }
  EXPECT_EQ(matches(html, R"(\son[a-z]+\s*=)"), 0) << "event handler attribute";
}

// "nan", "inf", "-nan" as numbers (not inside words such as "sunny").
int non_finite_numbers(const std::string& html) { return matches(html, R"((^|[^A-Za-z])-?(nan|inf|NaN|Inf)([^A-Za-z]|$))"); }

}  // namespace

TEST(ReportHtml, FullReportHasEverySection) {
  const std::string html = report_html(test::full_report());
  expect_self_contained(html);
  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0u);
  EXPECT_EQ(count(html, "<svg"), 9);  // curves, sweep, N-vs-N, 5 trajectories, growth
  EXPECT_EQ(count(html, "</svg>"), 9);
  EXPECT_EQ(count(html, "<tr>"), 1 + 5);  // header and one row per traverse
  // Global RMS beside each node-local one, in the table and the headline.
  EXPECT_EQ(count(html, "<th>RMS lateral (m)</th><th>RMS lateral, global (m)</th>"), 1);
  EXPECT_EQ(count(html, "<th>RMS heading (&deg;)</th><th>RMS heading, global (&deg;)</th>"), 1);
  EXPECT_EQ(count(html, "<td>0.120</td><td>0.170</td><td>0.300</td><td>0.410</td><td>0.800</td><td>0.930</td>"), 5);
  EXPECT_EQ(count(html, "<td>12</td><td class=\"text\"></td></tr>"), 5);  // frames with no reference, then no cue inliers
  EXPECT_NE(html.find("lateral 0.170 m, longitudinal 0.410 m, heading 0.930&deg; global, relative to experience 2"),
            std::string::npos);
  EXPECT_NE(html.find("(24 frame(s) with no reference reachable)"), std::string::npos);  // the headline's 2 traverses
  EXPECT_EQ(count(html, "class=\"curve\""), 4);  // 4 settings: one pooled curve each
  EXPECT_EQ(count(html, "class=\"sweep\""), 2);  // path and distance
  EXPECT_EQ(count(html, "class=\"sweep-marker\""), 4);
  EXPECT_EQ(count(html, "class=\"traj-ok\""), 5 * 3);
  EXPECT_EQ(count(html, "class=\"traj-fail\""), 5 * 2);
  EXPECT_EQ(matches(html, R"(<polyline class="traj-ok"[^>]*stroke="#1a9850")"), 15);
  EXPECT_EQ(matches(html, R"(<polyline class="traj-fail"[^>]*stroke="#d73027")"), 10);
  EXPECT_EQ(matches(html, R"(<rect class="cell-not-run"[^>]*fill="#bdbdbd")"), 3);  // the diagonal, grey
  EXPECT_EQ(count(html, "class=\"cell\""), 6);
  EXPECT_NE(html.find(">0.60</text>"), std::string::npos);  // cell values are written
  EXPECT_EQ(count(html, "class=\"bar\""), 3);
  EXPECT_NE(html.find("3 dusk"), std::string::npos);  // growth bars labelled with the condition
  EXPECT_EQ(non_finite_numbers(html), 0);
  EXPECT_EQ(html, report_html(test::full_report()));
}

TEST(ReportHtml, EscapesText) {
  const std::string html = report_html(test::full_report());
  EXPECT_NE(html.find("town-&lt;b&gt;sunny&lt;/b&gt;"), std::string::npos);
  EXPECT_EQ(html.find("<b>"), std::string::npos);
  EXPECT_NE(html.find("<title>dub4 eval &lt;full&gt; &amp; &quot;complete&quot;</title>"), std::string::npos);
  EXPECT_EQ(html.find("<full>"), std::string::npos);
}

TEST(ReportHtml, SectionsOnlyWhenPresent) {
  const std::string html = report_html(test::two_setting_report());
  expect_self_contained(html);
  EXPECT_EQ(count(html, "<svg"), 1);  // one N_p per policy, no N-vs-N, no positions, no growth
  EXPECT_EQ(html.find("fig. 5.10"), std::string::npos);
  EXPECT_EQ(html.find("N-vs-N"), std::string::npos);
  EXPECT_EQ(count(html, "class=\"curve\""), 2);

  const std::string empty = report_html(EvalReport{});
  expect_self_contained(empty);
  EXPECT_EQ(count(empty, "<svg"), 0);
  EXPECT_NE(empty.find("No traverses were evaluated."), std::string::npos);
}

TEST(ReportHtml, OneSettingGivesOneCurvePerTraverse) {
  EvalReport r = test::two_setting_report();
  r.traverses.pop_back();
  EXPECT_EQ(count(report_html(r), "class=\"curve\""), 2);
  EXPECT_NE(report_html(r).find("a (sunny)"), std::string::npos);
}

TEST(ReportHtml, DegenerateInputsStayValid) {
  EvalReport r;
  r.traverses = {test::traverse("zero", "c", "path", 1, 1, 0, {5, 30}),      // y = 0
                 test::traverse("clean", "c", "path", 2, 1, 100, {})};       // all-zero curve
  r.traverses[0].x = {1, 1, 1};  // a path that never moves
  r.traverses[0].y = {2, 2, 2};
  r.traverses[0].localised = {1};  // shorter than x: the rest counts as not localised
  r.nvsn.map_names = {"m"};
  r.nvsn.live_names = {"l1", "l2"};
  r.nvsn.cells = {NAN};  // too short and not finite: drawn as not run
  r.growth = {{"c", 0, 0}};
  const std::string html = report_html(r);
  expect_self_contained(html);
  EXPECT_EQ(non_finite_numbers(html), 0);
  EXPECT_NE(html.find("no open-loop stretches"), std::string::npos);
  EXPECT_EQ(matches(html, R"(<rect class="cell-not-run")"), 2);
  EXPECT_EQ(count(html, "class=\"traj-ok\"") + count(html, "class=\"traj-fail\""), 2);
}

TEST(ReportHtml, LongTrajectoriesAreDecimated) {
  EvalReport r = test::two_setting_report();
  test::add_loop(r.traverses[0], 200000, {1000, 5000}, {150000, 150003});
  const std::string html = report_html(r);
  EXPECT_LT(html.size(), 80000u);  // ~2000 points at ~12 bytes, not 200k
  EXPECT_EQ(count(html, "class=\"traj-fail\""), 2);
}
