// The localiser over a synthetic landmark world: it tracks with centimetre poses relative to the node
// it reports, coasts on VO when blind and recovers, gives the same answer whatever order the attempts
// run in (and so whatever the thread timing), and allocates nothing per frame.
#include <gtest/gtest.h>

#include <algorithm>

#include "alloc_counter.h"
#include "firmware/runtime/localisation_runner.h"
#include "localiser_world.h"

using namespace dub4;

namespace {

using test::motion;
using test::robot_at;
using test::world_error_m;

const Eigen::Matrix<double, 6, 6> kMotionCov = Eigen::Matrix<double, 6, 6>::Identity() * 1e-6;
const runtime::FrameClock kClock = runtime::FrameClock::virtual_clock(16, 2);


LocaliserConfig small_config(RankingPolicy policy) {
  LocaliserConfig c;
  c.max_nodes = 4096;
  c.max_candidates = 256;
  c.max_attempts = 4;
  c.max_workers = 2;
  c.max_path_edges = 4096;
  c.max_paths = 8;
  c.policy = policy;
  return c;
}


}  // namespace

TEST(Localiser, TracksWithCentimetrePosesAgainstTheMatchingExperience) {
  const test::LandmarkWorld w(2, 200, {0, 1});
  const test::WorldLandmarks source(w);
  Localiser loc(test::world_camera(), 640, 480, small_config(RankingPolicy::Distance));
  loc.set_map(w.graph.view(), &source);
  loc.seed(0, Eigen::Isometry3d::Identity());
  runtime::LocalisationRunner runner(loc, runtime::PoolConfig{2, 2});
  int localised = 0;
  for (int f = 0; f < 120; ++f) {
    const auto live = w.live(robot_at(w, f), 0, std::uint64_t(f));
    const auto fl = runner.process(motion(w, f), kMotionCov, live.data(), int(live.size()), std::uint64_t(f), runtime::Deadline::none(), kClock);
    if (!fl.out.localised) continue;
    ++localised;
    EXPECT_LT(world_error_m(w, fl.out, f), 0.02) << "frame " << f;
    EXPECT_LT(fl.out.node, w.graph.nodes_per_experience) << "matched the other condition's experience";
  }
  EXPECT_GE(localised, 118);
}

TEST(Localiser, CoastsOnVoWhenBlindAndRecovers) {
  const test::LandmarkWorld w(1, 200, {0});
  const test::WorldLandmarks source(w);
  Localiser loc(test::world_camera(), 640, 480, small_config(RankingPolicy::Path));
  loc.set_map(w.graph.view(), &source);
  loc.seed(0, Eigen::Isometry3d::Identity());
  runtime::LocalisationRunner runner(loc, runtime::PoolConfig{2, 2});
  double longest = 0;
  bool recovered = false;
  for (int f = 0; f < 140; ++f) {
    const bool blind = f >= 40 && f < 80;  // 20 m in a scene that looks like nothing in the map
    const auto live = w.live(robot_at(w, f), blind ? 7 : 0, std::uint64_t(f));
    const auto fl = runner.process(motion(w, f), kMotionCov, live.data(), int(live.size()), std::uint64_t(f), runtime::Deadline::none(), kClock);
    if (blind) {
      EXPECT_FALSE(fl.out.localised) << f;
      EXPECT_EQ(fl.out.state, LocaliserState::Coasting);
      EXPECT_LT(world_error_m(w, fl.out, f), 0.05) << "VO coasting keeps the pose (perfect VO here)";
      longest = std::max(longest, fl.out.open_loop_m);
    }
    if (f >= 82) {
      EXPECT_TRUE(fl.out.localised) << f;
      recovered = recovered || fl.out.localised;
    }
  }
  EXPECT_NEAR(longest, 20.0, 0.6);
  EXPECT_TRUE(recovered);
}

TEST(Localiser, AttemptOrderDoesNotChangeTheResult) {
  const test::LandmarkWorld w(3, 150, {0, 0, 1});
  const test::WorldLandmarks source(w);
  Localiser a(test::world_camera(), 640, 480, small_config(RankingPolicy::Path));
  Localiser b(test::world_camera(), 640, 480, small_config(RankingPolicy::Path));
  for (Localiser* l : {&a, &b}) {
    l->set_map(w.graph.view(), &source);
    l->seed(0, Eigen::Isometry3d::Identity());
  }
  runtime::LocalisationRunner runner(a, runtime::PoolConfig{2, 1});
  for (int f = 0; f < 60; ++f) {
    const auto live = w.live(robot_at(w, f), 0, std::uint64_t(f));
    const auto fa = runner.process(motion(w, f), kMotionCov, live.data(), int(live.size()), std::uint64_t(f), runtime::Deadline::none(), kClock);
    // b: the same two attempts, sequentially and in reverse order, on swapped workers.
    const int n = std::min(b.begin_frame(motion(w, f), kMotionCov, live.data(), int(live.size()), std::uint64_t(f)), 2);
    for (int r = n - 1; r >= 0; --r) b.attempt(r, 1 - r);
    const LocaliserOutput ob = b.end_frame(n);
    ASSERT_EQ(fa.out.localised, ob.localised) << f;
    EXPECT_EQ(fa.out.node, ob.node) << f;
    EXPECT_EQ(fa.out.inliers, ob.inliers) << f;
    EXPECT_TRUE(fa.out.T_node_robot.matrix() == ob.T_node_robot.matrix()) << "frame " << f;
  }
}

TEST(Localiser, NoHeapPerFrame) {
  const test::LandmarkWorld w(2, 150, {0, 1});
  const test::WorldLandmarks source(w);
  Localiser loc(test::world_camera(), 640, 480, small_config(RankingPolicy::Path));
  loc.set_map(w.graph.view(), &source);
  loc.seed(0, Eigen::Isometry3d::Identity());
  loc.path_memory().begin_path();
  runtime::LocalisationRunner runner(loc, runtime::PoolConfig{2, 2});
  std::vector<std::vector<LiveFeature>> frames;
  for (int f = 0; f < 80; ++f) frames.push_back(w.live(robot_at(w, f), f % 20 < 15 ? 0 : 7, std::uint64_t(f)));
  for (int f = 0; f < 5; ++f)
    runner.process(motion(w, f), kMotionCov, frames[std::size_t(f)].data(), int(frames[std::size_t(f)].size()), std::uint64_t(f), runtime::Deadline::none(), kClock);
  int localised = 0;
  {
    test::AllocationScope scope;
    Eigen::internal::set_is_malloc_allowed(false);
    for (int f = 5; f < 80; ++f) {
      const auto& live = frames[std::size_t(f)];
      localised += runner.process(motion(w, f), kMotionCov, live.data(), int(live.size()), std::uint64_t(f), runtime::Deadline::none(), kClock).out.localised;
    }
    Eigen::internal::set_is_malloc_allowed(true);
    EXPECT_EQ(scope.count(), 0);
  }
  EXPECT_GT(localised, 40);
}

// While blind, the pose's covariance grows with every motion (the old one carried through the motion,
// the motion's added) and the open-loop distance keeps counting; a fix brings the covariance back to
// the match's.
TEST(Localiser, CovarianceGrowsWhileCoastingAndShrinksOnAFix) {
  const test::LandmarkWorld w(1, 200, {0});
  const test::WorldLandmarks source(w);
  Localiser loc(test::world_camera(), 640, 480, small_config(RankingPolicy::Path));
  loc.set_map(w.graph.view(), &source);
  loc.seed(0, Eigen::Isometry3d::Identity());
  runtime::LocalisationRunner runner(loc, runtime::PoolConfig{2, 2});
  double last_trace = -1, last_open = -1, fixed_trace = -1, blind_trace = -1;
  for (int f = 0; f < 60; ++f) {
    const bool blind = f >= 20 && f < 50;
    const auto live = w.live(robot_at(w, f), blind ? 7 : 0, std::uint64_t(f));
    const auto fl = runner.process(motion(w, f), kMotionCov, live.data(), int(live.size()), std::uint64_t(f),
                                   runtime::Deadline::none(), kClock);
    const double trace = fl.out.covariance.trace();
    if (f == 19) {
      ASSERT_TRUE(fl.out.localised);
      fixed_trace = trace;
    }
    if (f >= 21 && blind) {
      ASSERT_FALSE(fl.out.localised) << "frame " << f;
      EXPECT_GT(trace, last_trace) << "frame " << f << ": the covariance must grow while coasting";
      EXPECT_GT(fl.out.open_loop_m, last_open) << "frame " << f;
    }
    if (f == 55) {
      ASSERT_TRUE(fl.out.localised);
      EXPECT_LT(trace, 0.5 * blind_trace) << "a fix brings the covariance back to the match's";
    }
    if (f == 49) blind_trace = trace;
    last_trace = trace;
    last_open = fl.out.open_loop_m;
  }
  EXPECT_GT(blind_trace, 10 * fixed_trace) << "30 blind frames of 1e-6 motion noise each";
  EXPECT_GT(fixed_trace, 0);
}

namespace {

// The world's landmarks, except that no node is available until `from_frame` (as nodes missing from
// the pod's cache).
class LateLandmarks final : public NodeLandmarkSource {
 public:
  explicit LateLandmarks(const test::LandmarkWorld& w) : inner_(w) {}
  bool landmarks(std::uint32_t node, const MapLandmark*& out, std::uint32_t& count) const override {
    return available && inner_.landmarks(node, out, count);
  }
  bool available = false;

 private:
  test::WorldLandmarks inner_;
};

}  // namespace

// Candidates whose landmarks are not available are not observations: they stay out of Γ_path's
// recent-attempt window W, so after frames with nothing available the ranking is what it would be
// with no history at all, and the frames report them as unavailable, not as failures.
TEST(Localiser, UnavailableNodesStayOutOfTheRecentAttemptWindow) {
  const test::LandmarkWorld w(3, 200, {0, 1, 2});
  LateLandmarks late(w);
  const test::WorldLandmarks always(w);
  Localiser a(test::world_camera(), 640, 480, small_config(RankingPolicy::Path));
  Localiser b(test::world_camera(), 640, 480, small_config(RankingPolicy::Path));
  a.set_map(w.graph.view(), &late);
  b.set_map(w.graph.view(), &always);
  a.seed(0, Eigen::Isometry3d::Identity());
  runtime::LocalisationRunner ra(a, runtime::PoolConfig{2, 2});
  Eigen::Isometry3d T_node_robot = Eigen::Isometry3d::Identity();
  std::uint32_t node = 0;
  for (int f = 0; f < 10; ++f) {
    const auto live = w.live(robot_at(w, f), 0, std::uint64_t(f));
    const auto fl = ra.process(motion(w, f), kMotionCov, live.data(), int(live.size()), std::uint64_t(f),
                               runtime::Deadline::none(), kClock);
    EXPECT_FALSE(fl.out.localised);
    EXPECT_GT(fl.out.attempts, 0);
    EXPECT_EQ(fl.out.unavailable, fl.out.attempts) << "frame " << f;
    node = a.current_node();
    T_node_robot = a.T_node_robot();
  }
  // b starts where a is, with no history: the same next frame must rank the same candidates.
  b.seed(node, T_node_robot * motion(w, 10).inverse());
  const auto live = w.live(robot_at(w, 10), 0, 10);
  const int na = a.begin_frame(motion(w, 10), kMotionCov, live.data(), int(live.size()), 10);
  const int nb = b.begin_frame(Eigen::Isometry3d::Identity(), kMotionCov, live.data(), int(live.size()), 10);
  ASSERT_EQ(na, nb);
  ASSERT_GT(na, 1);
  for (int r = 0; r < na; ++r) EXPECT_EQ(a.slot(r).node, b.slot(r).node) << "rank " << r;
}
