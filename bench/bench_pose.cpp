// Pose estimation speed and accuracy on one synthetic problem: 300 associations, 1 px noise, 20 %
// wrong matches. Times, as medians over the runs: Gauss-Newton + Huber alone (from 10 cm / 2 degrees
// off, all associations); RANSAC + Gauss-Newton on the RANSAC inliers (thesis §2.2); and that followed
// by re-selecting inliers over all associations at the solver's threshold and solving again, which
// removes the bias of inliers chosen by a minimal-sample model. Usage: bench_pose [runs].
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <random>
#include <vector>

#include "core/geometry/p3p.h"
#include "core/geometry/pose_solver.h"
#include "core/geometry/ransac_pose.h"
#include "tests/geometry/synthetic_scene.h"

namespace {

using Clock = std::chrono::steady_clock;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double micros_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  using namespace dub4;
  const int runs = argc > 1 ? std::atoi(argv[1]) : 1000;
  constexpr double kDegree = std::numbers::pi / 180;
  std::mt19937 rng(2024);
  const MonoCamera cam = test::test_camera();
  PoseDelta truth_delta;
  truth_delta << 1.8, -0.4, 0.1, 0.01, -0.02, 0.2;
  const Eigen::Isometry3d truth = transform_from_delta(truth_delta);
  test::SceneOptions o;
  o.count = 300;
  o.noise_px = 1.0;
  std::vector<Association> a = test::make_scene(rng, cam, truth, o);
  test::make_outliers(rng, a, 240);
  const int n = static_cast<int>(a.size());
  PoseDelta offset;
  offset << 0.06, -0.06, 0.05, 1.2 * kDegree, -1.1 * kDegree, 1.0 * kDegree;  // 10 cm, 2 degrees
  const Eigen::Isometry3d start = transform_from_delta(offset) * truth;
  const SolverConfig solver_cfg;
  const RansacConfig ransac_cfg;

  SolverConfig no_steps = solver_cfg;  // evaluation only: inlier mask at a given pose
  no_steps.max_iterations = 0;
  std::vector<double> gn_us, ransac_us, total_us, reselect_us, p3p_ns;
  std::vector<std::uint8_t> mask(a.size());
  std::vector<Association> inliers(a.size());
  PoseSolution gn, refined, reselected;
  RansacResult ransac;
  double ransac_iterations = 0;
  for (int run = 0; run < runs; ++run) {
    auto t0 = Clock::now();
    gn = solve_pose(a.data(), n, cam, start, solver_cfg, nullptr);
    gn_us.push_back(micros_since(t0));

    t0 = Clock::now();
    ransac = ransac_pose(a.data(), n, cam, ransac_cfg, static_cast<std::uint64_t>(run), mask.data());
    ransac_us.push_back(micros_since(t0));
    int m = 0;
    for (int i = 0; i < n; ++i)
      if (mask[i]) inliers[m++] = a[i];
    refined = solve_pose(inliers.data(), m, cam, ransac.T_live_ref, solver_cfg, nullptr);
    total_us.push_back(micros_since(t0));
    ransac_iterations += ransac.iterations;

    // Re-select: which associations agree with the refined pose (solve_pose's mask), then solve again.
    const PoseSolution check = solve_pose(a.data(), n, cam, refined.T_live_ref, no_steps, mask.data());
    m = 0;
    for (int i = 0; i < n; ++i)
      if (mask[i]) inliers[m++] = a[i];
    reselected = solve_pose(inliers.data(), m, cam, check.T_live_ref, solver_cfg, nullptr);
    reselect_us.push_back(micros_since(t0));
  }
  // P3P alone on many different triples (the RANSAC inner step).
  Eigen::Matrix3d R[kMaxP3PSolutions];
  Eigen::Vector3d t[kMaxP3PSolutions];
  long solutions = 0;
  for (int run = 0; run < runs; ++run) {
    Eigen::Vector3d bearings[3], points[3];
    for (int k = 0; k < 3; ++k) {
      const Association& s = a[(run * 3 + k * 7) % 240];
      bearings[k] = Eigen::Vector3d((s.uv.x() - cam.cx) / cam.fx, (s.uv.y() - cam.cy) / cam.fy, 1);
      points[k] = s.X.head<3>() / s.X[3];
    }
    const auto t0 = Clock::now();
    solutions += solve_p3p(bearings, points, R, t);
    p3p_ns.push_back(1000 * micros_since(t0));
  }

  auto report = [&](const char* name, const PoseSolution& s) {
    std::printf("  %-23s status %d, %2d iterations, cost %.2f, %d inliers (rms %.3f px), error %.2f mm / %.4f deg\n",
                name, static_cast<int>(s.status), s.iterations, s.cost, s.inliers, s.inlier_rms_px,
                1000 * test::translation_error(s.T_live_ref, truth),
                test::rotation_error(s.T_live_ref, truth) / kDegree);
  };
  std::printf("pose problem: %d associations (60 wrong), 1 px noise, %d runs\n", n, runs);
  std::printf("  GN alone              median %8.1f us\n", median(gn_us));
  std::printf("  RANSAC                median %8.1f us (%.1f iterations on average, %d inliers)\n", median(ransac_us),
              ransac_iterations / runs, ransac.inliers);
  std::printf("  RANSAC + GN           median %8.1f us\n", median(total_us));
  std::printf("  ... + reselect + GN   median %8.1f us\n", median(reselect_us));
  std::printf("  P3P                   median %8.0f ns (%.2f solutions on average)\n", median(p3p_ns),
              static_cast<double>(solutions) / runs);
  report("GN alone (all 300):", gn);
  report("RANSAC + GN (inliers):", refined);
  report("... + reselect + GN:", reselected);
  const Eigen::Matrix<double, 6, 1> sigma = reselected.covariance.diagonal().cwiseSqrt();
  std::printf("  predicted sigma: %.2f %.2f %.2f mm, %.4f %.4f %.4f deg\n", 1000 * sigma[0], 1000 * sigma[1],
              1000 * sigma[2], sigma[3] / kDegree, sigma[4] / kDegree, sigma[5] / kDegree);
  return 0;
}
