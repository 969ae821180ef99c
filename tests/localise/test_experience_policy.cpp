// The experience policy's decisions: a long failed stretch becomes an experience anchored where the
// robot left and linked where it came back; a short one is abandoned; the end of a run keeps a long one.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "core/localise/experience_policy.h"

using namespace dub4;

namespace {

struct Recorder final : ExperienceSink {
  std::vector<std::string> events;
  Eigen::Isometry3d last_resume = Eigen::Isometry3d::Identity();
  double length = 0;
  void begin(std::uint32_t anchor, const Eigen::Isometry3d&, const Eigen::Matrix<double, 6, 6>&, double) override { events.push_back("begin " + std::to_string(anchor)); }
  void add_node(double, const Eigen::Isometry3d&, const Eigen::Matrix<double, 6, 6>&) override { events.push_back("node"); }
  void end(bool resumed, std::uint32_t node, const Eigen::Isometry3d& T, const Eigen::Matrix<double, 6, 6>&, double len) override {
    events.push_back(resumed ? "end " + std::to_string(node) : "end");
    last_resume = T;
    length = len;
  }
  void abandon() override { events.push_back("abandon"); }
};

LocaliserOutput output(bool localised, std::uint32_t node) {
  LocaliserOutput o;
  o.state = localised ? LocaliserState::Tracking : LocaliserState::Coasting;
  o.localised = localised;
  o.node = node;
  return o;
}

Eigen::Isometry3d forward(double m) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation().x() = -m;  // T_k_km1: the previous frame is behind the current one
  return T;
}

// Drives `fail` metres without localising between fixes at nodes 3 and 9; a VO node every 2 m.
void drive(ExperiencePolicy& p, int fail) {
  const Eigen::Matrix<double, 6, 6> cov = Eigen::Matrix<double, 6, 6>::Identity() * 1e-6;
  p.frame(0, forward(1), cov, false, output(true, 3), 3, Eigen::Isometry3d::Identity(), cov);
  for (int k = 1; k <= fail; ++k) p.frame(k, forward(1), cov, k % 2 == 0, output(false, 3), 3, Eigen::Isometry3d::Identity(), cov);
  LocaliserOutput back = output(true, 9);
  back.T_node_robot.translation().x() = -0.5;  // the robot half a metre behind node 9
  p.frame(fail + 1, forward(1), cov, false, back, 3, Eigen::Isometry3d::Identity(), cov);
}

}  // namespace

TEST(ExperiencePolicy, ALongFailedStretchBecomesAnAnchoredAndLinkedExperience) {
  Recorder r;
  ExperiencePolicy p(r, 5.0);
  drive(p, 10);
  ASSERT_GE(r.events.size(), 3u);
  EXPECT_EQ(r.events.front(), "begin 3");
  EXPECT_EQ(r.events.back(), "end 9");
  EXPECT_EQ(std::count(r.events.begin(), r.events.end(), "node"), 1 + 5);  // the first frame, then every 2 m
  EXPECT_NEAR(r.length, 9.0, 1e-9);  // metres after the first failing frame
  // Last node at 10 m, the robot at 11 m, node 9 half a metre ahead of it: 1.5 m ahead of the last node.
  EXPECT_NEAR(r.last_resume.translation().x(), 1.5, 1e-9);
}

TEST(ExperiencePolicy, AShortStretchIsAbandonedAndARunEndingOffTheMapKeepsItsStretch) {
  Recorder short_one;
  ExperiencePolicy p(short_one, 5.0);
  drive(p, 3);
  EXPECT_EQ(short_one.events.back(), "abandon");
  Recorder open_end;
  ExperiencePolicy q(open_end, 5.0);
  const Eigen::Matrix<double, 6, 6> cov = Eigen::Matrix<double, 6, 6>::Zero();
  for (int k = 0; k < 12; ++k) q.frame(k, forward(1), cov, false, output(false, 0), 0, Eigen::Isometry3d::Identity(), cov);
  EXPECT_TRUE(q.recording());
  q.finish();
  EXPECT_EQ(open_end.events.back(), "end");
  EXPECT_FALSE(q.recording());
}
