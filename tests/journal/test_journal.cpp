// The pod journal end to end: experiences and path edges written through PodJournal from a frame
// thread arrive in the host map, every node, landmark, odometry edge, anchor/resume link and path
// edge under the right host ids; a reopened journal keeps its identity and refuses another one's.
#include <gtest/gtest.h>

#include <thread>
#include <tuple>
#include <utility>

#include "tests/journal/journal_fixtures.h"

using namespace dub4;
using namespace dub4::journal_test;
using journal::NodeRef;
using journal::PodJournal;

namespace {

struct PlannedNode {
  double time;
  Eigen::Isometry3d T;
  Eigen::Matrix<double, 6, 6> C;
  std::vector<MapLandmark> lms;
};
struct PlannedExperience {
  NodeRef anchor;
  Eigen::Isometry3d T_anchor_first;
  const char* condition;
  std::vector<PlannedNode> nodes;
  bool resumed;
  NodeRef resume;
  Eigen::Isometry3d T_last_resume;
  Eigen::Matrix<double, 6, 6> C_anchor_first = covariance(3e-3), C_last_resume = covariance(4e-4);
};

std::vector<PlannedExperience> plan() {
  std::vector<PlannedExperience> p(2);
  p[0] = {{0, 2}, pose(0.8, 0.3, 0.1), "night", {}, true, {1, 4}, pose(0.6, -0.2, -0.05)};
  for (int k = 0; k < 4; ++k)
    p[0].nodes.push_back({10.0 + k, pose(1.0 + 0.1 * k, 0.02 * k, 0.03 * k), covariance(0.01 * (k + 1)), landmarks(30 + k, k)});
  p[0].C_anchor_first(2, 5) = p[0].C_anchor_first(5, 2) = 1e-4;  // the pod's covariances, exactly
  p[1] = {{1, 0}, pose(-0.4, 0.1, 0.2), "rain", {}, false, {}, Eigen::Isometry3d::Identity()};
  p[1].C_anchor_first = covariance(7e-3);
  for (int k = 0; k < 3; ++k)
    p[1].nodes.push_back({50.0 + k, pose(0.9, -0.01 * k, -0.02 * k), covariance(0.02 * (k + 1)), landmarks(12 + 3 * k, 100 + k)});
  return p;
}

// The frame loop: the two planned experiences, an abandoned one between them, and a path.
void drive(PodJournal& j, const std::vector<PlannedExperience>& plan, std::vector<std::pair<NodeRef, NodeRef>>& path) {
  const auto record = [&](const PlannedExperience& x) {
    ASSERT_TRUE(j.begin_experience(x.anchor, x.T_anchor_first, x.C_anchor_first, x.nodes[0].time, x.condition));
    for (const PlannedNode& n : x.nodes) ASSERT_TRUE(j.add_node(n.time, n.T, n.C, n.lms.data(), std::uint32_t(n.lms.size())));
    ASSERT_TRUE(j.end_experience(x.resumed, x.resume, x.T_last_resume, x.C_last_resume));
  };
  record(plan[0]);
  const auto junk = landmarks(8, 999);
  ASSERT_TRUE(j.begin_experience({0, 1}, pose(0, 0, 0), kLinkCov, 30.0, "too short"));
  ASSERT_TRUE(j.add_node(30.0, pose(0, 0, 0), covariance(1), junk.data(), 8));
  j.abandon_experience();
  EXPECT_FALSE(j.end_experience(true, {0, 0}, pose(0, 0, 0), kLinkCov)) << "nothing is open after an abandon";
  record(plan[1]);
  for (std::uint32_t s = 0; s + 1 < 6; ++s) path.push_back({{0, s}, {0, s + 1}});
  for (std::uint32_t s = 0; s + 1 < 6; ++s) path.push_back({{1, s}, {1, s + 1}});
  path.push_back({{1, 5}, {0, 0}});
  for (std::size_t i = 0; i < path.size(); ++i) ASSERT_TRUE(j.add_path_edge(path[i].first, path[i].second, 200.0 + double(i)));
}

}  // namespace

TEST(PodJournal, ExperiencesAndPathEdgesMergeIntoTheHostMapUnderTheirHostIds) {
  const std::string host_path = scratch("host"), journal_path = scratch("journal");
  const auto host_ids = make_host(host_path);
  ASSERT_EQ(host_ids.size(), 2u);
  const auto planned = plan();
  std::vector<std::pair<NodeRef, NodeRef>> path;
  std::string uuid;
  {
    PodJournal j({});
    const hal::Status s = j.open(journal_path, 2, kCalib, "pod-7");
    ASSERT_TRUE(s.ok) << s.message;
    uuid = j.uuid();
    std::thread frame_loop([&] { drive(j, planned, path); });
    frame_loop.join();
    ASSERT_TRUE(j.flush());
    const auto c = j.counters();
    EXPECT_EQ(c.experiences_written, 2u);
    EXPECT_EQ(c.path_edges_written, path.size());
    EXPECT_EQ(c.experiences_dropped + c.nodes_dropped + c.path_edges_dropped + c.write_errors, 0u);
    EXPECT_TRUE(j.healthy());
  }
  EXPECT_FALSE(std::filesystem::exists(journal_path + "-wal")) << "closing checkpoints the WAL into the journal";

  mapstore::MapDb host;
  ASSERT_TRUE(host.open(host_path, false).ok);
  const mapstore::MergeReport rep = mapstore::merge_journal(host, journal_path);
  ASSERT_TRUE(rep.ok()) << rep.message;
  EXPECT_EQ(rep.uuid, uuid);
  EXPECT_EQ(rep.pod_id, "pod-7");
  EXPECT_EQ(rep.experiences, 2);
  EXPECT_EQ(rep.nodes, 7);
  EXPECT_EQ(rep.loop_closures, 3);
  EXPECT_EQ(rep.path_edges, int(path.size()));
  EXPECT_EQ(rep.already_present, 0);

  std::vector<mapstore::ExperienceInfo> exps;
  std::vector<mapstore::NodeInfo> nodes;
  ASSERT_TRUE(host.experiences(exps).ok);
  ASSERT_TRUE(host.nodes(nodes).ok);
  ASSERT_EQ(exps.size(), 4u);
  const auto edges = host_edges(host_path);
  for (std::size_t x = 0; x < planned.size(); ++x) {
    const PlannedExperience& p = planned[x];
    const mapstore::ExperienceInfo& e = exps[2 + x];
    EXPECT_EQ(e.conditions, p.condition);
    EXPECT_EQ(e.uuid.rfind(uuid + "/", 0), 0u) << e.uuid;
    std::vector<std::int64_t> ids;
    for (const auto& n : nodes)
      if (n.experience == e.id) {
        EXPECT_EQ(n.sequence, int(ids.size()));
        EXPECT_EQ(n.timestamp, p.nodes[ids.size()].time);
        ids.push_back(n.id);
      }
    ASSERT_EQ(ids.size(), p.nodes.size());
    for (std::size_t k = 0; k < ids.size(); ++k) {
      std::vector<mapstore::StoredLandmark> lms;
      ASSERT_TRUE(host.landmarks(ids[k], lms).ok);
      ASSERT_EQ(lms.size(), p.nodes[k].lms.size());
      for (std::size_t i = 0; i < lms.size(); ++i) EXPECT_TRUE(same(lms[i], p.nodes[k].lms[i])) << "node " << k << " landmark " << i;
      if (k == 0) continue;
      const EdgeRow* odo = find_edge(edges, ids[k - 1], ids[k]);
      ASSERT_NE(odo, nullptr) << "odometry edge into node " << k;
      EXPECT_EQ(odo->kind, int(EdgeKind::Odometry));
      EXPECT_TRUE(stores(*odo, p.nodes[k].T));
      EXPECT_TRUE(stores(*odo, p.nodes[k].C));
    }
    const EdgeRow* anchor = find_edge(edges, host_ids[p.anchor.experience][p.anchor.sequence], ids.front());
    ASSERT_NE(anchor, nullptr) << "anchor link of experience " << x;
    EXPECT_EQ(anchor->kind, int(EdgeKind::LoopClosure));
    EXPECT_TRUE(stores(*anchor, p.T_anchor_first));
    EXPECT_TRUE(stores(*anchor, p.C_anchor_first)) << "the anchor link keeps the pod's covariance";
    const std::int64_t resume_id = host_ids[p.resume.experience][p.resume.sequence];
    const EdgeRow* resume = find_edge(edges, ids.back(), resume_id);
    if (p.resumed) {
      ASSERT_NE(resume, nullptr);
      EXPECT_EQ(resume->kind, int(EdgeKind::LoopClosure));
      EXPECT_TRUE(stores(*resume, p.T_last_resume));
      EXPECT_TRUE(stores(*resume, p.C_last_resume)) << "the resume link keeps the pod's covariance";
    }
    std::size_t from_last = 0;
    for (const EdgeRow& r : edges) from_last += r.src == ids.back();
    EXPECT_EQ(from_last, p.resumed ? 1u : 0u) << "a resume link only when the experience resumed";
  }
  EXPECT_EQ(edges.size(), 2u * 5 + (3 + 1 + 1) + (2 + 1)) << "host odometry, then each experience's edges and links";

  std::vector<mapstore::PathEdgeInfo> pe;
  ASSERT_TRUE(host.path_edges(pe).ok);
  ASSERT_EQ(pe.size(), path.size());
  for (std::size_t i = 0; i < pe.size(); ++i) {
    EXPECT_EQ(pe[i].path, rep.path);
    EXPECT_EQ(pe[i].src, host_ids[path[i].first.experience][path[i].first.sequence]) << i;
    EXPECT_EQ(pe[i].dst, host_ids[path[i].second.experience][path[i].second.sequence]) << i;
    EXPECT_EQ(pe[i].timestamp, 200.0 + double(i));
  }
  std::string merged;
  ASSERT_TRUE(host.get_meta(mapstore::merged_journal_key(uuid), merged).ok);
  EXPECT_NE(merged.find("pod-7"), std::string::npos) << merged;
  EXPECT_TRUE(host.verify().ok);
}

TEST(PodJournal, ReopensItsOwnJournalAndRefusesAnotherMapsOrCamerasOrPods) {
  const std::string path = scratch("reopen");
  const auto lms = landmarks(4, 1);
  std::string uuid;
  {
    PodJournal j({});
    ASSERT_TRUE(j.open(path, 5, kCalib, "pod-1").ok);
    uuid = j.uuid();
    ASSERT_TRUE(j.begin_experience({0, 0}, pose(0, 0, 0), kLinkCov, 1.0, "sun"));
    ASSERT_TRUE(j.add_node(1.0, pose(0, 0, 0), covariance(1), lms.data(), 4));
    ASSERT_TRUE(j.end_experience(false, {}, pose(0, 0, 0), kLinkCov));
  }
  PodJournal j({});
  const hal::Status again = j.open(path, 5, kCalib, "pod-1");
  ASSERT_TRUE(again.ok) << again.message;
  EXPECT_EQ(j.uuid(), uuid) << "a pod restarted mid-drive appends to the same journal";
  EXPECT_FALSE(j.open(path, 5, kCalib, "pod-1").ok) << "already open";
  j.close();
  for (const auto& [revision, calib, pod] : {std::tuple{6ull, kCalib, "pod-1"}, std::tuple{5ull, kOtherCalib, "pod-1"},
                                             std::tuple{5ull, kCalib, "pod-2"}}) {
    PodJournal other({});
    const hal::Status s = other.open(path, revision, calib, pod);
    EXPECT_FALSE(s.ok);
    EXPECT_NE(std::string(s.message).find("merge it and start a new one"), std::string::npos) << s.message;
  }
  PodJournal foreign({});
  const std::string host_path = scratch("reopen_host");
  make_host(host_path);
  const hal::Status s = foreign.open(host_path, 5, kCalib, "pod-1");
  EXPECT_FALSE(s.ok) << "a host map is not a journal";
  EXPECT_NE(std::string(s.message).find("not a dub4 journal"), std::string::npos) << s.message;
}

namespace {

// One experience recorded with path edges through its nodes, named as last_node() names them:
// map_from -> its nodes -> map_to. Returns its journal nodes.
std::vector<NodeRef> stretch(PodJournal& j, NodeRef map_from, NodeRef map_to, int nodes, double t0) {
  const auto lms = landmarks(6, int(t0));
  std::vector<NodeRef> kept;
  EXPECT_TRUE(j.begin_experience({0, 1}, pose(0.5, 0, 0), kLinkCov, t0, "dusk"));
  NodeRef n;
  EXPECT_FALSE(j.last_node(n)) << "no node kept yet";
  for (int k = 0; k < nodes; ++k) {
    EXPECT_TRUE(j.add_node(t0 + k, pose(1, 0, 0), covariance(0.01), lms.data(), 6));
    EXPECT_TRUE(j.last_node(n));
    kept.push_back(n);
  }
  EXPECT_TRUE(j.end_experience(true, map_to, pose(0.2, 0, 0), kLinkCov));
  EXPECT_FALSE(j.last_node(n)) << "nothing open after the end";
  NodeRef at = map_from;
  for (const NodeRef& k : kept) EXPECT_TRUE(j.add_path_edge(std::exchange(at, k), k, t0 + double(&k - kept.data())));
  EXPECT_TRUE(j.add_path_edge(at, map_to, t0 + nodes));
  return kept;
}

// Host node ids of the experience with this uuid, by sequence.
std::vector<std::int64_t> host_nodes_of(mapstore::MapDb& db, const std::string& uuid) {
  std::vector<mapstore::ExperienceInfo> exps;
  std::vector<mapstore::NodeInfo> nodes;
  db.experiences(exps);
  db.nodes(nodes);
  std::vector<std::int64_t> ids;
  for (const auto& e : exps)
    if (e.uuid == uuid)
      for (const auto& n : nodes)
        if (n.experience == e.id) ids.push_back(n.id);
  return ids;
}

}  // namespace

// Path memory through new experience (§5.3): path edges naming the journal's own nodes become host
// path edges through the host nodes the merge made of them, in order. Across a reopen (pod restart)
// experience ids go on past every id the file uses, also one only a path edge still names (its
// experience lost), so an old edge never lands on a new experience's node.
TEST(PodJournal, PathEdgesThroughNewNodesNameTheHostNodesTheMergeMade) {
  const std::string host_path = scratch("jpath_host"), journal_path = scratch("jpath");
  const auto host = make_host(host_path);
  std::vector<NodeRef> first, lost, second;
  std::string uuid;
  {
    PodJournal j({});
    ASSERT_TRUE(j.open(journal_path, 2, kCalib, "pod-p").ok);
    uuid = j.uuid();
    ASSERT_TRUE(j.add_path_edge({0, 0}, {0, 1}, 0.5));
    first = stretch(j, {0, 1}, {1, 3}, 3, 10.0);
    lost = stretch(j, {1, 3}, {1, 4}, 2, 20.0);
    ASSERT_TRUE(j.flush());
  }
  ASSERT_EQ(first.size(), 3u);
  ASSERT_EQ(lost.size(), 2u);
  EXPECT_EQ(first[0].kind, journal::NodeKind::Journal);
  EXPECT_EQ(first[2].sequence, 2u);
  EXPECT_NE(first[0].experience, lost[0].experience);
  {  // as if the second experience's write had been lost: its path edges stay
    sqlite3* db = nullptr;
    sqlite3_open(journal_path.c_str(), &db);
    ASSERT_EQ(sqlite3_exec(db, ("PRAGMA foreign_keys = ON; DELETE FROM experiences WHERE id = " +
                                std::to_string(lost[0].experience)).c_str(), nullptr, nullptr, nullptr),
              SQLITE_OK);
    sqlite3_close(db);
  }
  {
    PodJournal j({});
    ASSERT_TRUE(j.open(journal_path, 2, kCalib, "pod-p").ok);
    second = stretch(j, {1, 4}, {1, 5}, 2, 30.0);
    ASSERT_EQ(second.size(), 2u);
    EXPECT_GT(second[0].experience, lost[0].experience) << "an id a path edge names is never handed out again";
  }
  mapstore::MapDb db;
  ASSERT_TRUE(db.open(host_path, false).ok);
  const auto rep = mapstore::merge_journal(db, journal_path);
  ASSERT_TRUE(rep.ok()) << rep.message;
  EXPECT_EQ(rep.experiences, 2);
  EXPECT_EQ(rep.path_edges_skipped, 3) << "into, within and out of the lost experience";
  EXPECT_EQ(rep.path_bridges, 1);
  const auto a = host_nodes_of(db, uuid + "/" + std::to_string(first[0].experience));
  const auto b = host_nodes_of(db, uuid + "/" + std::to_string(second[0].experience));
  ASSERT_EQ(a.size(), 3u);
  ASSERT_EQ(b.size(), 2u);
  const std::vector<std::pair<std::int64_t, std::int64_t>> expected = {
      {host[0][0], host[0][1]}, {host[0][1], a[0]}, {a[0], a[1]}, {a[1], a[2]}, {a[2], host[1][3]},
      {host[1][3], host[1][4]},  // the bridge over the lost experience
      {host[1][4], b[0]},       {b[0], b[1]},     {b[1], host[1][5]}};
  const std::vector<double> times = {0.5, 10, 11, 12, 13, 22, 30, 31, 32};
  std::vector<mapstore::PathEdgeInfo> pe;
  ASSERT_TRUE(db.path_edges(pe).ok);
  ASSERT_EQ(pe.size(), expected.size());
  EXPECT_EQ(rep.path_edges, int(expected.size()));
  for (std::size_t i = 0; i < pe.size(); ++i) {
    EXPECT_EQ(pe[i].path, rep.path);
    EXPECT_EQ(pe[i].src, expected[i].first) << i;
    EXPECT_EQ(pe[i].dst, expected[i].second) << i;
    EXPECT_EQ(pe[i].timestamp, times[i]) << i;
  }
  EXPECT_TRUE(db.verify().ok);
}
