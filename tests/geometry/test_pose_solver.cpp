// Gauss-Newton + Huber pose solver: analytic Jacobians, convergence, covariance, robustness, status.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "core/geometry/pose_solver.h"
#include "tests/geometry/synthetic_scene.h"

namespace dub4 {
namespace {

constexpr double kDegree = std::numbers::pi / 180;

Eigen::Isometry3d true_pose() {
  PoseDelta d;
  d << 2.0, -0.7, 0.15, 0.02, -0.03, 0.25;
  return transform_from_delta(d);
}

// 10 cm and 2 degrees away from T, in a fixed mixed direction.
Eigen::Isometry3d perturbed(const Eigen::Isometry3d& T) {
  PoseDelta d;
  d << 0.06, -0.07, 0.04, 1.2 * kDegree, -1.0 * kDegree, 1.1 * kDegree;
  return transform_from_delta(d) * T;
}

// Central differences of the error e(Delta) = uv - h(T(Delta) T X); the analytic J is dh/dDelta = -de/dDelta.
Eigen::Matrix<double, 2, 6> numeric_jacobian(const Association& a, const MonoCamera& cam, const Eigen::Isometry3d& T) {
  const double step = 1e-6;
  Eigen::Matrix<double, 2, 6> J;
  for (int k = 0; k < 6; ++k) {
    Eigen::Vector2d plus, minus;
    EXPECT_TRUE(association_error(a, cam, transform_from_delta(PoseDelta::Unit(k) * step) * T, plus, nullptr));
    EXPECT_TRUE(association_error(a, cam, transform_from_delta(-PoseDelta::Unit(k) * step) * T, minus, nullptr));
    J.col(k) = -(plus - minus) / (2 * step);
  }
  return J;
}

TEST(PoseSolver, JacobianMatchesFiniteDifferences) {
  std::mt19937 rng(21);
  const MonoCamera cam = test::test_camera();
  test::SceneOptions o;
  o.count = 200;
  o.fraction_at_infinity = 0.3;
  o.noise_px = 2;  // the Jacobian must not depend on the error being zero
  const Eigen::Isometry3d T = true_pose();
  int at_infinity = 0;
  for (const Association& a : test::make_scene(rng, cam, T, o)) {
    Eigen::Vector2d e;
    Eigen::Matrix<double, 2, 6> J;
    ASSERT_TRUE(association_error(a, cam, T, e, &J));
    const Eigen::Matrix<double, 2, 6> numeric = numeric_jacobian(a, cam, T);
    EXPECT_LT((J - numeric).norm(), 1e-6 * J.norm()) << "X = " << a.X.transpose();
    if (a.X[3] == 0) {
      ++at_infinity;
      EXPECT_EQ(J.leftCols<3>().norm(), 0) << "translation cannot move a point at infinity";
    }
  }
  EXPECT_GT(at_infinity, 20);
}

TEST(PoseSolver, ErrorIsObservationMinusPrediction) {
  const MonoCamera cam = test::test_camera();
  Association a;
  a.X = Eigen::Vector4d(10, 1, -0.5, 1);  // ahead, a little right and up
  const Eigen::Vector3d p = cam.T_camera_vehicle * a.X.head<3>();
  a.uv = test::project(cam, p) + Eigen::Vector2d(3, -4);
  Eigen::Vector2d e;
  ASSERT_TRUE(association_error(a, cam, Eigen::Isometry3d::Identity(), e, nullptr));
  EXPECT_LT((e - Eigen::Vector2d(3, -4)).norm(), 1e-12);
  a.X = Eigen::Vector4d(-10, 1, -0.5, 1);  // behind the vehicle
  EXPECT_FALSE(association_error(a, cam, Eigen::Isometry3d::Identity(), e, nullptr));
}

TEST(PoseSolver, ConvergesToTheTruePoseWithoutNoise) {
  std::mt19937 rng(22);
  const MonoCamera cam = test::test_camera();
  test::SceneOptions o;
  o.count = 150;
  o.fraction_at_infinity = 0.2;
  o.fraction_patch = 0.3;
  const Eigen::Isometry3d T = true_pose();
  const std::vector<Association> a = test::make_scene(rng, cam, T, o);
  std::vector<std::uint8_t> mask(a.size(), 7);
  const PoseSolution s =
      solve_pose(a.data(), static_cast<int>(a.size()), cam, perturbed(T), SolverConfig{}, mask.data());
  EXPECT_EQ(s.status, SolveStatus::Converged);
  EXPECT_LT(test::translation_error(s.T_live_ref, T), 1e-9);
  EXPECT_LT(test::rotation_error(s.T_live_ref, T), 1e-9);
  EXPECT_EQ(s.inliers, static_cast<int>(a.size()));
  EXPECT_LT(s.inlier_rms_px, 1e-9);
  EXPECT_LT(s.cost, 1e-15);
  EXPECT_LE(s.iterations, 8);
  for (std::uint8_t m : mask) EXPECT_EQ(m, 1);
}

TEST(PoseSolver, CovarianceMatchesTheSpreadOfSolutions) {
  std::mt19937 rng(23);
  const MonoCamera cam = test::test_camera();
  test::SceneOptions o;
  o.count = 80;
  o.fraction_at_infinity = 0.1;
  o.fraction_patch = 0.3;
  const SolverConfig cfg;
  o.patch_noise_scale = cfg.sigma_px[static_cast<int>(FeatureType::Patch)];
  const Eigen::Isometry3d T = true_pose();
  const std::vector<Association> clean = test::make_scene(rng, cam, T, o);

  const int trials = 200;
  std::normal_distribution<double> noise(0, 1);
  PoseDelta sum_sq = PoseDelta::Zero(), predicted_var = PoseDelta::Zero();
  for (int trial = 0; trial < trials; ++trial) {
    std::vector<Association> a = clean;
    for (Association& x : a) x.uv += cfg.sigma_px[static_cast<int>(x.type)] * Eigen::Vector2d(noise(rng), noise(rng));
    const PoseSolution s = solve_pose(a.data(), static_cast<int>(a.size()), cam, perturbed(T), cfg, nullptr);
    ASSERT_TRUE(s.status == SolveStatus::Converged || s.status == SolveStatus::MaxIterations);
    // The covariance is of Delta with T_true = T(Delta) * T_estimate.
    const PoseDelta err = delta_from_transform(T * s.T_live_ref.inverse());
    sum_sq += err.cwiseAbs2();
    predicted_var += s.covariance.diagonal();
  }
  for (int k = 0; k < 6; ++k) {
    const double empirical = std::sqrt(sum_sq[k] / trials), predicted = std::sqrt(predicted_var[k] / trials);
    std::printf("Delta[%d]: empirical sigma %.3g, predicted %.3g\n", k, empirical, predicted);
    EXPECT_LT(empirical, 1.5 * predicted) << "component " << k;
    EXPECT_GT(empirical, predicted / 1.5) << "component " << k;
  }
}

TEST(PoseSolver, CovarianceIsSymmetricPositiveDefinite) {
  std::mt19937 rng(24);
  const MonoCamera cam = test::test_camera();
  test::SceneOptions o;
  o.noise_px = 1;
  const std::vector<Association> a = test::make_scene(rng, cam, true_pose(), o);
  const PoseSolution s = solve_pose(a.data(), static_cast<int>(a.size()), cam, true_pose(), SolverConfig{}, nullptr);
  EXPECT_LT((s.covariance - s.covariance.transpose()).norm(), 1e-12 * s.covariance.norm());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(s.covariance);
  EXPECT_GT(eig.eigenvalues().minCoeff(), 0);
}

TEST(PoseSolver, HuberResistsGrossOutliersWherePlainLeastSquaresDoesNot) {
  std::mt19937 rng(25);
  const MonoCamera cam = test::test_camera();
  test::SceneOptions o;
  o.count = 120;
  o.noise_px = 0.5;
  const Eigen::Isometry3d T = true_pose();
  std::vector<Association> a = test::make_scene(rng, cam, T, o);
  for (int i = 0; i < 8; ++i) a[i].uv += Eigen::Vector2d(45, 30);  // a few bad matches, all biased one way
  SolverConfig huber;
  SolverConfig plain;
  for (double& k : plain.huber_k) k = 1e12;  // quadratic everywhere: ordinary least squares
  const int n = static_cast<int>(a.size());
  std::vector<std::uint8_t> mask(a.size());
  const PoseSolution robust = solve_pose(a.data(), n, cam, perturbed(T), huber, mask.data());
  const PoseSolution ls = solve_pose(a.data(), n, cam, perturbed(T), plain, nullptr);
  const double robust_t = test::translation_error(robust.T_live_ref, T),
               ls_t = test::translation_error(ls.T_live_ref, T);
  const double robust_r = test::rotation_error(robust.T_live_ref, T), ls_r = test::rotation_error(ls.T_live_ref, T);
  std::printf("translation error: Huber %.3g m, least squares %.3g m; rotation %.3g vs %.3g deg\n", robust_t, ls_t,
              robust_r / kDegree, ls_r / kDegree);
  EXPECT_LT(robust_t, 0.03);
  EXPECT_LT(robust_r, 0.1 * kDegree);
  EXPECT_LT(robust_t, 0.2 * ls_t);
  EXPECT_LT(robust_r, 0.2 * ls_r);
  for (int i = 0; i < 8; ++i) EXPECT_EQ(mask[i], 0) << "outlier " << i << " reported as inlier";
  EXPECT_GE(robust.inliers, n - 8 - 2);
}

TEST(PoseSolver, TooFewAssociations) {
  std::mt19937 rng(26);
  const MonoCamera cam = test::test_camera();
  test::SceneOptions o;
  o.count = 5;
  const std::vector<Association> a = test::make_scene(rng, cam, true_pose(), o);
  EXPECT_EQ(solve_pose(a.data(), 5, cam, true_pose(), SolverConfig{}, nullptr).status, SolveStatus::TooFewAssociations);
  EXPECT_EQ(solve_pose(nullptr, 0, cam, true_pose(), SolverConfig{}, nullptr).status, SolveStatus::TooFewAssociations);

  std::vector<Association> behind = test::make_scene(rng, cam, true_pose(), test::SceneOptions{});
  for (Association& x : behind) x.X.head<3>() = -x.X.head<3>();  // mirrored behind the camera: none project
  EXPECT_EQ(solve_pose(behind.data(), static_cast<int>(behind.size()), cam, Eigen::Isometry3d::Identity(),
                       SolverConfig{}, nullptr)
                .status,
            SolveStatus::TooFewAssociations);
}

TEST(PoseSolver, NonFiniteInputIsRejectedWithoutSolving) {
  std::mt19937 rng(27);
  const MonoCamera cam = test::test_camera();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Association> clean = test::make_scene(rng, cam, true_pose(), test::SceneOptions{});
  const int n = static_cast<int>(clean.size());
  std::vector<std::uint8_t> mask(clean.size(), 1);

  std::vector<Association> a = clean;
  a[17].uv.y() = nan;
  PoseSolution s = solve_pose(a.data(), n, cam, perturbed(true_pose()), SolverConfig{}, mask.data());
  EXPECT_EQ(s.status, SolveStatus::NotFinite);
  EXPECT_TRUE(s.T_live_ref.isApprox(perturbed(true_pose())));
  for (std::uint8_t m : mask) EXPECT_EQ(m, 0);

  a = clean;
  a[3].X[3] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(solve_pose(a.data(), n, cam, true_pose(), SolverConfig{}, nullptr).status, SolveStatus::NotFinite);

  Eigen::Isometry3d bad_init = true_pose();
  bad_init.translation().x() = nan;
  EXPECT_EQ(solve_pose(clean.data(), n, cam, bad_init, SolverConfig{}, nullptr).status, SolveStatus::NotFinite);

  MonoCamera bad_cam = cam;
  bad_cam.fx = nan;
  EXPECT_EQ(solve_pose(clean.data(), n, bad_cam, true_pose(), SolverConfig{}, nullptr).status, SolveStatus::NotFinite);
}

TEST(PoseSolver, OnlyPointsAtInfinityLeaveTranslationUnobservable) {
  std::mt19937 rng(28);
  const MonoCamera cam = test::test_camera();
  test::SceneOptions o;
  o.fraction_at_infinity = 1;
  const std::vector<Association> a = test::make_scene(rng, cam, true_pose(), o);
  const PoseSolution s = solve_pose(a.data(), static_cast<int>(a.size()), cam, true_pose(), SolverConfig{}, nullptr);
  EXPECT_EQ(s.status, SolveStatus::Degenerate);
  EXPECT_EQ(s.covariance.norm(), 0);
}

TEST(PoseSolver, StopsAtTheIterationLimit) {
  std::mt19937 rng(29);
  const MonoCamera cam = test::test_camera();
  test::SceneOptions o;
  o.noise_px = 0.5;
  const std::vector<Association> a = test::make_scene(rng, cam, true_pose(), o);
  SolverConfig cfg;
  cfg.max_iterations = 1;
  const PoseSolution s = solve_pose(a.data(), static_cast<int>(a.size()), cam, perturbed(true_pose()), cfg, nullptr);
  EXPECT_EQ(s.status, SolveStatus::MaxIterations);
  EXPECT_EQ(s.iterations, 1);
  EXPECT_GT(s.covariance.norm(), 0);
}

TEST(PoseSolver, IsDeterministic) {
  std::mt19937 rng(30);
  const MonoCamera cam = test::test_camera();
  test::SceneOptions o;
  o.noise_px = 1;
  const std::vector<Association> a = test::make_scene(rng, cam, true_pose(), o);
  const int n = static_cast<int>(a.size());
  const PoseSolution s1 = solve_pose(a.data(), n, cam, perturbed(true_pose()), SolverConfig{}, nullptr);
  const PoseSolution s2 = solve_pose(a.data(), n, cam, perturbed(true_pose()), SolverConfig{}, nullptr);
  EXPECT_EQ(s1.T_live_ref.matrix(), s2.T_live_ref.matrix());
  EXPECT_EQ(s1.covariance, s2.covariance);
  EXPECT_EQ(s1.cost, s2.cost);
  EXPECT_EQ(s1.iterations, s2.iterations);
}

}  // namespace
}  // namespace dub4
