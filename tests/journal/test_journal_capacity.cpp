// Capacity: with the writer paused, the frame path runs out of experience slots, nodes, landmarks and
// path-edge room; each refusal returns false and is counted, never blocks. A dropped node's motion is
// folded into the next kept edge (and into the resume link), so the merged geometry stays exact.
#include <gtest/gtest.h>

#include "tests/journal/journal_fixtures.h"

using namespace dub4;
using namespace dub4::journal_test;

TEST(PodJournalCapacity, ExhaustedCapacityReturnsFalseAndCountsTheDrop) {
  journal::JournalCapacity cap;
  cap.max_pending_experiences = 1;  // two slots: one queued, one recording
  cap.max_nodes_per_experience = 3;
  cap.max_landmarks_per_node = 10;
  cap.max_landmarks_per_experience = 25;
  cap.max_path_edges = 4;
  const std::string path = scratch("capacity"), host = scratch("capacity_host");
  const auto host_ids = make_host(host);
  journal::PodJournal j(cap);
  ASSERT_TRUE(j.open(path, 2, kCalib, "pod-c").ok);
  j.set_writer_paused(true);
  const auto ten = landmarks(10, 1), eleven = landmarks(11, 2);
  const Eigen::Isometry3d T1 = pose(1.0, 0.1, 0.05), T2 = pose(0.9, -0.1, 0.02), T3 = pose(1.1, 0, -0.03);
  const Eigen::Isometry3d T_resume = pose(0.4, 0.05, 0.01);

  // A: a landmark-heavy middle node is dropped (per node), the fourth node too (nodes full).
  ASSERT_TRUE(j.begin_experience({0, 0}, pose(0.2, 0, 0), kLinkCov, 1.0, "a"));
  EXPECT_TRUE(j.add_node(1.0, pose(9, 9, 9), covariance(9), ten.data(), 5));
  EXPECT_FALSE(j.add_node(1.1, T1, covariance(0.01), eleven.data(), 11));
  EXPECT_TRUE(j.add_node(1.2, T2, covariance(0.02), ten.data(), 10));
  EXPECT_TRUE(j.add_node(1.3, T2, covariance(0.02), ten.data(), 10));
  EXPECT_FALSE(j.add_node(1.4, T3, covariance(0.03), ten.data(), 5));
  EXPECT_EQ(j.counters().nodes_dropped, 2u);
  journal::NodeRef last;
  ASSERT_TRUE(j.last_node(last));
  EXPECT_EQ(last, journal::journal_node(last.experience, 2)) << "dropped nodes take no sequence: path edges never name them";
  ASSERT_TRUE(j.end_experience(true, {1, 3}, T_resume, kLinkCov));

  // B: the landmark arena (25) runs out at the third node.
  ASSERT_TRUE(j.begin_experience({0, 1}, pose(0.2, 0, 0), kLinkCov, 2.0, "b"));
  EXPECT_TRUE(j.add_node(2.0, T1, covariance(0.01), ten.data(), 10));
  EXPECT_TRUE(j.add_node(2.1, T1, covariance(0.01), ten.data(), 10));
  EXPECT_FALSE(j.add_node(2.2, T1, covariance(0.01), ten.data(), 10));
  EXPECT_EQ(j.counters().nodes_dropped, 3u);
  ASSERT_TRUE(j.end_experience(false, {}, T_resume, kLinkCov));

  // C: both slots wait for the paused writer.
  EXPECT_FALSE(j.begin_experience({0, 2}, pose(0, 0, 0), kLinkCov, 3.0, "c"));
  EXPECT_FALSE(j.add_node(3.0, T1, covariance(0.01), ten.data(), 1)) << "a dropped experience takes no nodes";
  EXPECT_FALSE(j.last_node(last)) << "nor names any";
  EXPECT_FALSE(j.end_experience(false, {}, T_resume, kLinkCov));
  auto c = j.counters();
  EXPECT_EQ(c.experiences_dropped, 1u);
  EXPECT_EQ(c.nodes_dropped, 3u) << "nodes of a dropped experience are not counted again";

  for (std::uint32_t s = 0; s < 4; ++s) EXPECT_TRUE(j.add_path_edge({0, s}, {0, s + 1}, 4.0 + s));
  EXPECT_FALSE(j.add_path_edge({0, 4}, {0, 5}, 9.0));
  EXPECT_EQ(j.counters().path_edges_dropped, 1u);

  j.set_writer_paused(false);
  ASSERT_TRUE(j.flush());
  c = j.counters();
  EXPECT_EQ(c.experiences_written, 2u);
  EXPECT_EQ(c.path_edges_written, 4u);
  EXPECT_TRUE(j.begin_experience({0, 2}, pose(0, 0, 0), kLinkCov, 3.0, "c")) << "slots return once written";
  j.abandon_experience();
  j.close();

  mapstore::MapDb db;
  ASSERT_TRUE(db.open(host, false).ok);
  const auto rep = mapstore::merge_journal(db, path);
  ASSERT_TRUE(rep.ok()) << rep.message;
  EXPECT_EQ(rep.nodes, 3 + 2);
  std::vector<mapstore::NodeInfo> nodes;
  db.nodes(nodes);
  std::vector<std::int64_t> a;  // experience A's host nodes
  for (const auto& n : nodes)
    if (n.id > host_ids[1].back() && a.size() < 3) a.push_back(n.id);
  ASSERT_EQ(a.size(), 3u);
  const auto edges = host_edges(host);
  const EdgeRow* folded = find_edge(edges, a[0], a[1]);
  ASSERT_NE(folded, nullptr);
  EXPECT_TRUE(stores(*folded, Eigen::Isometry3d(T1 * T2), 1e-12)) << "dropped node's motion folded in";
  EXPECT_TRUE(stores(*folded, Eigen::Matrix<double, 6, 6>(covariance(0.01) + covariance(0.02)), 1e-15));
  const EdgeRow* resume = find_edge(edges, a[2], host_ids[1][3]);
  ASSERT_NE(resume, nullptr);
  EXPECT_TRUE(stores(*resume, Eigen::Isometry3d(T3 * T_resume), 1e-12)) << "resume seen from the last kept node";
  EXPECT_TRUE(stores(*resume, Eigen::Matrix<double, 6, 6>(covariance(0.03) + kLinkCov), 1e-15))
      << "the dropped last node's odometry covariance joins the resume link's";
}
