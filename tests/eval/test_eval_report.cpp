// P(x > X) by hand (thesis §3.2.1), pooling over traverses, the exact step curve, trajectory
// decimation, and the SVG helpers the figures rely on.
#include <gtest/gtest.h>

#include <cmath>

#include "report_fixtures.h"
#include "tools/eval/report_aggregate.h"
#include "tools/eval/report_figures.h"
#include "tools/eval/report_svg.h"

using namespace dub4::eval;
using dub4::eval::test::traverse;

TEST(PFail, HandComputed) {
  const TraverseResult t = traverse("t", "c", "path", 1, 1, 100, {3, 8, 25});
  EXPECT_DOUBLE_EQ(p_fail(t, 0), 0.36);
  EXPECT_DOUBLE_EQ(p_fail(t, 5), 0.33);
  EXPECT_DOUBLE_EQ(p_fail(t, 20), 0.25);
  EXPECT_DOUBLE_EQ(p_fail(t, 24.999), 0.25);
  EXPECT_DOUBLE_EQ(p_fail(t, 25), 0.0);  // strictly greater than X
  EXPECT_DOUBLE_EQ(p_fail(t, 8), 0.25);
  EXPECT_DOUBLE_EQ(p_fail(t, 2.5), 0.36);
}

TEST(PFail, ZeroWhenNothingDriven) {
  EXPECT_EQ(p_fail(traverse("t", "c", "path", 1, 1, 0, {3, 8}), 0), 0);
  EXPECT_EQ(p_fail(traverse("t", "c", "path", 1, 1, 100, {}), 0), 0);
}

TEST(PFail, ThesisFigure34) {
  // Two vehicles, 1 km each: five 20 m failures against one 100 m failure. Same 10 % of frames,
  // but only the second ever drives more than 20 m open loop.
  const TraverseResult five = traverse("five", "c", "path", 1, 1, 1000, {20, 20, 20, 20, 20});
  const TraverseResult one = traverse("one", "c", "path", 1, 1, 1000, {100});
  EXPECT_DOUBLE_EQ(p_fail(five, 10), 0.1);
  EXPECT_DOUBLE_EQ(p_fail(one, 10), 0.1);
  EXPECT_DOUBLE_EQ(p_fail(five, 20), 0.0);
  EXPECT_DOUBLE_EQ(p_fail(one, 20), 0.1);
}

TEST(Pooling, DistanceWeightedAndFrameWeighted) {
  const EvalReport r = test::two_setting_report();
  const Headline h = headline_of(r);
  EXPECT_EQ(h.setting, (Setting{"path", 2, 1}));
  EXPECT_EQ(h.traverses, 2);
  EXPECT_NEAR(h.p_fail_5m, 63.0 / 300, 1e-12);
  EXPECT_NEAR(h.p_fail_20m, 55.0 / 300, 1e-12);
  EXPECT_NEAR(h.rms_lateral_m, std::sqrt(0.13), 1e-12);
  EXPECT_NEAR(h.rms_longitudinal_m, std::sqrt((100 * 0.01 + 300 * 0.09) / 400), 1e-12);
  EXPECT_NEAR(h.rms_heading_deg, std::sqrt((100 * 1.0 + 300 * 4.0) / 400), 1e-12);
  // Global RMS: weighted by the frames each traverse scored globally (80 and 300), not by its frames.
  EXPECT_NEAR(h.rms_lateral_global_m, std::sqrt(47.0 / 380), 1e-12);
  EXPECT_NEAR(h.rms_longitudinal_global_m, std::sqrt(40.8 / 380), 1e-12);
  EXPECT_NEAR(h.rms_heading_global_deg, std::sqrt(2055.0 / 380), 1e-12);
  EXPECT_GT(std::abs(h.rms_lateral_global_m - std::sqrt((100 * 0.25 + 300 * 0.09) / 400)), 1e-3);
  EXPECT_EQ(h.frames_without_reference, 20);  // the other setting's 7 are not pooled
  EXPECT_EQ(h.reference_experience, 1);
  // Not the mean of the per-traverse values (0.33 and 0.15): the longer run weighs more.
  EXPECT_GT(std::abs(h.p_fail_5m - (0.33 + 0.15) / 2), 0.01);
}

TEST(Pooling, EmptyReportHasZeroHeadline) {
  const Headline h = headline_of(EvalReport{});
  EXPECT_EQ(h.traverses, 0);
  EXPECT_EQ(h.p_fail_5m, 0);
  EXPECT_EQ(h.rms_lateral_m, 0);
}

TEST(Pooling, GlobalRmsOnlyOverFramesScoredGlobally) {
  TraverseResult none = traverse("none", "c", "path", 1, 1, 100, {});  // no frame reached the reference
  none.frames = 50, none.frames_without_reference = 50, none.rms_lateral_global_m = NAN;
  TraverseResult some = traverse("some", "c", "path", 1, 1, 100, {});
  some.frames = 40, some.frames_without_reference = 10, some.rms_lateral_global_m = 0.2;
  EXPECT_NEAR(pooled_global_rms({&none, &some}, &TraverseResult::rms_lateral_global_m), 0.2, 1e-12);
  EXPECT_TRUE(std::isnan(pooled_global_rms({&none}, &TraverseResult::rms_lateral_global_m)));  // no figure, not 0
  EvalReport r;
  r.traverses = {none, some};
  EXPECT_EQ(headline_of(r).frames_without_reference, 60);
}

TEST(Curve, ExactStepsMatchPFail) {
  const TraverseResult t = traverse("t", "c", "path", 1, 1, 100, {3, 8, 8, 25, 60});
  const std::vector<svg::Point> c = p_fail_curve({&t}, 50);
  // Start, a drop at each distinct d <= 50 (two corners each), end: 1 + 2 * 3 + 1 points.
  ASSERT_EQ(c.size(), 8u);
  EXPECT_EQ(c.front().x, 0);
  EXPECT_DOUBLE_EQ(c.front().y, p_fail(t, 0));
  EXPECT_EQ(c.back().x, 50);
  EXPECT_DOUBLE_EQ(c.back().y, 0.6);  // the 60 m stretch is beyond the plotted range
  for (std::size_t i = 1; i + 1 < c.size(); i += 2) {
    EXPECT_EQ(c[i].x, c[i + 1].x);
    EXPECT_DOUBLE_EQ(c[i].y, p_fail(t, c[i].x - 1e-9));  // just before the drop
    EXPECT_DOUBLE_EQ(c[i + 1].y, p_fail(t, c[i].x));     // at the drop
  }
}

TEST(Curve, AllZeroIsFlat) {
  const TraverseResult t = traverse("t", "c", "path", 1, 1, 100, {});
  const std::vector<svg::Point> c = p_fail_curve({&t}, 50);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c[0].y, 0);
  EXPECT_EQ(c[1].y, 0);
}

namespace {

int points(const std::vector<TrajectoryRun>& runs) {
  int n = 0;
  for (const TrajectoryRun& r : runs) n += static_cast<int>(r.pts.size());
  return n;
}

}  // namespace

TEST(Trajectory, RunsFollowTheLocalisedFlag) {
  TraverseResult t = traverse("t", "c", "path", 1, 1, 100, {});
  test::add_loop(t, 100, {20, 30}, {70, 71});
  const std::vector<TrajectoryRun> runs = trajectory_runs(t, 2000);
  ASSERT_EQ(runs.size(), 5u);
  const bool expected[] = {true, false, true, false, true};
  for (std::size_t i = 0; i < runs.size(); ++i) EXPECT_EQ(runs[i].localised, expected[i]) << i;
  EXPECT_EQ(runs[1].pts.size(), 11u);  // frames 20..29 and the point where green resumes
  for (std::size_t i = 1; i < runs.size(); ++i) {  // runs join without a gap
    EXPECT_EQ(runs[i - 1].pts.back().x, runs[i].pts.front().x);
    EXPECT_EQ(runs[i - 1].pts.back().y, runs[i].pts.front().y);
  }
}

TEST(Trajectory, DecimationKeepsEveryFailure) {
  TraverseResult t = traverse("t", "c", "path", 1, 1, 100, {});
  test::add_loop(t, 100000, {40000, 40001}, {70000, 70100});  // a one-frame failure among 100k frames
  const std::vector<TrajectoryRun> runs = trajectory_runs(t, 2000);
  EXPECT_LE(points(runs), 2000 + 8);  // bins, plus shared boundary points and the last frame
  ASSERT_EQ(runs.size(), 5u);
  EXPECT_FALSE(runs[1].localised);
  EXPECT_FALSE(runs[3].localised);
  EXPECT_NEAR(runs.back().pts.back().x, t.x.back(), 1e-12);  // reaches the end of the traverse
}

TEST(Trajectory, NonFinitePositionsBreakTheLine) {
  TraverseResult t = traverse("t", "c", "path", 1, 1, 100, {});
  test::add_loop(t, 50, {0, 0}, {0, 0});
  t.x[25] = NAN;
  const std::vector<TrajectoryRun> runs = trajectory_runs(t, 2000);
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_EQ(points(runs), 49);
  EXPECT_TRUE(runs[0].localised && runs[1].localised);
  EXPECT_EQ(trajectory_runs(TraverseResult{}, 2000).size(), 0u);
  EXPECT_EQ(trajectory_svg(TraverseResult{}), "");
}

TEST(Svg, EscapeAndTicks) {
  EXPECT_EQ(svg::escape("a<b>&\"c'"), "a&lt;b&gt;&amp;&quot;c&#39;");
  EXPECT_EQ(svg::nice_ticks(0, 50, 5), (std::vector<double>{0, 10, 20, 30, 40, 50}));
  EXPECT_EQ(svg::nice_ticks(0, 0.2, 5), (std::vector<double>{0, 0.05, 0.1, 0.15, 0.2}));
  EXPECT_EQ(svg::nice_ticks(-3, 3, 3), (std::vector<double>{-2, 0, 2}));
  EXPECT_EQ(svg::nice_ceil(0.33), 0.5);
  EXPECT_EQ(svg::nice_ceil(0.2), 0.2);
  EXPECT_EQ(svg::nice_ceil(0), 1);
  EXPECT_EQ(svg::coord(NAN), "0.0");
  EXPECT_EQ(svg::fmt("%.2f", INFINITY), "n/a");
  EXPECT_EQ(svg::shorten("abcdef", 10), "abcdef");
  EXPECT_EQ(svg::shorten("abcdefghijkl", 8), "abcde...");
  EXPECT_EQ(svg::shorten("abcd\xCE\x93xyz", 8), "abcd...");  // never splits the 2-byte Γ
}
