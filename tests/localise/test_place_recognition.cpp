// Place recognition in the localiser (issue 13, thesis §7.2): with no seed the localiser queries
// FAB-MAP with the live SURF words and verifies the recognised places with no prior; once lost (VO
// carried the pose away), it finds itself again the same way; a frame that looks like nowhere in
// the map gives no fix; and none of it allocates per frame.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "alloc_counter.h"
#include "core/place/chow_liu.h"
#include "core/place/fabmap.h"
#include "core/place/vocabulary.h"
#include "firmware/runtime/localisation_runner.h"
#include "localiser_world.h"

using namespace dub4;

namespace {

const Eigen::Matrix<double, 6, 6> kMotionCov = Eigen::Matrix<double, 6, 6>::Identity() * 1e-6;
const runtime::FrameClock kClock = runtime::FrameClock::virtual_clock(16, 2);

using test::motion;
using test::robot_at;
using test::world_error_m;

LocaliserConfig config() {
  LocaliserConfig c;
  c.max_nodes = 4096;
  c.max_candidates = 256;
  c.max_attempts = 4;
  c.max_workers = 2;
  c.max_path_edges = 4096;
  c.max_paths = 8;
  c.place.top_k = 2;
  return c;
}

// The map's vocabulary, tree and place index, trained on the map's own landmarks (a test world).
struct PlaceModelOf {
  Vocabulary vocabulary;
  PlaceIndex index;
  explicit PlaceModelOf(const test::LandmarkWorld& w) {
    std::vector<SurfDescriptor> all;
    for (const auto& lms : w.node_landmarks)
      for (const auto& l : lms) all.push_back(l.descriptor.surf);
    VocabularyParams p;
    p.branching = 8;
    p.depth = 3;
    vocabulary = train_vocabulary(all.data(), all.size(), p);
    std::vector<std::vector<std::uint32_t>> words;
    for (const auto& lms : w.node_landmarks) {
      std::vector<SurfDescriptor> d;
      for (const auto& l : lms) d.push_back(l.descriptor.surf);
      std::vector<std::uint32_t> out(d.size());
      out.resize(std::size_t(quantise_words(vocabulary.view(), d.data(), int(d.size()), out.data())));
      words.push_back(out);
    }
    index = build_place_index(learn_chow_liu(words, vocabulary.word_count), vocabulary.word_count, words);
  }
};

}  // namespace

TEST(PlaceRecognition, KidnappedStartFindsTheRightPlaceWithinAFrame) {
  const test::LandmarkWorld w(1, 200, {0}, FeatureType::SurfGray);
  const test::WorldLandmarks source(w);
  const PlaceModelOf model(w);
  ASSERT_GT(model.vocabulary.word_count, 100u);
  for (int start : {30, 150, 290}) {  // anywhere on the loop
    Localiser loc(test::world_camera(), 640, 480, config());
    loc.set_map(w.graph.view(), &source);
    loc.set_place_recognition(model.vocabulary.view(), model.index.view());
    ASSERT_TRUE(loc.has_place_recognition());
    loc.unseed();
    runtime::LocalisationRunner runner(loc, runtime::PoolConfig{2, 2});
    int first_fix = -1;
    for (int f = start; f < start + 10; ++f) {
      const auto live = w.live(robot_at(w, f), 0, std::uint64_t(f));
      EXPECT_GE(loc.recognise(live.data(), int(live.size())), first_fix < 0 ? 1 : 0) << f;
      const auto fl = runner.process(motion(w, f), kMotionCov, live.data(), int(live.size()), std::uint64_t(f),
                                     runtime::Deadline::none(), kClock);
      if (first_fix < 0) {
        EXPECT_GT(fl.out.query_words, 20) << f;
        if (!fl.out.localised) continue;
        first_fix = f;
        EXPECT_TRUE(fl.out.relocalised);
        EXPECT_EQ(fl.out.state, LocaliserState::Tracking);
      } else {
        EXPECT_FALSE(fl.out.relocalised) << "tracking: no query once localised";
        EXPECT_EQ(fl.out.query_words, 0);
      }
      if (fl.out.localised) {
        EXPECT_LT(world_error_m(w, fl.out, f), 0.05) << "start " << start << " frame " << f;
      }
    }
    EXPECT_EQ(first_fix, start) << "the first frame already finds its place";
  }
}

TEST(PlaceRecognition, AFrameFromNowhereGivesNoFix) {
  const test::LandmarkWorld w(1, 200, {0}, FeatureType::SurfGray);
  const test::WorldLandmarks source(w);
  const PlaceModelOf model(w);
  Localiser loc(test::world_camera(), 640, 480, config());
  loc.set_map(w.graph.view(), &source);
  loc.set_place_recognition(model.vocabulary.view(), model.index.view());
  loc.unseed();
  runtime::LocalisationRunner runner(loc, runtime::PoolConfig{2, 2});
  for (int f = 0; f < 20; ++f) {
    const auto live = w.live(robot_at(w, f), 9, std::uint64_t(f));  // another condition: nothing in common
    loc.recognise(live.data(), int(live.size()));
    const auto fl = runner.process(motion(w, f), kMotionCov, live.data(), int(live.size()), std::uint64_t(f),
                                   runtime::Deadline::none(), kClock);
    EXPECT_FALSE(fl.out.localised) << f;
    EXPECT_EQ(fl.out.state, LocaliserState::Uninitialised);
  }
}

// Seeded and tracking, then 25 m blind while the motion given is wrong (the pose is carried away):
// LOST; then the place is recognised and the pose is right again.
TEST(PlaceRecognition, LostThenFoundAgain) {
  const test::LandmarkWorld w(1, 200, {0}, FeatureType::SurfGray);
  const test::WorldLandmarks source(w);
  const PlaceModelOf model(w);
  LocaliserConfig c = config();
  c.lost_after_m = 20;
  Localiser loc(test::world_camera(), 640, 480, c);
  loc.set_map(w.graph.view(), &source);
  loc.set_place_recognition(model.vocabulary.view(), model.index.view());
  loc.seed(0, Eigen::Isometry3d::Identity());
  runtime::LocalisationRunner runner(loc, runtime::PoolConfig{2, 2});
  bool was_lost = false;
  int found = -1;
  std::set<LocaliserState> blind_states;
  for (int f = 0; f < 140; ++f) {
    const bool blind = f >= 20 && f < 70;
    const auto live = w.live(robot_at(w, f), blind ? 7 : 0, std::uint64_t(f));
    // While blind the motion is wrong: it turns a little every frame.
    const Eigen::Isometry3d m = blind ? motion(w, f) * Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitZ()) : motion(w, f);
    loc.recognise(live.data(), int(live.size()));
    const auto fl = runner.process(m, kMotionCov, live.data(), int(live.size()), std::uint64_t(f), runtime::Deadline::none(), kClock);
    if (blind) {
      blind_states.insert(fl.out.state);
      EXPECT_FALSE(fl.out.localised) << f;
    }
    was_lost = was_lost || fl.out.state == LocaliserState::Lost;
    if (f >= 70 && found < 0 && fl.out.localised) {
      found = f;
      EXPECT_TRUE(fl.out.relocalised);
    }
    if (found >= 0 && fl.out.localised) {
      EXPECT_LT(world_error_m(w, fl.out, f), 0.05) << f;
    }
  }
  EXPECT_TRUE(was_lost);
  EXPECT_TRUE(blind_states.count(LocaliserState::Lost));
  EXPECT_GE(found, 70);
  EXPECT_LE(found, 72) << "found again within a few frames of seeing the map";
}

TEST(PlaceRecognition, NoHeapPerFrameWhileRecognising) {
  const test::LandmarkWorld w(1, 150, {0}, FeatureType::SurfGray);
  const test::WorldLandmarks source(w);
  const PlaceModelOf model(w);
  Localiser loc(test::world_camera(), 640, 480, config());
  loc.set_map(w.graph.view(), &source);
  loc.set_place_recognition(model.vocabulary.view(), model.index.view());
  runtime::LocalisationRunner runner(loc, runtime::PoolConfig{2, 2});
  std::vector<std::vector<LiveFeature>> frames;
  for (int f = 0; f < 40; ++f) frames.push_back(w.live(robot_at(w, f), f < 20 ? 9 : 0, std::uint64_t(f)));
  loc.unseed();
  int fixes = 0, queries = 0;
  {
    test::AllocationScope scope;
    Eigen::internal::set_is_malloc_allowed(false);
    for (int f = 0; f < 40; ++f) {
      const auto& live = frames[std::size_t(f)];
      queries += loc.recognise(live.data(), int(live.size())) > 0;
      fixes += runner.process(motion(w, f), kMotionCov, live.data(), int(live.size()), std::uint64_t(f),
                              runtime::Deadline::none(), kClock).out.localised;
    }
    Eigen::internal::set_is_malloc_allowed(true);
    EXPECT_EQ(scope.count(), 0);
  }
  EXPECT_GE(queries, 20);
  EXPECT_GE(fixes, 19);
}

// lose(): the pose is a guess (a blind camera). LOST at once, no search around the stale pose, and the
// first fix is a recognised place's; without a prior nothing is ranked from the graph search.
TEST(PlaceRecognition, LoseDropsThePriorUntilARecognisedFix) {
  const test::LandmarkWorld w(1, 200, {0}, FeatureType::SurfGray);
  const test::WorldLandmarks source(w);
  const PlaceModelOf model(w);
  Localiser loc(test::world_camera(), 640, 480, config());
  loc.set_map(w.graph.view(), &source);
  loc.set_place_recognition(model.vocabulary.view(), model.index.view());
  loc.seed(0, Eigen::Isometry3d::Identity());
  runtime::LocalisationRunner runner(loc, runtime::PoolConfig{2, 2});
  for (int f = 0; f < 10; ++f) {
    const auto live = w.live(robot_at(w, f), 0, std::uint64_t(f));
    loc.recognise(live.data(), int(live.size()));
    ASSERT_TRUE(runner.process(motion(w, f), kMotionCov, live.data(), int(live.size()), std::uint64_t(f),
                               runtime::Deadline::none(), kClock).out.localised);
  }
  loc.lose();
  EXPECT_EQ(loc.state(), LocaliserState::Lost);
  EXPECT_FALSE(loc.has_prior());
  for (int f = 60; f < 64; ++f) {  // the robot is 25 m on; the stale pose is 20 m behind
    const auto live = w.live(robot_at(w, f), 0, std::uint64_t(f));
    const int places = loc.recognise(live.data(), int(live.size()));
    const int ranked = loc.begin_frame(motion(w, f), kMotionCov, live.data(), int(live.size()), std::uint64_t(f));
    if (f == 60) {
      EXPECT_GE(places, 1);
      EXPECT_EQ(ranked, places) << "only recognised places: nothing from the search around the stale pose";
    } else {
      EXPECT_EQ(places, 0) << "tracking again: no query";
    }
    for (int r = 0; r < ranked; ++r) {
      EXPECT_EQ(loc.slot(r).recognised, f == 60);
      loc.attempt(r, r % 2);
    }
    const LocaliserOutput out = loc.end_frame(ranked);
    if (f == 60) {
      ASSERT_TRUE(out.localised);
      EXPECT_TRUE(out.relocalised);
      EXPECT_TRUE(loc.has_prior());
    }
    EXPECT_LT(world_error_m(w, out, f), 0.05) << f;
  }
}
