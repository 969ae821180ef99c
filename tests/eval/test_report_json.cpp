// report_json: deterministic, valid JSON (checked by Python's parser), headline pooled over the
// first setting only, latency only on request.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "report_fixtures.h"
#include "tools/eval/report_aggregate.h"

using namespace dub4::eval;
using dub4::eval::test::count;

namespace {

// The number after the first "key": in the text. The headline keys precede "traverses" (fixed key
// order), so the first occurrence is the headline's.
double first_number(const std::string& json, const std::string& key) {
  const std::size_t at = json.find("\"" + key + "\": ");
  if (at == std::string::npos) return NAN;
  return std::strtod(json.c_str() + at + key.size() + 4, nullptr);
}

constexpr const char* kPython = "/usr/bin/python3";

}  // namespace

TEST(ReportJson, Deterministic) {
  const EvalReport r = test::full_report();
  EXPECT_EQ(report_json(r, false), report_json(r, false));
  EXPECT_EQ(report_json(r, true), report_json(test::full_report(), true));
}

// Tolerances of 1e-5: numbers are written with 6 significant digits.
TEST(ReportJson, HeadlinePoolsTheFirstSetting) {
  const std::string json = report_json(test::two_setting_report(), false);
  EXPECT_NEAR(first_number(json, "p_fail_5m"), 0.21, 1e-5);
  EXPECT_NEAR(first_number(json, "p_fail_20m"), 55.0 / 300, 1e-5);
  EXPECT_NEAR(first_number(json, "rms_lateral_m"), std::sqrt(0.13), 1e-5);
  EXPECT_NEAR(first_number(json, "rms_longitudinal_m"), std::sqrt(0.07), 1e-5);
  EXPECT_NEAR(first_number(json, "rms_heading_deg"), std::sqrt(3.25), 1e-5);
  EXPECT_NEAR(first_number(json, "rms_lateral_global_m"), std::sqrt(47.0 / 380), 1e-5);
  EXPECT_NEAR(first_number(json, "rms_longitudinal_global_m"), std::sqrt(40.8 / 380), 1e-5);
  EXPECT_NEAR(first_number(json, "rms_heading_global_deg"), std::sqrt(2055.0 / 380), 1e-5);
  EXPECT_EQ(first_number(json, "frames_without_reference"), 20);
  // Per traverse too, beside the node-local ones.
  EXPECT_NE(json.find("\"rms_heading_deg\": 1, \"rms_lateral_global_m\": 0.5, \"rms_longitudinal_global_m\": 0.6, "
                      "\"rms_heading_global_deg\": 1.5, \"frames_without_reference\": 20, \"reference_experience\": 1"),
            std::string::npos)
      << json;
  EXPECT_NE(json.find("\"headline_setting\": {\"policy\": \"path\", \"np\": 2, \"nr\": 1, \"traverses\": 2}"),
            std::string::npos);
  EXPECT_EQ(count(json, "\"name\": "), 3);  // every traverse, including the other setting
  EXPECT_NE(json.find("\"open_loop_m\": [3, 8, 25]"), std::string::npos);
  EXPECT_EQ(json.find("\"x\""), std::string::npos);  // no per-frame arrays
  EXPECT_EQ(json.find("nvsn"), std::string::npos);   // absent sections are left out
  EXPECT_EQ(json.find("growth"), std::string::npos);
}

TEST(ReportJson, LatencyOnlyWithTiming) {
  const EvalReport r = test::two_setting_report();
  EXPECT_EQ(report_json(r, false).find("latency"), std::string::npos);
  const std::string timed = report_json(r, true);
  EXPECT_EQ(count(timed, "\"latency_ms_median\": "), 3);
  EXPECT_NE(timed.find("\"latency_ms_median\": 12.5, \"latency_ms_p99\": 40.25"), std::string::npos);
}

TEST(ReportJson, EscapesAndNonFinite) {
  EvalReport r = test::two_setting_report();
  r.title = "quote \" backslash \\ newline \n tab \t";
  r.traverses[0].rms_heading_deg = NAN;
  r.traverses[0].rms_lateral_global_m = NAN;  // no frame reached the reference
  const std::string json = report_json(r, false);
  EXPECT_NE(json.find("\"rms_lateral_global_m\": null"), std::string::npos);
  EXPECT_NEAR(first_number(json, "rms_lateral_global_m"), 0.3, 1e-5);
  EXPECT_NE(json.find(R"("quote \" backslash \\ newline \u000a tab \u0009")"), std::string::npos);
  EXPECT_EQ(json.find("nan"), std::string::npos);
  EXPECT_NE(json.find("\"rms_heading_deg\": null"), std::string::npos);
  // A NaN RMS is skipped when pooling rather than poisoning the headline.
  EXPECT_NEAR(first_number(json, "rms_heading_deg"), 2.0, 1e-5);
}

TEST(ReportJson, NvsnAndGrowth) {
  const std::string json = report_json(test::full_report(), false);
  EXPECT_NE(json.find("\"cells\": [[null, 0.05, 0.4], [0.02, null, 0.3], [0.6, 0.1, null]]"), std::string::npos);
  EXPECT_NE(json.find("{\"condition\": \"overcast\", \"new_experiences\": 1, \"new_metres\": 800}"), std::string::npos);
  // The benchmarks' names: the matrix as p_fail_20m, and the mean of the cells that were run.
  EXPECT_NE(json.find("\"p_fail_20m\": [[null, 0.05, 0.4], [0.02, null, 0.3], [0.6, 0.1, null]]"), std::string::npos);
  EXPECT_NEAR(first_number(json, "mean_offdiag_p_fail_20m"), (0.05 + 0.4 + 0.02 + 0.3 + 0.6 + 0.1) / 6, 1e-5);
}

TEST(ReportJson, InliersPerCue) {
  EvalReport r = test::full_report();
  r.traverses[0].cues = {"brief-gray", "surf-inv"};
  r.traverses[0].mean_inliers_by_cue = {70.5, 9.25};
  const std::string json = report_json(r, false);
  EXPECT_NE(json.find("\"cues\": [\"brief-gray\", \"surf-inv\"], \"mean_inliers_by_cue\": {\"brief-gray\": 70.5, \"surf-inv\": 9.25}"),
            std::string::npos);
  EXPECT_NE(report_html(r).find("brief-gray 70.5, surf-inv 9.2"), std::string::npos);
}

TEST(ReportJson, ParsesAsJson) {
  if (access(kPython, X_OK) != 0) GTEST_SKIP() << kPython << " not found: cannot cross-check with Python's parser";
  const auto path = std::filesystem::temp_directory_path() / ("dub4_report_" + std::to_string(getpid()) + ".json");
  for (const EvalReport& r : {test::full_report(), test::two_setting_report(), EvalReport{}}) {
    {
      std::ofstream(path) << report_json(r, true);
    }
    int rc = 0;
    const std::string out = test::run(
        std::string(kPython) +
            " -c 'import json,sys; d=json.load(sys.stdin); print(\" \".join(d.keys())); "
            "print(d[\"p_fail_5m\"], d[\"p_fail_20m\"], d[\"rms_lateral_m\"], d[\"rms_lateral_global_m\"], "
            "len(d[\"traverses\"]))' < " +
            path.string() + " 2>&1",
        rc);
    ASSERT_EQ(rc, 0) << out;
    std::istringstream lines(out);
    std::string keys;
    std::getline(lines, keys);
    const std::string head = "title map headline_setting p_fail_20m p_fail_5m rms_lateral_m rms_longitudinal_m "
                             "rms_heading_deg rms_lateral_global_m rms_longitudinal_global_m rms_heading_global_deg "
                             "frames_without_reference traverses";
    EXPECT_EQ(keys.substr(0, head.size()), head);
    double p5 = 0, p20 = 0, rms = 0, rms_global = 0;
    std::size_t n = 0;
    lines >> p5 >> p20 >> rms >> rms_global >> n;
    const Headline h = headline_of(r);
    EXPECT_NEAR(p5, h.p_fail_5m, 1e-5);
    EXPECT_NEAR(p20, h.p_fail_20m, 1e-5);
    EXPECT_NEAR(rms, h.rms_lateral_m, 1e-5);
    EXPECT_NEAR(rms_global, h.rms_lateral_global_m, 1e-5);
    EXPECT_EQ(n, r.traverses.size());
  }
  std::filesystem::remove(path);
}
