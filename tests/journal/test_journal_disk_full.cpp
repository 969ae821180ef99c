// A full disk: the journal's size limit (PRAGMA max_page_count, the same SQLITE_FULL a full flash
// gives) makes the writer's transactions fail. Experiences are dropped and counted, healthy() turns
// false with the reason, stderr gets one warning rather than one per failure, the frame path keeps
// returning at once, and once something fits again the journal is healthy and still mergeable.
#include <gtest/gtest.h>

#include <chrono>
#include <utility>

#include "tests/journal/journal_fixtures.h"

using namespace dub4;
using namespace dub4::journal_test;

namespace {

using Clock = std::chrono::steady_clock;

// Records one experience of `nodes` nodes (and a path edge if asked); returns the slowest frame-path call.
Clock::duration record(journal::PodJournal& j, int nodes, const std::vector<MapLandmark>& lms, bool path_edge) {
  Clock::duration slowest{0};
  const auto timed = [&](auto&& call) {
    const auto t0 = Clock::now();
    EXPECT_TRUE(call());
    slowest = std::max(slowest, Clock::now() - t0);
  };
  timed([&] { return j.begin_experience({0, 1}, pose(0.3, 0, 0), kLinkCov, 5.0, "fog"); });
  for (int k = 0; k < nodes; ++k)
    timed([&] { return j.add_node(5.0 + k, pose(1, 0, 0), covariance(0.01), lms.data(), std::uint32_t(lms.size())); });
  timed([&] { return j.end_experience(true, {1, 2}, pose(0.1, 0, 0), kLinkCov); });
  if (path_edge) timed([&] { return j.add_path_edge({0, 1}, {0, 2}, 6.0); });
  return slowest;
}

}  // namespace

TEST(PodJournalDiskFull, WritesFailWithoutTheFramePathNoticingAndRecoverWhenSpaceReturns) {
  const std::string path = scratch("full"), host = scratch("full_host");
  make_host(host);
  journal::JournalCapacity cap;
  cap.max_file_bytes = 160 * 1024;  // the schema takes ~40 KB; one big experience needs ~1 MB
  const auto big = landmarks(1000, 3), small = landmarks(10, 4);
  journal::PodJournal j(cap);
  ASSERT_TRUE(j.open(path, 2, kCalib, "pod-full").ok);

  testing::internal::CaptureStderr();
  Clock::duration slowest{0};
  for (int round = 0; round < 6; ++round) {
    slowest = std::max(slowest, record(j, 20, big, false));  // a path edge that fits would restore health
    ASSERT_TRUE(j.flush());  // each round's write has failed before the next round starts
    EXPECT_FALSE(j.healthy()) << "round " << round;
  }
  const std::string warnings = testing::internal::GetCapturedStderr();
  auto c = j.counters();
  EXPECT_EQ(c.experiences_written, 0u);
  EXPECT_EQ(c.experiences_dropped, 6u);
  EXPECT_GE(c.write_errors, 6u);
  char err[320];
  j.last_error(err, sizeof err);
  EXPECT_NE(std::string(err).find("full"), std::string::npos) << err;
  std::size_t lines = 0;
  for (std::size_t at = 0; (at = warnings.find("dub4 journal: warning", at)) != std::string::npos; ++at) ++lines;
  EXPECT_EQ(lines, 1u) << "rate-limited:\n" << warnings;
  EXPECT_NE(warnings.find("database or disk is full"), std::string::npos) << warnings;
  // The frame path copies into memory and posts a semaphore: microseconds, whatever the disk does.
  const double slowest_ms = std::chrono::duration<double, std::milli>(slowest).count();
  EXPECT_LT(slowest_ms, 20.0);

  // Room for a small experience: the failed ones were rolled back, so it fits, and health returns.
  record(j, 2, small, true);
  ASSERT_TRUE(j.flush());
  c = j.counters();
  EXPECT_EQ(c.experiences_written, 1u);
  EXPECT_TRUE(j.healthy());
  j.close();

  mapstore::MapDb db;
  ASSERT_TRUE(db.open(host, false).ok);
  const auto rep = mapstore::merge_journal(db, path);
  ASSERT_TRUE(rep.ok()) << rep.message;
  EXPECT_EQ(rep.experiences, 1);
  EXPECT_EQ(rep.nodes, 2);
  EXPECT_EQ(rep.landmarks, 20);
  EXPECT_EQ(rep.path_edges, 1);
}

// The disk takes the path edges through an experience but not the experience: the merge skips the
// edges naming its nodes, counts them, and bridges the gap (never fatal), so the host path still
// goes from the map node the pod left to the one it came back to.
TEST(PodJournalDiskFull, PathEdgesThroughAnExperienceTheDiskRefusedAreSkippedAndBridged) {
  const std::string path = scratch("full_path"), host = scratch("full_path_host");
  const auto host_ids = make_host(host);
  journal::JournalCapacity cap;
  cap.max_file_bytes = 160 * 1024;
  const auto big = landmarks(1000, 5);
  journal::PodJournal j(cap);
  ASSERT_TRUE(j.open(path, 2, kCalib, "pod-full").ok);
  ASSERT_TRUE(j.add_path_edge({0, 0}, {0, 1}, 1.0));
  ASSERT_TRUE(j.begin_experience({0, 1}, pose(0.3, 0, 0), kLinkCov, 2.0, "fog"));
  std::vector<journal::NodeRef> nodes;
  for (int k = 0; k < 20; ++k) {
    ASSERT_TRUE(j.add_node(2.0 + k, pose(1, 0, 0), covariance(0.01), big.data(), std::uint32_t(big.size())));
    ASSERT_TRUE(j.last_node(nodes.emplace_back()));
  }
  ASSERT_TRUE(j.end_experience(true, {1, 2}, pose(0.1, 0, 0), kLinkCov));
  journal::NodeRef at{0, 1};
  for (const journal::NodeRef& n : nodes) ASSERT_TRUE(j.add_path_edge(std::exchange(at, n), n, 3.0));
  ASSERT_TRUE(j.add_path_edge(at, {1, 2}, 30.0));
  ASSERT_TRUE(j.add_path_edge({1, 2}, {1, 3}, 31.0));
  testing::internal::CaptureStderr();
  ASSERT_TRUE(j.flush());
  testing::internal::GetCapturedStderr();
  const auto c = j.counters();
  EXPECT_EQ(c.experiences_dropped, 1u);
  EXPECT_EQ(c.path_edges_written, 23u) << "the path edges fit where the experience did not";
  j.close();

  mapstore::MapDb db;
  ASSERT_TRUE(db.open(host, false).ok);
  const auto rep = mapstore::merge_journal(db, path);
  ASSERT_TRUE(rep.ok()) << rep.message;
  EXPECT_EQ(rep.experiences, 0);
  EXPECT_EQ(rep.path_edges_skipped, 21);
  EXPECT_EQ(rep.path_bridges, 1);
  EXPECT_EQ(rep.path_edges, 3);
  std::vector<mapstore::PathEdgeInfo> pe;
  ASSERT_TRUE(db.path_edges(pe).ok);
  ASSERT_EQ(pe.size(), 3u);
  EXPECT_EQ(pe[0].src, host_ids[0][0]);
  EXPECT_EQ(pe[0].dst, host_ids[0][1]);
  EXPECT_EQ(pe[1].src, host_ids[0][1]) << "bridged from the map node the pod left...";
  EXPECT_EQ(pe[1].dst, host_ids[1][2]) << "...to the one it localised against again";
  EXPECT_EQ(pe[1].timestamp, 30.0);
  EXPECT_EQ(pe[2].src, host_ids[1][2]);
  EXPECT_EQ(pe[2].dst, host_ids[1][3]);
}
