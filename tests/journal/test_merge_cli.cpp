// `dub4-map merge JOURNAL --map host.db`: exit status and messages as an operator at the depot sees them.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <fstream>

#include "tests/journal/journal_fixtures.h"

using namespace dub4;
using namespace dub4::journal_test;

namespace {

int run(const std::string& args, std::string& out) {
  FILE* p = popen((std::string(DUB4_MAP_TOOL) + " " + args + " 2>&1").c_str(), "r");
  if (!p) return -1;
  out.clear();
  char buf[4096];
  for (std::size_t got; (got = std::fread(buf, 1, sizeof buf, p)) > 0;) out.append(buf, got);
  const int st = pclose(p);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

std::string journal_of_one_experience(const std::string& name) {
  const std::string path = scratch(name);
  journal::PodJournal j({});
  EXPECT_TRUE(j.open(path, 2, kCalib, "pod-cli").ok);
  const auto lms = landmarks(7, 2);
  EXPECT_TRUE(j.begin_experience({0, 3}, pose(0.5, 0, 0), kLinkCov, 1.0, "hail"));
  EXPECT_TRUE(j.add_node(1.0, pose(0, 0, 0), covariance(0.01), lms.data(), 7));
  EXPECT_TRUE(j.add_node(1.5, pose(1, 0, 0), covariance(0.01), lms.data(), 7));
  EXPECT_TRUE(j.end_experience(true, {1, 1}, pose(0.3, 0, 0), kLinkCov));
  EXPECT_TRUE(j.add_path_edge({0, 2}, {0, 3}, 0.9));
  return path;
}

}  // namespace

TEST(MergeCommand, MergesOnceThenRefusesWithANamedError) {
  const std::string host = scratch("cli_host"), j = journal_of_one_experience("cli");
  make_host(host);
  std::string out;
  ASSERT_EQ(run("merge " + j + " --map " + host, out), 0) << out;
  EXPECT_NE(out.find("1 experiences, 2 nodes, 14 landmarks, 2 loop closures, 1 path edges"), std::string::npos) << out;
  EXPECT_NE(out.find("no loop closures along new experiences: the journal has no calibration"), std::string::npos)
      << "a journal opened with a calibration hash only says why it merged without closures along\n" << out;
  EXPECT_EQ(counts(host).experiences, 3u);
  EXPECT_EQ(run("merge " + j + " --map " + host, out), 1);
  EXPECT_NE(out.find("already merged"), std::string::npos) << out;
  EXPECT_EQ(counts(host).experiences, 3u);
  ASSERT_EQ(run("verify " + host, out), 0) << out;
}

// Issue 15: a fleet's night merges many pods' journals in one run, in the order given; run again with
// --skip-merged (a run cut short), the ones already merged are skipped, not refused.
TEST(MergeCommand, ManyJournalsInOrderAndSkipMergedForARunAgain) {
  const std::string host = scratch("cli_many_host"), a = journal_of_one_experience("cli_many_a"),
                    b = journal_of_one_experience("cli_many_b");
  make_host(host);
  std::string out;
  ASSERT_EQ(run("merge " + a + " --map " + host, out), 0) << out;  // the first, before the run was cut short
  EXPECT_EQ(run("merge " + a + " " + b + " --map " + host, out), 1) << "without --skip-merged, a refusal";
  EXPECT_NE(out.find("already merged"), std::string::npos) << out;
  EXPECT_EQ(counts(host).experiences, 3u);
  ASSERT_EQ(run("merge " + a + " " + b + " --map " + host + " --skip-merged", out), 0) << out;
  EXPECT_NE(out.find(a + ": already merged into " + host + ", skipped"), std::string::npos) << out;
  EXPECT_EQ(counts(host).experiences, 4u) << "b merged";
  ASSERT_EQ(run("merge " + a + " " + b + " --map " + host + " --skip-merged", out), 0) << out;
  EXPECT_EQ(counts(host).experiences, 4u) << "nothing merged twice";
  ASSERT_EQ(run("verify " + host, out), 0) << out;
}

TEST(MergeCommand, RefusesForeignFilesOtherCamerasAndBadArguments) {
  const std::string host = scratch("cli_host2"), other = scratch("cli_other"), j = journal_of_one_experience("cli2");
  make_host(host);
  make_host(other, kOtherCalib);
  const std::string junk = scratch("cli_junk");
  std::ofstream(junk) << "not sqlite";
  std::string out;
  EXPECT_EQ(run("merge " + junk + " --map " + host, out), 1);
  EXPECT_NE(out.find("not a journal"), std::string::npos) << out;
  EXPECT_NE(out.find(junk), std::string::npos) << out;
  EXPECT_EQ(run("merge " + j + " --map " + other, out), 1);
  EXPECT_NE(out.find("calibration mismatch"), std::string::npos) << out;
  EXPECT_EQ(counts(other).experiences, 2u);
  EXPECT_EQ(run("merge " + j, out), 2) << "no --map";
  EXPECT_NE(out.find("--map"), std::string::npos) << out;
  EXPECT_EQ(run("merge " + junk + " " + j + " --map " + host, out), 1) << "many journals: the run stops at the first refused";
  EXPECT_NE(out.find("not a journal"), std::string::npos) << out;
  EXPECT_EQ(run("merge " + j + " --map " + host + " --calib " + scratch("cli_nocalib"), out), 1) << "no such calib.yml";
  EXPECT_NE(out.find("cli_nocalib"), std::string::npos) << out;
  EXPECT_EQ(run("merge " + j + " --map " + scratch("cli_nomap"), out), 1) << "a map that does not exist";
  EXPECT_EQ(counts(host).experiences, 2u);
}
