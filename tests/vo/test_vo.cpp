// Visual odometry on the synthetic town: it tracks a short drive accurately, and after the first
// frame it never touches the heap (operator new, malloc and Eigen's allocator are all counted).
#include <gtest/gtest.h>

#include <Eigen/Core>

#include "alloc_counter.h"
#include "core/vo/visual_odometry.h"
#include "tools/sim/renderer.h"
#include "tools/sim/traverse.h"

using namespace dub4;

namespace {

struct Drive {
  sim::World world = sim::build_world(sim::WorldParams{});
  sim::Traverse trav;
  StereoCalib calib = sim::default_rig_calib();
  explicit Drive(double length) {
    sim::TraverseParams tp;
    tp.length_m = length;
    tp.seed = 11;
    trav = sim::plan_traverse(world, tp);
  }
};

}  // namespace

TEST(VisualOdometry, TracksAShortSyntheticDriveWithoutHeapUse) {
  Drive d(120);
  sim::StereoRenderer renderer(d.world, *sim::find_condition("overcast"), d.calib, 11);
  VisualOdometry vo(d.calib, VoConfig{});
  std::vector<std::uint8_t> l(std::size_t(d.calib.width) * d.calib.height * 3), r(l.size());
  const int frames = std::min<int>(200, int(d.trav.frames.size()));
  ASSERT_GE(frames, 200) << "drive too short for 200 frames";
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  long allocations = 0;
  int ok = 0;
  for (int i = 0; i < frames; ++i) {
    renderer.render(i, d.trav.frames[std::size_t(i)].T_world_vehicle, make_view(l.data(), d.calib.width, d.calib.height, 3),
                    make_view(r.data(), d.calib.width, d.calib.height, 3));
    VoResult res;
    {
      test::AllocationScope scope;
      Eigen::internal::set_is_malloc_allowed(i == 0);
      res = vo.process(as_const(make_view(l.data(), d.calib.width, d.calib.height, 3)),
                       as_const(make_view(r.data(), d.calib.width, d.calib.height, 3)), std::uint64_t(i));
      Eigen::internal::set_is_malloc_allowed(true);
      if (i > 0) allocations += scope.count();
    }
    if (res.status == VoStatus::Ok) {
      T = T * res.T_k_km1.inverse();
      ++ok;
    }
  }
  EXPECT_EQ(allocations, 0) << "heap allocations during VO frames after the first";
  EXPECT_GE(ok, frames - 2);
  const Eigen::Isometry3d gt =
      d.trav.frames[0].T_world_vehicle.inverse() * d.trav.frames[std::size_t(frames - 1)].T_world_vehicle;
  const double travelled = (d.trav.frames[std::size_t(frames - 1)].s - d.trav.frames[0].s);
  const double err = (T.translation() - gt.translation()).norm();
  EXPECT_LT(err, 0.03 * travelled) << "end-point error " << err << " m over " << travelled << " m";
}

// Issue 14: a frame the camera delivered unreadable is skipped; VO is told the motion the caller
// assumed over it (skip()), and the next frame's T_k_km1 is relative to where that guess put the
// missing frame. So the chain is exact across the gap whatever the guess: constant velocity, or even
// standing still.
TEST(VisualOdometry, TheChainStaysExactAcrossASkippedFrameWhateverTheGuess) {
  Drive d(60);
  sim::StereoRenderer renderer(d.world, *sim::find_condition("overcast"), d.calib, 11);
  std::vector<std::uint8_t> l(std::size_t(d.calib.width) * d.calib.height * 3), r(l.size());
  const ImageU8 lv = make_view(l.data(), d.calib.width, d.calib.height, 3), rv = make_view(r.data(), d.calib.width, d.calib.height, 3);
  constexpr int kFrames = 30, kSkipped = 15;
  for (const bool constant_velocity : {true, false}) {
    SCOPED_TRACE(constant_velocity ? "constant-velocity guess" : "standing-still guess");
    VisualOdometry vo(d.calib, VoConfig{});
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity(), last = Eigen::Isometry3d::Identity();
    for (int i = 0; i < kFrames; ++i) {
      if (i == kSkipped) {
        const Eigen::Isometry3d guess = constant_velocity ? last : Eigen::Isometry3d::Identity();
        vo.skip(guess);
        T = T * guess.inverse();
        continue;
      }
      renderer.render(i, d.trav.frames[std::size_t(i)].T_world_vehicle, lv, rv);
      const VoResult res = vo.process(as_const(lv), as_const(rv), std::uint64_t(i));
      if (i == 0) continue;
      ASSERT_EQ(res.status, VoStatus::Ok) << "frame " << i;
      T = T * res.T_k_km1.inverse();
      last = res.T_k_km1;
      if (i == kSkipped + 1) {
        const Eigen::Isometry3d gt = d.trav.frames[0].T_world_vehicle.inverse() * d.trav.frames[std::size_t(i)].T_world_vehicle;
        EXPECT_LT((T.translation() - gt.translation()).norm(), 0.05) << "the frame after the gap";
      }
    }
    const Eigen::Isometry3d gt = d.trav.frames[0].T_world_vehicle.inverse() * d.trav.frames[std::size_t(kFrames - 1)].T_world_vehicle;
    EXPECT_LT((T.translation() - gt.translation()).norm(), 0.08);
  }
}
