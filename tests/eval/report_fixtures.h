#pragma once
// Reports with hand-checkable numbers for the report tests.
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include "tools/eval/eval_report.h"

namespace dub4::eval::test {

inline TraverseResult traverse(std::string name, std::string condition, std::string policy, int np, int nr,
                               double length_m, std::vector<double> open_loop_m) {
  TraverseResult t;
  t.name = std::move(name);
  t.condition = std::move(condition);
  t.policy = std::move(policy);
  t.np = np;
  t.nr = nr;
  t.length_m = length_m;
  t.open_loop_m = std::move(open_loop_m);
  t.p_fail_5m = p_fail(t, 5);
  t.p_fail_20m = p_fail(t, 20);
  return t;
}

// A loop of `frames` positions around a 200 m x 120 m ellipse, localised except in [a, b) and [c, d).
inline void add_loop(TraverseResult& t, int frames, std::pair<int, int> fail1, std::pair<int, int> fail2) {
  for (int i = 0; i < frames; ++i) {
    const double a = 2 * std::numbers::pi * i / frames;
    t.x.push_back(100 * std::cos(a));
    t.y.push_back(60 * std::sin(a));
    const bool fail = (i >= fail1.first && i < fail1.second) || (i >= fail2.first && i < fail2.second);
    t.localised.push_back(fail ? 0 : 1);
  }
  t.frames = frames;
  t.localised_frames = frames - (fail1.second - fail1.first) - (fail2.second - fail2.first);
}

// Two settings: (path, 2, 1) twice, then (distance, 4, 1). The headline pools the first two:
// P(x>5) = (8 + 25 + 30) / 300 = 0.21, P(x>20) = (25 + 30) / 300 = 0.18333,
// RMS lateral = sqrt((100 * 0.2^2 + 300 * 0.4^2) / 400) = sqrt(0.13). The global RMS pools over the
// frames scored globally (a: 80 of 100 reach the reference): lateral = sqrt((80 * 0.5^2 + 300 * 0.3^2)
// / 380) = sqrt(47 / 380), longitudinal sqrt((80 * 0.6^2 + 300 * 0.2^2) / 380) = sqrt(40.8 / 380),
// heading sqrt((80 * 1.5^2 + 300 * 2.5^2) / 380) = sqrt(2055 / 380); 20 frames without reference.
inline EvalReport two_setting_report() {
  EvalReport r;
  r.title = "two settings";
  r.map_description = "1 experience (sunny), 120 nodes";
  TraverseResult a = traverse("a", "sunny", "path", 2, 1, 100, {3, 8, 25});
  a.frames = 100, a.rms_lateral_m = 0.2, a.rms_longitudinal_m = 0.1, a.rms_heading_deg = 1.0;
  a.frames_without_reference = 20, a.reference_experience = 1;
  a.rms_lateral_global_m = 0.5, a.rms_longitudinal_global_m = 0.6, a.rms_heading_global_deg = 1.5;
  TraverseResult b = traverse("b", "overcast", "path", 2, 1, 200, {30});
  b.frames = 300, b.rms_lateral_m = 0.4, b.rms_longitudinal_m = 0.3, b.rms_heading_deg = 2.0;
  b.reference_experience = 1;
  b.rms_lateral_global_m = 0.3, b.rms_longitudinal_global_m = 0.2, b.rms_heading_global_deg = 2.5;
  TraverseResult c = traverse("c", "night", "distance", 4, 1, 100, {50});
  c.frames = 50, c.rms_lateral_m = 9, c.rms_longitudinal_m = 9, c.rms_heading_deg = 9;
  c.rms_lateral_global_m = 9, c.rms_longitudinal_global_m = 9, c.rms_heading_global_deg = 9, c.frames_without_reference = 7;
  c.latency_ms_median = 12.5, c.latency_ms_p99 = 40.25;
  r.traverses = {a, b, c};
  return r;
}

// Every section: 5 traverses over 4 settings (a sweep of N_p for both policies), each with a
// 3000-frame trajectory that has two failures (so 3 green and 2 red runs); a 3 x 3 N-vs-N matrix
// with its diagonal not run; 3 growth points. One name holds markup that must stay text.
inline EvalReport full_report() {
  EvalReport r;
  r.title = "dub4 eval <full> & \"complete\"";
  r.map_description = "2 experiences (overcast, sunny-afternoon), 2028 nodes";
  r.traverses = {
      traverse("town-<b>sunny</b>", "sunny", "path", 1, 1, 1200, {3, 8, 25, 40}),
      traverse("town-overcast", "overcast", "path", 1, 1, 1100, {6, 12}),
      traverse("town-sunny", "sunny", "path", 2, 1, 1200, {4}),
      traverse("town-sunny", "sunny", "distance", 1, 1, 1200, {10, 22, 30}),
      traverse("town-sunny", "sunny", "distance", 2, 1, 1200, {9, 21}),
  };
  for (TraverseResult& t : r.traverses) {
    add_loop(t, 3000, {1000, 1200}, {2500, 2550});
    t.rms_lateral_m = 0.12, t.rms_longitudinal_m = 0.3, t.rms_heading_deg = 0.8;
    t.rms_lateral_global_m = 0.17, t.rms_longitudinal_global_m = 0.41, t.rms_heading_global_deg = 0.93;
    t.frames_without_reference = 12, t.reference_experience = 2;
  }
  r.nvsn.map_names = {"sunny", "overcast", "dusk"};
  r.nvsn.live_names = {"sunny", "overcast", "dusk"};
  r.nvsn.cells = {-1, 0.05, 0.4, 0.02, -1, 0.3, 0.6, 0.1, -1};
  r.growth = {{"sunny", 1, 1200}, {"overcast", 1, 800}, {"dusk", 0, 0}};
  return r;
}

inline int count(const std::string& haystack, const std::string& needle) {
  int n = 0;
  for (std::size_t at = haystack.find(needle); at != std::string::npos; at = haystack.find(needle, at + needle.size())) {
    ++n;
  }
  return n;
}

// Runs a shell command; returns its stdout and sets rc to its exit status.
inline std::string run(const std::string& command, int& rc) {
  std::string out;
  FILE* p = popen(command.c_str(), "r");
  if (!p) {
    rc = -1;
    return out;
  }
  char buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof(buf), p)) > 0;) out.append(buf, n);
  const int status = pclose(p);
  rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return out;
}

}  // namespace dub4::eval::test
