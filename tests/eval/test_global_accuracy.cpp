// The global accuracy measure (thesis §7.4.3) on a small map written to a real MapDb: a reference
// experience A and a second experience B beside it, joined by loop closures whose transforms carry a
// known error. Localising perfectly against B's nodes gives zero node-local error, while the global
// error, carried through the graph to A, equals the error injected into the closure. Also: the
// nearest reference node along the graph is the one used, and it agrees with core's GraphSearch; a
// part of the map that reaches no reference node is counted, not scored; the reference experience is
// selectable and an unknown one is refused.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "core/graph/graph_search.h"
#include "mapstore/map_db.h"
#include "tools/eval/global_accuracy.h"

using namespace dub4;
using namespace dub4::eval;
using mapstore::MapDb;

namespace {

constexpr int kChain = 10;    // nodes per experience, 1 m apart
constexpr double kGap = 3.0;  // B runs 3 m to the left of A

Eigen::Isometry3d translation(double x, double y) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(x, y, 0);
  return T;
}

Eigen::Isometry3d yaw(double rad) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return T;
}

struct World {
  std::string path;
  MapDb db;
  std::int64_t exp_a = 0, exp_b = 0, exp_c = 0;
  std::vector<std::int64_t> a, b, c;         // node ids
  mapstore::GraphArrays graph;
  std::vector<Eigen::Isometry3d> gt;          // per graph node
  std::uint32_t index(std::int64_t id) const {
    return std::uint32_t(std::lower_bound(graph.node_ids.begin(), graph.node_ids.end(), id) - graph.node_ids.begin());
  }
};

std::vector<std::int64_t> chain(MapDb& db, const std::string& uuid, int n, std::int64_t& exp) {
  EXPECT_TRUE(db.begin_experience(uuid, "test", "test", exp).ok);
  std::vector<std::int64_t> ids;
  for (int i = 0; i < n; ++i) {
    std::int64_t id = 0;
    EXPECT_TRUE(db.add_node(exp, i, i * 0.1, id).ok);
    if (!ids.empty()) {
      EXPECT_TRUE(db.add_edge(ids.back(), id, EdgeKind::Odometry, translation(1, 0), Eigen::Matrix<double, 6, 6>::Identity()).ok);
    }
    ids.push_back(id);
  }
  return ids;
}

// A: nodes at (i, 0); B: nodes at (i, 3), with exact odometry. B's first node is closed to A's first
// with T_a0_b0 = `closure_a0_b0` (the truth is a 3 m offset); if `closure_at_end`, B's last node is
// also closed, exactly, to A's last. C: three nodes at (100 + i, 50) that nothing joins to A or B.
void make_world(World& w, const Eigen::Isometry3d& closure_a0_b0, bool closure_at_end) {
  w.path = (std::filesystem::temp_directory_path() / ("dub4_global_accuracy_" + std::to_string(::getpid()) + ".db")).string();
  for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(w.path + suffix);
  ASSERT_TRUE(w.db.open(w.path, true).ok);
  w.a = chain(w.db, "a", kChain, w.exp_a);
  ASSERT_TRUE(w.db.commit_experience().ok);
  w.b = chain(w.db, "b", kChain, w.exp_b);
  const Eigen::Matrix<double, 6, 6> cov = Eigen::Matrix<double, 6, 6>::Identity() * 1e-4;
  ASSERT_TRUE(w.db.add_edge(w.b.front(), w.a.front(), EdgeKind::LoopClosure, closure_a0_b0.inverse(), cov).ok);
  if (closure_at_end) {
    ASSERT_TRUE(w.db.add_edge(w.b.back(), w.a.back(), EdgeKind::LoopClosure, translation(0, -kGap), cov).ok);
  }
  ASSERT_TRUE(w.db.commit_experience().ok);
  w.c = chain(w.db, "c", 3, w.exp_c);
  ASSERT_TRUE(w.db.commit_experience().ok);
  ASSERT_TRUE(w.db.load_graph(w.graph).ok);
  w.gt.assign(w.graph.node_ids.size(), Eigen::Isometry3d::Identity());
  for (int i = 0; i < kChain; ++i) {
    w.gt[w.index(w.a[std::size_t(i)])] = translation(i, 0);
    w.gt[w.index(w.b[std::size_t(i)])] = translation(i, kGap);
  }
  for (int i = 0; i < 3; ++i) w.gt[w.index(w.c[std::size_t(i)])] = translation(100 + i, 50);
}

struct WorldGuard {
  World w;
  ~WorldGuard() {
    for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(w.path + suffix);
  }
};

}  // namespace

TEST(PoseError, IsInTheTrueVehicleFrame) {
  // The vehicle faces +y in the world; an estimate 1 m further along +y is 1 m ahead of it
  // (longitudinal), one 1 m along -x is 1 m to its left (lateral).
  const Eigen::Isometry3d truth = translation(5, 7) * yaw(M_PI / 2);
  PoseError e = pose_error(truth, translation(5, 8) * yaw(M_PI / 2));
  EXPECT_NEAR(e.longitudinal_m, 1, 1e-12);
  EXPECT_NEAR(e.lateral_m, 0, 1e-12);
  e = pose_error(truth, translation(4, 7) * yaw(M_PI / 2 + 0.01));
  EXPECT_NEAR(e.longitudinal_m, 0, 1e-12);
  EXPECT_NEAR(e.lateral_m, 1, 1e-12);
  EXPECT_NEAR(e.heading_deg, 0.01 * 180 / M_PI, 1e-9);
}

// The thesis's point: node-local scoring hides a loop closure's error, the global measure shows it.
TEST(GlobalAccuracy, LoopClosureErrorIsInvisibleLocallyAndEqualsTheDriftGlobally) {
  WorldGuard g;
  World& w = g.w;
  const double d_lon = 0.1, d_lat = 0.25;  // the closure puts B 0.1 m too far ahead and 0.25 m too far left
  make_world(w, translation(0, kGap) * translation(d_lon, d_lat), false);
  GlobalReference ref;
  ASSERT_TRUE(GlobalReference::build(w.db, w.graph.view(), w.gt, 0, ref).ok);
  EXPECT_EQ(ref.experience(), w.exp_a);  // default: the map's first experience
  EXPECT_EQ(ref.unreachable_nodes(), 3u);  // C

  // A traverse along B, localised perfectly 0.4 m ahead of and 0.1 m right of each node.
  const Eigen::Isometry3d T_node_robot = translation(0.4, -0.1);
  AccuracyScorer score(ref);
  for (int i = 0; i < kChain; ++i) {
    const std::uint32_t n = w.index(w.b[std::size_t(i)]);
    EXPECT_EQ(ref.reference_node(n), w.index(w.a.front()));
    EXPECT_NEAR(ref.graph_distance_m(n), i + std::hypot(kGap + d_lat, d_lon), 1e-5);
    score.frame(w.gt[n] * T_node_robot, w.gt[n], n, T_node_robot);
  }
  TraverseResult t;
  t.frames = kChain;
  score.finish(t);
  EXPECT_NEAR(t.rms_longitudinal_m, 0, 1e-12);
  EXPECT_NEAR(t.rms_lateral_m, 0, 1e-12);
  EXPECT_NEAR(t.rms_heading_deg, 0, 1e-12);
  EXPECT_NEAR(t.rms_longitudinal_global_m, d_lon, 1e-5);
  EXPECT_NEAR(t.rms_lateral_global_m, d_lat, 1e-5);
  EXPECT_NEAR(t.rms_heading_global_deg, 0, 1e-4);
  EXPECT_EQ(t.frames_without_reference, 0);
  EXPECT_EQ(t.reference_experience, w.exp_a);

  // On the reference experience itself the two measures agree.
  AccuracyScorer on_a(ref);
  for (int i = 0; i < kChain; ++i) {
    const std::uint32_t n = w.index(w.a[std::size_t(i)]);
    const Eigen::Isometry3d estimate = translation(0.3, 0.05 * i) * yaw(0.002 * i);  // some localisation error
    on_a.frame(w.gt[n] * T_node_robot, w.gt[n], n, T_node_robot * estimate);
  }
  EXPECT_GT(on_a.node_local().rms_lateral_m(), 0.1);
  EXPECT_NEAR(on_a.global().rms_lateral_m(), on_a.node_local().rms_lateral_m(), 1e-6);
  EXPECT_NEAR(on_a.global().rms_longitudinal_m(), on_a.node_local().rms_longitudinal_m(), 1e-6);
  EXPECT_NEAR(on_a.global().rms_heading_deg(), on_a.node_local().rms_heading_deg(), 1e-4);
}

// A heading error in the closure is drift: the lateral error grows with the distance along the chain.
TEST(GlobalAccuracy, AClosureHeadingErrorGrowsAlongTheChain) {
  WorldGuard g;
  World& w = g.w;
  const double theta = 0.5 * M_PI / 180;
  make_world(w, translation(0, kGap) * yaw(theta), false);
  GlobalReference ref;
  ASSERT_TRUE(GlobalReference::build(w.db, w.graph.view(), w.gt, 0, ref).ok);
  for (int i = 0; i < kChain; ++i) {
    const std::uint32_t n = w.index(w.b[std::size_t(i)]);
    Eigen::Isometry3d T_world_robot;
    ASSERT_TRUE(ref.world_pose(n, Eigen::Isometry3d::Identity(), T_world_robot));
    const PoseError e = pose_error(w.gt[n], T_world_robot);
    EXPECT_NEAR(e.lateral_m, i * std::sin(theta), 1e-5) << "node " << i;
    EXPECT_NEAR(e.longitudinal_m, i * (std::cos(theta) - 1), 1e-5) << "node " << i;
    EXPECT_NEAR(e.heading_deg, 0.5, 1e-4) << "node " << i;
  }
}

// With a second, exact closure at B's far end, B's far half is nearer (along the graph) to A's last
// node than to A's first: it takes its reference there and shows no error. The chain is the one
// core's GraphSearch finds between the two nodes.
TEST(GlobalAccuracy, UsesTheNearestReferenceNodeAlongTheGraph) {
  WorldGuard g;
  World& w = g.w;
  make_world(w, translation(0, kGap + 0.25), true);
  GlobalReference ref;
  ASSERT_TRUE(GlobalReference::build(w.db, w.graph.view(), w.gt, 0, ref).ok);
  GraphSearch search(64);
  for (int i = 0; i < kChain; ++i) {
    const std::uint32_t n = w.index(w.b[std::size_t(i)]);
    const bool near_start = i < kChain / 2;  // 4 + 3.25 < 5 + 3, but 5 + 3.25 > 4 + 3
    const std::uint32_t r = ref.reference_node(n);
    EXPECT_EQ(r, w.index(near_start ? w.a.front() : w.a.back())) << "node " << i;
    Eigen::Isometry3d T_world_robot, T_r_n;
    ASSERT_TRUE(ref.world_pose(n, Eigen::Isometry3d::Identity(), T_world_robot));
    EXPECT_NEAR(pose_error(w.gt[n], T_world_robot).lateral_m, near_start ? 0.25 : 0.0, 1e-5) << "node " << i;
    ASSERT_TRUE(search.relative_pose(w.graph.view(), r, n, T_r_n));
    EXPECT_TRUE((w.gt[r] * T_r_n).isApprox(T_world_robot, 1e-9)) << "node " << i;
  }
}

TEST(GlobalAccuracy, FramesThatReachNoReferenceAreCountedNotScored) {
  WorldGuard g;
  World& w = g.w;
  make_world(w, translation(0, kGap + 0.25), false);
  GlobalReference ref;
  ASSERT_TRUE(GlobalReference::build(w.db, w.graph.view(), w.gt, 0, ref).ok);
  AccuracyScorer score(ref);
  const std::uint32_t b0 = w.index(w.b.front());
  score.frame(w.gt[b0], w.gt[b0], b0, Eigen::Isometry3d::Identity());
  for (std::int64_t id : w.c) {
    const std::uint32_t n = w.index(id);
    EXPECT_EQ(ref.reference_node(n), GlobalReference::kNone);
    EXPECT_TRUE(std::isinf(ref.graph_distance_m(n)));
    Eigen::Isometry3d untouched = translation(1, 2);
    EXPECT_FALSE(ref.world_pose(n, Eigen::Isometry3d::Identity(), untouched));
    EXPECT_TRUE(untouched.isApprox(translation(1, 2)));
    score.frame(w.gt[n] * translation(0, 1), w.gt[n], n, Eigen::Isometry3d::Identity());  // 1 m lateral, locally
  }
  Eigen::Isometry3d outside;
  EXPECT_FALSE(ref.world_pose(9999, Eigen::Isometry3d::Identity(), outside));  // not a node of the map
  TraverseResult t;
  score.finish(t);
  EXPECT_EQ(t.frames_without_reference, 3);
  EXPECT_EQ(score.global().frames, 1);
  EXPECT_EQ(score.node_local().frames, 4);
  EXPECT_NEAR(t.rms_lateral_global_m, 0.25, 1e-5);  // the one scored frame
  EXPECT_NEAR(t.rms_lateral_m, std::sqrt(3.0 / 4), 1e-12);

  AccuracyScorer none(ref);  // nothing reachable: no global figure, not a zero
  none.frame(w.gt[w.index(w.c[0])], w.gt[w.index(w.c[0])], w.index(w.c[0]), Eigen::Isometry3d::Identity());
  TraverseResult u;
  none.finish(u);
  EXPECT_TRUE(std::isnan(u.rms_lateral_global_m));
  EXPECT_EQ(u.frames_without_reference, 1);
}

TEST(GlobalAccuracy, TheReferenceExperienceIsSelectable) {
  WorldGuard g;
  World& w = g.w;
  make_world(w, translation(0, kGap) * translation(0.1, 0.25), false);
  GlobalReference ref;
  ASSERT_TRUE(GlobalReference::build(w.db, w.graph.view(), w.gt, w.exp_b, ref).ok);
  EXPECT_EQ(ref.experience(), w.exp_b);
  AccuracyScorer on_a(ref), on_b(ref);
  for (int i = 0; i < kChain; ++i) {
    const std::uint32_t na = w.index(w.a[std::size_t(i)]), nb = w.index(w.b[std::size_t(i)]);
    on_a.frame(w.gt[na], w.gt[na], na, Eigen::Isometry3d::Identity());
    on_b.frame(w.gt[nb], w.gt[nb], nb, Eigen::Isometry3d::Identity());
  }
  EXPECT_NEAR(on_b.global().rms_lateral_m(), 0, 1e-9);  // B is now the world frame
  EXPECT_NEAR(on_a.global().rms_lateral_m(), 0.25, 1e-5);
  EXPECT_NEAR(on_a.global().rms_longitudinal_m(), 0.1, 1e-5);
}

TEST(GlobalAccuracy, RefusesAnUnknownReferenceAndAMismatchedMap) {
  WorldGuard g;
  World& w = g.w;
  make_world(w, translation(0, kGap), false);
  GlobalReference ref;
  mapstore::Result r = GlobalReference::build(w.db, w.graph.view(), w.gt, 99, ref);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("experience 99"), std::string::npos) << r.message;
  std::vector<Eigen::Isometry3d> short_gt(w.gt.begin(), w.gt.end() - 1);
  r = GlobalReference::build(w.db, w.graph.view(), short_gt, 0, ref);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("not the same map"), std::string::npos) << r.message;
  std::vector<Eigen::Isometry3d> bad_gt = w.gt;
  bad_gt[w.index(w.a[3])].translation().x() = NAN;
  r = GlobalReference::build(w.db, w.graph.view(), bad_gt, 0, ref);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("not finite"), std::string::npos) << r.message;
  mapstore::GraphArrays broken = w.graph;
  broken.edges[0].to = 1000;
  r = GlobalReference::build(w.db, broken.view(), w.gt, 0, ref);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("outside the graph"), std::string::npos) << r.message;
}
