// P3P: the true pose is always among the solutions, every solution is real (reprojects the three
// points exactly), and no real solution is missed (checked against a slow independent root scan).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "core/geometry/p3p.h"
#include "tests/geometry/synthetic_scene.h"

namespace dub4 {
namespace {

struct P3PCase {
  Eigen::Matrix3d R;  // true camera pose: x_cam = R X + t
  Eigen::Vector3d t;
  Eigen::Vector3d bearings[3], points[3];
};

// Points in front of a randomly placed camera, within a cone of half-angle max_off_axis.
P3PCase random_case(std::mt19937& rng, double max_off_axis) {
  P3PCase c;
  c.R =
      Eigen::AngleAxisd(
          test::uniform(rng, -std::numbers::pi, std::numbers::pi),
          Eigen::Vector3d(test::uniform(rng, -1, 1), test::uniform(rng, -1, 1), test::uniform(rng, -1, 1)).normalized())
          .toRotationMatrix();
  c.t = Eigen::Vector3d(test::uniform(rng, -10, 10), test::uniform(rng, -10, 10), test::uniform(rng, -10, 10));
  for (int i = 0; i < 3; ++i) {
    const double off = max_off_axis * std::sqrt(test::uniform(rng, 0, 1)),
                 around = test::uniform(rng, 0, 2 * std::numbers::pi);
    const Eigen::Vector3d y(std::sin(off) * std::cos(around), std::sin(off) * std::sin(around), std::cos(off));
    c.bearings[i] = y;
    c.points[i] = c.R.transpose() * (test::uniform(rng, 2, 50) * y - c.t);
  }
  return c;
}

// Depths along the bearings for a pose: lambda_i = |R x_i + t|.
Eigen::Vector3d depths(const Eigen::Matrix3d& R, const Eigen::Vector3d& t, const Eigen::Vector3d points[3]) {
  return {(R * points[0] + t).norm(), (R * points[1] + t).norm(), (R * points[2] + t).norm()};
}

// Every positive solution of the three distance equations, by scanning v = l3/l1 = tan(theta) on both
// branches of u = l2/l1 and bisecting sign changes. Slow and independent of the solver's algebra.
std::vector<Eigen::Vector3d> scan_depths(const P3PCase& c) {
  const Eigen::Vector3d* x = c.points;
  Eigen::Vector3d y[3];
  for (int i = 0; i < 3; ++i) y[i] = c.bearings[i].normalized();
  const double a12 = (x[0] - x[1]).squaredNorm(), a13 = (x[0] - x[2]).squaredNorm(), a23 = (x[1] - x[2]).squaredNorm();
  const double b12 = y[0].dot(y[1]), b13 = y[0].dot(y[2]), b23 = y[1].dot(y[2]);
  // From l1^2 (1 + u^2 - 2 b12 u) = a12 and l1^2 (1 + v^2 - 2 b13 v) = a13: u as a function of v.
  auto u_of = [&](double v, int branch, double& u) {
    const double rad = b12 * b12 - 1 + a12 / a13 * (1 + v * v - 2 * b13 * v);
    if (rad < 0) return false;
    u = b12 + branch * std::sqrt(rad);
    return u > 0;
  };
  // The third equation, a12 (u^2 + v^2 - 2 b23 u v) = a23 (1 + u^2 - 2 b12 u).
  auto g = [&](double u, double v) {
    return a23 * (1 + u * u - 2 * b12 * u) - a12 * (u * u + v * v - 2 * b23 * u * v);
  };
  std::vector<Eigen::Vector3d> out;
  const int steps = 200000;
  for (int branch = -1; branch <= 1; branch += 2) {
    bool prev_ok = false;
    double prev_theta = 0, prev_g = 0;
    for (int k = 1; k < steps; ++k) {
      const double theta = 0.5 * std::numbers::pi * k / steps;
      double u;
      const bool ok = u_of(std::tan(theta), branch, u);
      const double gv = ok ? g(u, std::tan(theta)) : 0;
      if (ok && prev_ok && (gv == 0 || (gv > 0) != (prev_g > 0))) {
        double lo = prev_theta, hi = theta, g_lo = prev_g;
        bool bracket_ok = true;
        for (int it = 0; it < 80 && bracket_ok; ++it) {
          const double mid = 0.5 * (lo + hi);
          double um;
          bracket_ok = u_of(std::tan(mid), branch, um);
          const double gm = bracket_ok ? g(um, std::tan(mid)) : 0;
          if ((gm > 0) == (g_lo > 0)) {
            lo = mid;
            g_lo = gm;
          } else {
            hi = mid;
          }
        }
        double ur;
        const double v = std::tan(0.5 * (lo + hi));
        if (bracket_ok && u_of(v, branch, ur)) {
          const double l1 = std::sqrt(a12 / (1 + ur * ur - 2 * b12 * ur));
          out.emplace_back(l1, ur * l1, v * l1);
        }
      }
      prev_ok = ok;
      prev_theta = theta;
      prev_g = gv;
    }
  }
  return out;
}

TEST(P3P, TrueSolutionIsAlwaysFound) {
  std::mt19937 rng(11);
  double worst = 0;
  int total_solutions = 0;
  const int trials = 5000;
  for (int trial = 0; trial < trials; ++trial) {
    const P3PCase c = random_case(rng, trial % 2 ? 0.6 : 1.4);
    Eigen::Matrix3d R[kMaxP3PSolutions];
    Eigen::Vector3d t[kMaxP3PSolutions];
    const int n = solve_p3p(c.bearings, c.points, R, t);
    total_solutions += n;
    double best = std::numeric_limits<double>::infinity();
    for (int k = 0; k < n; ++k) best = std::fmin(best, (R[k] - c.R).norm() + (t[k] - c.t).norm());
    worst = std::fmax(worst, best);
    EXPECT_LT(best, 1e-9) << "trial " << trial << " with " << n << " solutions";
  }
  std::printf("worst pose error %.3g over %d trials, %.2f solutions on average\n", worst, trials,
              static_cast<double>(total_solutions) / trials);
}

TEST(P3P, EverySolutionReprojectsExactly) {
  std::mt19937 rng(12);
  for (int trial = 0; trial < 5000; ++trial) {
    const P3PCase c = random_case(rng, trial % 2 ? 0.6 : 1.4);
    Eigen::Matrix3d R[kMaxP3PSolutions];
    Eigen::Vector3d t[kMaxP3PSolutions];
    const int n = solve_p3p(c.bearings, c.points, R, t);
    ASSERT_GE(n, 1);
    ASSERT_LE(n, kMaxP3PSolutions);
    for (int k = 0; k < n; ++k) {
      EXPECT_LT((R[k].transpose() * R[k] - Eigen::Matrix3d::Identity()).norm(), 1e-12);
      EXPECT_GT(R[k].determinant(), 0);
      for (int i = 0; i < 3; ++i) {
        const Eigen::Vector3d p = R[k] * c.points[i] + t[k];
        EXPECT_GT(p.dot(c.bearings[i]), 0) << "behind the camera";
        EXPECT_LT(p.normalized().cross(c.bearings[i]).norm(), 1e-10) << "trial " << trial << " solution " << k;
      }
    }
  }
}

TEST(P3P, FindsEveryRealSolution) {
  std::mt19937 rng(13);
  int histogram[kMaxP3PSolutions + 1] = {};
  for (int trial = 0; trial < 300; ++trial) {
    const P3PCase c = random_case(rng, 1.4);
    Eigen::Matrix3d R[kMaxP3PSolutions];
    Eigen::Vector3d t[kMaxP3PSolutions];
    const int n = solve_p3p(c.bearings, c.points, R, t);
    ++histogram[n];
    for (const Eigen::Vector3d& expected : scan_depths(c)) {
      bool matched = false;
      for (int k = 0; k < n; ++k)
        matched = matched || (depths(R[k], t[k], c.points) - expected).norm() < 1e-6 * expected.norm();
      EXPECT_TRUE(matched) << "trial " << trial << ": missed depths " << expected.transpose();
    }
  }
  std::printf("solutions per problem: 0:%d 1:%d 2:%d 3:%d 4:%d\n", histogram[0], histogram[1], histogram[2],
              histogram[3], histogram[4]);
  EXPECT_GT(histogram[3] + histogram[4], 0) << "the scan never saw more than two solutions: weak test";
}

// The camera on the axis of an equilateral triangle (circumradius 1, height h): a degenerate pencil
// (det D1 = det D2 = 0). With b the cosine between bearings, the depths are (y, y, y) with
// y^2 = a / (2 - 2b), and, when b > 1/2, also the three rotations of (x, y, y) with x = 2 b y - y.
P3PCase symmetric_case(double h) {
  P3PCase c;
  c.R.setIdentity();
  c.t = Eigen::Vector3d(0, 0, h);
  for (int i = 0; i < 3; ++i) {
    const double a = 2 * std::numbers::pi * i / 3;
    c.points[i] = Eigen::Vector3d(std::cos(a), std::sin(a), 0);
    c.bearings[i] = (c.points[i] + c.t).normalized();
  }
  return c;
}

TEST(P3P, SymmetricConfigurationHasTheAnalyticSolutions) {
  for (double h : {0.3, 0.7, 1.0, 1.3, 2.0, 3.0, 5.0}) {
    const P3PCase c = symmetric_case(h);
    const double b = c.bearings[0].dot(c.bearings[1]), a = (c.points[0] - c.points[1]).squaredNorm();
    const double y = std::sqrt(a / (2 - 2 * b)), x = 2 * b * y - y;
    std::vector<Eigen::Vector3d> expected = {{y, y, y}};
    if (b > 0.5) expected.insert(expected.end(), {{x, y, y}, {y, x, y}, {y, y, x}});
    Eigen::Matrix3d R[kMaxP3PSolutions];
    Eigen::Vector3d t[kMaxP3PSolutions];
    const int n = solve_p3p(c.bearings, c.points, R, t);
    EXPECT_EQ(n, static_cast<int>(expected.size())) << "h = " << h;
    for (const Eigen::Vector3d& e : expected) {
      bool found = false;
      for (int k = 0; k < n; ++k) found = found || (depths(R[k], t[k], c.points) - e).norm() < 1e-9;
      EXPECT_TRUE(found) << "h = " << h << ": missed depths " << e.transpose();
    }
  }
}

// Slightly broken symmetry: nearly degenerate pencils, where a careless root choice loses solutions.
TEST(P3P, NearSymmetricConfigurationsLoseNothing) {
  std::mt19937 rng(16);
  for (double size : {1e-9, 1e-6, 1e-3, 1e-2}) {
    for (int trial = 0; trial < 20; ++trial) {
      P3PCase c = symmetric_case(trial % 2 ? 1.3 : 3.0);
      for (int i = 0; i < 3; ++i) {
        c.points[i] +=
            size * Eigen::Vector3d(test::uniform(rng, -1, 1), test::uniform(rng, -1, 1), test::uniform(rng, -1, 1));
        c.bearings[i] = (c.points[i] + c.t).normalized();
      }
      Eigen::Matrix3d R[kMaxP3PSolutions];
      Eigen::Vector3d t[kMaxP3PSolutions];
      const int n = solve_p3p(c.bearings, c.points, R, t);
      bool found_true = false;
      for (int k = 0; k < n; ++k) found_true = found_true || (R[k] - c.R).norm() + (t[k] - c.t).norm() < 1e-8;
      EXPECT_TRUE(found_true) << "size " << size << " trial " << trial;
      if (size < 1e-3) continue;  // closer to symmetry the scan cannot separate the near-double roots
      for (const Eigen::Vector3d& expected : scan_depths(c)) {
        bool matched = false;
        for (int k = 0; k < n; ++k)
          matched = matched || (depths(R[k], t[k], c.points) - expected).norm() < 1e-6 * expected.norm();
        EXPECT_TRUE(matched) << "size " << size << " trial " << trial << ": missed " << expected.transpose();
      }
    }
  }
}

// Camera centre on the cylinder through the three points, perpendicular to their plane: the true
// solution is a double root, recoverable only to about sqrt(eps), and must be reported once.
TEST(P3P, DangerCylinderDoubleRootIsReportedOnce) {
  for (double phi : {0.3, 1.0, 4.0}) {
    for (double h : {0.5, 1.0, 3.0}) {
      P3PCase c;
      const Eigen::Vector3d centre(std::cos(phi), std::sin(phi), h);
      const Eigen::Vector3d z = -centre.normalized(), x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
      c.R.row(0) = x;
      c.R.row(1) = z.cross(x);
      c.R.row(2) = z;
      c.t = -c.R * centre;
      for (int i = 0; i < 3; ++i) {
        const double a = 2 * std::numbers::pi * i / 3 + 0.2 * i * i;  // on the unit circle, not symmetric
        c.points[i] = Eigen::Vector3d(std::cos(a), std::sin(a), 0);
        c.bearings[i] = (c.R * c.points[i] + c.t).normalized();
      }
      Eigen::Matrix3d R[kMaxP3PSolutions];
      Eigen::Vector3d t[kMaxP3PSolutions];
      const int n = solve_p3p(c.bearings, c.points, R, t);
      int near_truth = 0;
      for (int k = 0; k < n; ++k) near_truth += (R[k] - c.R).norm() + (t[k] - c.t).norm() < 1e-6;
      EXPECT_EQ(near_truth, 1) << "phi " << phi << " h " << h << ": " << n << " solutions";
    }
  }
}

TEST(P3P, BearingLengthDoesNotMatter) {
  std::mt19937 rng(14);
  P3PCase c = random_case(rng, 0.6);
  for (int i = 0; i < 3; ++i) c.bearings[i] *= 0.3 + i;
  Eigen::Matrix3d R[kMaxP3PSolutions];
  Eigen::Vector3d t[kMaxP3PSolutions];
  const int n = solve_p3p(c.bearings, c.points, R, t);
  bool found = false;
  for (int k = 0; k < n; ++k) found = found || ((R[k] - c.R).norm() + (t[k] - c.t).norm() < 1e-9);
  EXPECT_TRUE(found);
}

TEST(P3P, DegenerateInputGivesNoSolution) {
  std::mt19937 rng(15);
  const P3PCase c = random_case(rng, 0.6);
  Eigen::Matrix3d R[kMaxP3PSolutions];
  Eigen::Vector3d t[kMaxP3PSolutions];

  Eigen::Vector3d collinear[3] = {c.points[0], c.points[1], 2 * c.points[1] - c.points[0]};
  EXPECT_EQ(solve_p3p(c.bearings, collinear, R, t), 0);
  Eigen::Vector3d coincident[3] = {c.points[0], c.points[0], c.points[2]};
  EXPECT_EQ(solve_p3p(c.bearings, coincident, R, t), 0);

  Eigen::Vector3d nan_bearings[3] = {c.bearings[0], c.bearings[1], c.bearings[2]};
  nan_bearings[1].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(solve_p3p(nan_bearings, c.points, R, t), 0);
  Eigen::Vector3d zero_bearing[3] = {c.bearings[0], Eigen::Vector3d::Zero(), c.bearings[2]};
  EXPECT_EQ(solve_p3p(zero_bearing, c.points, R, t), 0);
  Eigen::Vector3d inf_points[3] = {c.points[0], c.points[1], c.points[2]};
  inf_points[2].z() = std::numeric_limits<double>::infinity();
  EXPECT_EQ(solve_p3p(c.bearings, inf_points, R, t), 0);
}

}  // namespace
}  // namespace dub4
