// One localisation attempt against one node: the pose comes back with and without a prior, wrong
// descriptors and a wrong place are refused, and nothing is allocated.
#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "alloc_counter.h"
#include "core/camera/stereo_calib.h"
#include "core/geometry/pose_solver.h"
#include "core/localise/node_matcher.h"
#include "test_camera.h"

using namespace dub4;

namespace {

MonoCamera test_camera() { return test::pinhole_640x480(); }

Descriptor256 random_descriptor(std::mt19937_64& rng) {
  Descriptor256 d;
  for (auto& w : d.bits) w = rng();
  return d;
}

// A node with n landmarks ahead of it, and the live frame seeing them from T_live_node.
struct Scene {
  std::vector<MapLandmark> landmarks;
  std::vector<LiveFeature> live;
  Eigen::Isometry3d T_live_node = Eigen::Isometry3d::Identity();
};

Scene make_scene(int n, std::uint64_t seed, int flipped_bits = 6) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> fwd(4, 40), side(-15, 15), up(-3, 1);
  std::normal_distribution<double> px(0, 0.3);
  Scene s;
  s.T_live_node.translation() = Eigen::Vector3d(-1.2, 0.4, 0.02);  // the robot 1.2 m behind the node
  s.T_live_node.linear() = Eigen::AngleAxisd(0.04, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const MonoCamera cam = test_camera();
  while (int(s.landmarks.size()) < n) {
    MapLandmark l;
    l.X = Eigen::Vector4f(float(fwd(rng)), float(side(rng)), float(up(rng)), 1.f);
    l.descriptor = random_descriptor(rng);
    Eigen::Vector2d uv;
    if (!project_to_image(cam, cam.T_camera_vehicle * (s.T_live_node * l.X.head<3>().cast<double>()), uv)) continue;
    if (uv.x() < 0 || uv.y() < 0 || uv.x() >= 640 || uv.y() >= 480) continue;
    LiveFeature f;
    f.uv = Eigen::Vector2f(float(uv.x() + px(rng)), float(uv.y() + px(rng)));
    f.descriptor = l.descriptor;
    for (int b = 0; b < flipped_bits; ++b) f.descriptor.brief.bits[rng() % 4] ^= 1ull << (rng() % 64);
    s.landmarks.push_back(l);
    s.live.push_back(f);
  }
  // Clutter: live features that belong to nothing in the node.
  for (int k = 0; k < n / 2; ++k) {
    LiveFeature f;
    f.uv = Eigen::Vector2f(float(rng() % 640), float(rng() % 480));
    f.descriptor = random_descriptor(rng);
    s.live.push_back(f);
  }
  std::shuffle(s.live.begin(), s.live.end(), rng);
  return s;
}

double pose_error_m(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) { return (a.translation() - b.translation()).norm(); }

}  // namespace

TEST(NodeMatcher, RecoversThePoseWithAPrior) {
  const Scene s = make_scene(300, 1);
  NodeMatcher m(test_camera(), 640, 480, 1000, 1000);
  Eigen::Isometry3d prior = s.T_live_node;
  prior.translation() += Eigen::Vector3d(0.3, -0.2, 0);  // a prior 36 cm off
  const NodeMatch r = m.match(s.live.data(), int(s.live.size()), s.landmarks.data(), int(s.landmarks.size()), &prior,
                              NodeMatchConfig{}, 7);
  ASSERT_TRUE(r.ok()) << match_status_name(r.status) << ", " << r.associations << " associations";
  EXPECT_GT(r.inliers, 250);
  EXPECT_LT(pose_error_m(r.T_live_node, s.T_live_node), 0.02);
  EXPECT_LT(r.inlier_rms_px, 0.8);
}

TEST(NodeMatcher, RecoversThePoseWithoutAPrior) {
  const Scene s = make_scene(300, 2);
  NodeMatcher m(test_camera(), 640, 480, 1000, 1000);
  const NodeMatch r = m.match(s.live.data(), int(s.live.size()), s.landmarks.data(), int(s.landmarks.size()), nullptr,
                              NodeMatchConfig{}, 7);
  ASSERT_TRUE(r.ok()) << match_status_name(r.status);
  EXPECT_LT(pose_error_m(r.T_live_node, s.T_live_node), 0.02);
}

TEST(NodeMatcher, RefusesAnotherPlace) {
  const Scene here = make_scene(300, 3), elsewhere = make_scene(300, 4);
  NodeMatcher m(test_camera(), 640, 480, 1000, 1000);
  for (const Eigen::Isometry3d* prior : {&here.T_live_node, static_cast<const Eigen::Isometry3d*>(nullptr)}) {
    const NodeMatch r = m.match(here.live.data(), int(here.live.size()), elsewhere.landmarks.data(),
                                int(elsewhere.landmarks.size()), prior, NodeMatchConfig{}, 7);
    EXPECT_FALSE(r.ok()) << r.inliers << " inliers";
  }
}

TEST(NodeMatcher, SameInputSameResultAndNoHeap) {
  const Scene s = make_scene(400, 5);
  NodeMatcher m(test_camera(), 640, 480, 1000, 1000);
  const NodeMatch first = m.match(s.live.data(), int(s.live.size()), s.landmarks.data(), int(s.landmarks.size()),
                                  &s.T_live_node, NodeMatchConfig{}, 11);
  test::AllocationScope scope;
  Eigen::internal::set_is_malloc_allowed(false);
  for (int k = 0; k < 20; ++k) {
    const NodeMatch again = m.match(s.live.data(), int(s.live.size()), s.landmarks.data(), int(s.landmarks.size()),
                                    k % 2 ? &s.T_live_node : nullptr, NodeMatchConfig{}, 11);
    if (k % 2) {
      EXPECT_TRUE(again.T_live_node.matrix() == first.T_live_node.matrix()) << "iteration " << k;
    }
  }
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(scope.count(), 0);
}
