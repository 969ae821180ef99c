// The host tools' progress reporter (tools/common/progress.h): what it prints in each style.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "tools/common/progress.h"

namespace dub4::host {
namespace {

// Everything written to stderr while `body` runs.
template <class F>
std::string capture_stderr(F body) {
  char path[] = "/tmp/dub4_progress_XXXXXX";
  const int fd = mkstemp(path);
  EXPECT_GE(fd, 0);
  std::fflush(stderr);
  const int saved = dup(2);
  dup2(fd, 2);
  body();
  std::fflush(stderr);
  dup2(saved, 2);
  close(saved);
  close(fd);
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  std::remove(path);
  return s.str();
}

std::vector<std::string> lines(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

TEST(Progress, DescribeGivesPercentCountTimeAndWhatIsLeft) {
  EXPECT_EQ(ProgressReporter::describe("render dusk", "frames", 250, 1000, 10), "render dusk:  25 % (250/1000 frames), 10 s, ~30 s left");
  EXPECT_EQ(ProgressReporter::describe("build", "frames", 1000, 1000, 125), "build: 100 % (1000/1000 frames), 2 min 05 s");
  EXPECT_EQ(ProgressReporter::describe("x", "nodes", 7, 0, 3), "x: 7 nodes, 3 s");
}

TEST(Progress, LinesStylePrintsEveryTenPercentAndADoneLine) {
  const std::string out = capture_stderr([] {
    ProgressReporter p("render dusk", "frames", 0, ProgressStyle::Lines);
    for (int i = 1; i <= 1000; ++i) p.update(i, 1000);
    p.finish();
  });
  const auto l = lines(out);
  ASSERT_EQ(l.size(), 12u) << out;  // the first update (the step has started), 10 %, 20 %, ..., 100 %, done
  EXPECT_EQ(l[0].rfind("render dusk:   0 % (1/1000 frames)", 0), 0u) << l[0];
  EXPECT_EQ(l[1].rfind("render dusk:  10 % (100/1000 frames)", 0), 0u) << l[1];
  EXPECT_EQ(l[10].rfind("render dusk: 100 % (1000/1000 frames)", 0), 0u) << l[10];
  EXPECT_EQ(l[11].rfind("render dusk: done, 1000 frames in ", 0), 0u) << l[11];
  EXPECT_EQ(out.find('\r'), std::string::npos);
}

TEST(Progress, BarStyleRedrawsOneLineAndEndsIt) {
  const std::string out = capture_stderr([] {
    ProgressReporter p("export", "nodes", 200, ProgressStyle::Bar);
    for (int i = 1; i <= 200; ++i) p.update(i);
    p.finish("up to date");
  });
  EXPECT_EQ(out.rfind("\r[", 0), 0u) << out;
  EXPECT_NE(out.find("] export: 100 % (200/200 nodes)"), std::string::npos) << out;
  EXPECT_NE(out.find("\rexport: up to date in "), std::string::npos) << out;
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;  // one line on the terminal
  EXPECT_EQ(out.back(), '\n');
}

TEST(Progress, OffPrintsNothingAndTheEnvironmentChooses) {
  EXPECT_EQ(capture_stderr([] {
              ProgressReporter p("x", "frames", 10, ProgressStyle::Off);
              p.update(5);
              Heartbeat h("y", ProgressStyle::Off);
            }),
            "");
  setenv("DUB4_PROGRESS", "lines", 1);
  EXPECT_EQ(progress_style(), ProgressStyle::Lines);
  setenv("DUB4_PROGRESS", "bar", 1);
  EXPECT_EQ(progress_style(), ProgressStyle::Bar);
  setenv("DUB4_PROGRESS", "off", 1);
  EXPECT_EQ(progress_style(), ProgressStyle::Off);
  unsetenv("DUB4_PROGRESS");
}

TEST(Progress, HeartbeatSaysItStartedAndWhenItEnded) {
  const std::string out = capture_stderr([] {
    Heartbeat h("merge j.sqlite", ProgressStyle::Lines);
    h.stop("done");
  });
  const auto l = lines(out);
  ASSERT_EQ(l.size(), 2u) << out;
  EXPECT_EQ(l[0], "merge j.sqlite ...");
  EXPECT_EQ(l[1].rfind("merge j.sqlite: done in ", 0), 0u) << l[1];
}

}  // namespace
}  // namespace dub4::host
