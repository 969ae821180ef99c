// dub4-eval end to end on the pod tests' small world: the JSON the benchmarks rely on, the same JSON
// from two runs, and the experience policy growing the host map on a condition it does not know.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "pod_fixture.h"

namespace {

int run(const std::string& cmd, std::string& out) {
  FILE* p = popen((cmd + " 2>/dev/null").c_str(), "r");
  if (!p) return -1;
  char buf[4096];
  out.clear();
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) out.append(buf, n);
  const int st = pclose(p);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

double number(const std::string& json, const std::string& key) {
  const auto at = json.find("\"" + key + "\": ");
  return at == std::string::npos ? -1 : std::atof(json.c_str() + at + key.size() + 4);
}

}  // namespace

TEST(EvalTool, PrintsTheHeadlineFiguresAndTheSameJsonTwice) {
  const auto& w = dub4::test::PodWorld::get();
  ASSERT_TRUE(w.ok);
  const std::string cmd = std::string(DUB4_EVAL_TOOL) + " --map " + w.db + " --log " + w.live_log + " --np 2 --nr 2 --json";
  std::string a, b;
  ASSERT_EQ(run(cmd + " --report " + w.dir + "/eval.html", a), 0) << a;
  ASSERT_EQ(run(cmd, b), 0);
  EXPECT_EQ(a, b) << "the evaluation must not depend on thread timing";
  for (const char* key : {"p_fail_20m", "p_fail_5m", "rms_lateral_m", "rms_longitudinal_m", "rms_heading_deg"})
    EXPECT_GE(number(a, key), 0) << key << " missing in " << a;
  EXPECT_LE(number(a, "p_fail_20m"), 0.01);
  EXPECT_LT(number(a, "rms_lateral_m"), 0.3);
  EXPECT_LT(number(a, "rms_heading_deg"), 1.0);
  // Global accuracy (§7.4.3): with one experience every node is a reference node, so it equals the
  // node-local figure to the digit, and no frame lacks a reference.
  for (const char* key : {"rms_lateral", "rms_longitudinal"})
    EXPECT_EQ(number(a, std::string(key) + "_global_m"), number(a, std::string(key) + "_m")) << key << " in " << a;
  EXPECT_EQ(number(a, "rms_heading_global_deg"), number(a, "rms_heading_deg")) << a;
  EXPECT_EQ(number(a, "frames_without_reference"), 0) << a;
  std::FILE* f = std::fopen((w.dir + "/eval.html").c_str(), "r");
  ASSERT_NE(f, nullptr);
  std::string html(1 << 20, '\0');
  html.resize(std::fread(html.data(), 1, html.size(), f));
  std::fclose(f);
  EXPECT_NE(html.find("<svg"), std::string::npos) << "the report has its plots";
}

// Under the virtual clock (the default: the pod's budget, modelled costs) the same input with the same
// N_p and N_r gives the same output, for each N_p, including what the pod's journal learns and the merge
// brings home: the runs grow copies of the same map and must grow them alike.
TEST(EvalTool, TheSameJsonForEachNpUnderTheVirtualClock) {
  const auto& w = dub4::test::PodWorld::get();
  ASSERT_TRUE(w.ok);
  for (int np : {1, 2, 4}) {
    std::string out[2];
    for (int k = 0; k < 2; ++k) {
      const std::string db = w.dir + "/eval-np" + std::to_string(np) + "-" + std::to_string(k) + ".db";
      std::filesystem::copy_file(w.db, db, std::filesystem::copy_options::overwrite_existing);
      ASSERT_EQ(run(std::string(DUB4_EVAL_TOOL) + " --map " + db + " --log " + w.night_log + " " + w.live_log +
                        " --experiences --np " + std::to_string(np) + " --nr 2 --json",
                    out[k]),
                0)
          << out[k];
      std::filesystem::remove(db);
    }
    EXPECT_EQ(out[0], out[1]) << "N_p = " << np << ": the evaluation must not depend on thread timing";
    EXPECT_NE(out[0].find("\"new_experiences\": "), std::string::npos) << out[0];
  }
}

TEST(EvalTool, TheExperiencePolicyGrowsTheMapOnAnUnknownCondition) {
  const auto& w = dub4::test::PodWorld::get();
  ASSERT_TRUE(w.ok);
  const std::string db = w.dir + "/eval-grow.db";
  std::filesystem::copy_file(w.db, db, std::filesystem::copy_options::overwrite_existing);
  // The point cues only: the day map's patches localise much of the night (thesis ch. 6, that is what
  // they are for), and this test needs a condition the map does not know.
  const std::string points = " --cues brief-gray,brief-inv,surf-gray,surf-inv";
  std::string out;
  ASSERT_EQ(run(std::string(DUB4_EVAL_TOOL) + " --map " + db + " --log " + w.night_log + points + " --lifelong --json", out), 0);
  const auto at = out.find("\"new_experiences\": ");
  ASSERT_NE(at, std::string::npos) << out;
  EXPECT_GE(std::atoi(out.c_str() + at + 19), 1) << out;
  std::string again;  // the night is now in the map: localising it again needs no new experience
  ASSERT_EQ(run(std::string(DUB4_EVAL_TOOL) + " --map " + db + " --log " + w.night_log + points + " --np 2 --nr 2 --json", again), 0);
  EXPECT_LT(number(again, "p_fail_5m"), number(out, "p_fail_5m")) << again;
  // The new experience joined the graph, so every frame reaches the reference (the first experience)
  // through it and is scored globally.
  EXPECT_EQ(number(again, "frames_without_reference"), 0) << again;
  for (const char* key : {"rms_lateral_global_m", "rms_longitudinal_global_m", "rms_heading_global_deg"}) {
    EXPECT_EQ(again.find("\"" + std::string(key) + "\": null"), std::string::npos) << key << " in " << again;
    EXPECT_GE(number(again, key), 0) << key << " missing in " << again;
  }
}
