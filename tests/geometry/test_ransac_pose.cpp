// RANSAC over P3P: recovers the pose and the exact inlier set from heavily contaminated data,
// deterministically, and reports failure honestly.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "core/geometry/pose_solver.h"
#include "core/geometry/ransac_pose.h"
#include "tests/geometry/synthetic_scene.h"

namespace dub4 {
namespace {

Eigen::Isometry3d true_pose() {
  PoseDelta d;
  d << 1.2, 0.4, -0.1, -0.01, 0.02, -0.3;
  return transform_from_delta(d);
}

struct Problem {
  std::vector<Association> a;
  std::vector<std::uint8_t> is_inlier;
};

// Shuffled so that inliers and outliers interleave.
Problem contaminated(std::mt19937& rng, int count, double outlier_fraction, double noise_px, double at_infinity) {
  test::SceneOptions o;
  o.count = count;
  o.noise_px = noise_px;
  o.fraction_at_infinity = at_infinity;
  Problem p;
  p.a = test::make_scene(rng, test::test_camera(), true_pose(), o);
  const std::size_t first_outlier = static_cast<std::size_t>(count * (1 - outlier_fraction));
  test::make_outliers(rng, p.a, first_outlier);
  p.is_inlier.assign(p.a.size(), 0);
  for (std::size_t i = 0; i < first_outlier; ++i) p.is_inlier[i] = 1;
  for (std::size_t i = p.a.size() - 1; i > 0; --i) {
    const std::size_t j = std::uniform_int_distribution<std::size_t>(0, i)(rng);
    std::swap(p.a[i], p.a[j]);
    std::swap(p.is_inlier[i], p.is_inlier[j]);
  }
  return p;
}

std::vector<Association> selected(const std::vector<Association>& a, const std::vector<std::uint8_t>& mask) {
  std::vector<Association> out;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (mask[i]) out.push_back(a[i]);
  return out;
}

TEST(RansacPose, RecoversPoseAndInliersWithSeventyPercentOutliers) {
  std::mt19937 rng(31);
  const Problem p = contaminated(rng, 300, 0.7, 0.0, 0.1);
  const MonoCamera cam = test::test_camera();
  std::vector<std::uint8_t> mask(p.a.size(), 9);
  const RansacResult r = ransac_pose(p.a.data(), static_cast<int>(p.a.size()), cam, RansacConfig{}, 1234, mask.data());
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(mask, p.is_inlier);
  EXPECT_EQ(r.inliers, 90);
  EXPECT_LE(r.iterations, RansacConfig{}.max_iterations);
  EXPECT_LT(test::translation_error(r.T_live_ref, true_pose()), 1e-6);

  const std::vector<Association> inliers = selected(p.a, mask);
  const PoseSolution s =
      solve_pose(inliers.data(), static_cast<int>(inliers.size()), cam, r.T_live_ref, SolverConfig{}, nullptr);
  EXPECT_EQ(s.status, SolveStatus::Converged);
  EXPECT_LT(test::translation_error(s.T_live_ref, true_pose()), 1e-3);
  EXPECT_LT(test::rotation_error(s.T_live_ref, true_pose()), 1e-3);
}

TEST(RansacPose, NoisyInliersThenGaussNewton) {
  std::mt19937 rng(32);
  const Problem p = contaminated(rng, 400, 0.7, 0.3, 0.0);
  const MonoCamera cam = test::test_camera();
  std::vector<std::uint8_t> mask(p.a.size());
  const RansacResult r = ransac_pose(p.a.data(), static_cast<int>(p.a.size()), cam, RansacConfig{}, 99, mask.data());
  ASSERT_TRUE(r.ok);
  int true_positive = 0, false_positive = 0, inliers = 0;
  for (std::size_t i = 0; i < mask.size(); ++i) {
    inliers += p.is_inlier[i];
    true_positive += mask[i] && p.is_inlier[i];
    false_positive += mask[i] && !p.is_inlier[i];
  }
  EXPECT_EQ(false_positive, 0);
  EXPECT_GE(true_positive, 0.95 * inliers);

  const std::vector<Association> kept = selected(p.a, mask);
  const PoseSolution s =
      solve_pose(kept.data(), static_cast<int>(kept.size()), cam, r.T_live_ref, SolverConfig{}, nullptr);
  ASSERT_EQ(s.status, SolveStatus::Converged);
  const double t_err = test::translation_error(s.T_live_ref, true_pose());
  const double predicted = std::sqrt(s.covariance.topLeftCorner<3, 3>().trace());
  std::printf("RANSAC %d iterations, %d inliers; after GN %.3g m (predicted sigma %.3g m), %.3g rad\n", r.iterations,
              r.inliers, t_err, predicted, test::rotation_error(s.T_live_ref, true_pose()));
  EXPECT_LT(t_err, 4 * predicted);
  EXPECT_LT(test::rotation_error(s.T_live_ref, true_pose()), 1e-3);
}

TEST(RansacPose, SameSeedSameResult) {
  std::mt19937 rng(33);
  const Problem p = contaminated(rng, 250, 0.6, 0.5, 0.1);
  const MonoCamera cam = test::test_camera();
  const int n = static_cast<int>(p.a.size());
  std::vector<std::uint8_t> m1(p.a.size()), m2(p.a.size());
  const RansacResult r1 = ransac_pose(p.a.data(), n, cam, RansacConfig{}, 42, m1.data());
  const RansacResult r2 = ransac_pose(p.a.data(), n, cam, RansacConfig{}, 42, m2.data());
  EXPECT_EQ(r1.T_live_ref.matrix(), r2.T_live_ref.matrix());
  EXPECT_EQ(r1.iterations, r2.iterations);
  EXPECT_EQ(r1.inliers, r2.inliers);
  EXPECT_EQ(m1, m2);
  // Another seed draws other samples; with noisy minimal samples the consensus differs a little.
  const RansacResult r3 = ransac_pose(p.a.data(), n, cam, RansacConfig{}, 43, nullptr);
  EXPECT_TRUE(r3.ok);
  EXPECT_GE(std::min(r1.inliers, r3.inliers), 80);  // of 100 true inliers
}

TEST(RansacPose, TrialCountAdaptsToTheInlierRatio) {
  std::mt19937 rng(34);
  const MonoCamera cam = test::test_camera();
  const Problem clean = contaminated(rng, 200, 0.0, 0.0, 0.0);
  const RansacResult r = ransac_pose(clean.a.data(), 200, cam, RansacConfig{}, 5, nullptr);
  EXPECT_TRUE(r.ok);
  EXPECT_LE(r.iterations, 2) << "all inliers: the first good model ends the search";

  const Problem dirty = contaminated(rng, 200, 0.5, 0.0, 0.0);
  const RansacResult d = ransac_pose(dirty.a.data(), 200, cam, RansacConfig{}, 5, nullptr);
  EXPECT_TRUE(d.ok);
  EXPECT_GT(d.iterations, r.iterations);
  EXPECT_LE(d.iterations, 60);  // log(0.001) / log(1 - 0.5^3) = 52
}

TEST(RansacPose, PointsAtInfinityAreScoredButNeverSampled) {
  std::mt19937 rng(35);
  const MonoCamera cam = test::test_camera();
  Problem p = contaminated(rng, 200, 0.3, 0.0, 0.5);
  int infinite_inliers = 0;
  for (std::size_t i = 0; i < p.a.size(); ++i) infinite_inliers += p.is_inlier[i] && p.a[i].X[3] == 0;
  ASSERT_GT(infinite_inliers, 30);
  std::vector<std::uint8_t> mask(p.a.size());
  const RansacResult r = ransac_pose(p.a.data(), static_cast<int>(p.a.size()), cam, RansacConfig{}, 6, mask.data());
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(mask, p.is_inlier);

  // With only two finite points no minimal sample exists.
  int finite = 0;
  for (Association& a : p.a)
    if (a.X[3] != 0 && ++finite > 2) a.X[3] = 0;
  const RansacResult none = ransac_pose(p.a.data(), static_cast<int>(p.a.size()), cam, RansacConfig{}, 6, nullptr);
  EXPECT_FALSE(none.ok);
  EXPECT_EQ(none.iterations, 0);
}

TEST(RansacPose, FailsHonestly) {
  std::mt19937 rng(36);
  const MonoCamera cam = test::test_camera();
  const Problem p = contaminated(rng, 100, 1.0, 0.0, 0.0);  // nothing but wrong matches
  std::vector<std::uint8_t> mask(p.a.size());
  const RansacResult r = ransac_pose(p.a.data(), 100, cam, RansacConfig{}, 7, mask.data());
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.iterations, RansacConfig{}.max_iterations);

  EXPECT_FALSE(ransac_pose(p.a.data(), 2, cam, RansacConfig{}, 7, nullptr).ok);
  EXPECT_FALSE(ransac_pose(nullptr, 0, cam, RansacConfig{}, 7, nullptr).ok);
}

TEST(RansacPose, NonFiniteAssociationsAreNeitherSampledNorInliers) {
  std::mt19937 rng(37);
  const MonoCamera cam = test::test_camera();
  Problem p = contaminated(rng, 120, 0.3, 0.0, 0.0);
  for (std::size_t i = 0; i < p.a.size(); i += 10) {
    p.a[i].uv.x() = std::numeric_limits<double>::quiet_NaN();
    p.is_inlier[i] = 0;
  }
  std::vector<std::uint8_t> mask(p.a.size());
  const RansacResult r = ransac_pose(p.a.data(), static_cast<int>(p.a.size()), cam, RansacConfig{}, 8, mask.data());
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(mask, p.is_inlier);
}

}  // namespace
}  // namespace dub4
