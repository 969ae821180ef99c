// Peer benchmark (optional target, -DDUB4_PEER_BENCH=ON): our front end and pose estimation against
// OpenCV features2d / calib3d and Ceres, in one run. The peers are linked into this program only.
//
//  1. Features, one gray image: ours = blur + detect_fast + bucket_keypoints + compute_brief; OpenCV =
//     FastFeatureDetector (same threshold, same tested pixels, non-max suppression) + the N strongest
//     corners (KeyPointsFilter::retainBest, N = our keypoint count) + ORB::compute with one pyramid
//     level. Median of 200 interleaved runs each.
//  2. Pose accuracy: 200 seeded synthetic trials, 300 points, 0.7 px noise, 30 % wrong matches. Ours =
//     ransac_pose + solve_pose on its inliers; OpenCV = solvePnPRansac(P3P) + solvePnPRefineLM on its
//     inliers, same threshold, iteration cap and confidence.
//  3. Gauss-Newton speed: solve_pose against ceres::Solve with the same Huber cost on one problem,
//     and both final costs evaluated here by one formula.
// Prints a human-readable report and, last, one JSON object on a line of its own.
// Usage: bench_peers [image.pgm|image.ppm|synthetic]; without an argument it uses
// .cache/logs/overcast-300m-s1/left/000100.ppm under the source tree if present, else the synthetic image.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <ceres/version.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

#include "core/common/fixed_vector.h"
#include "core/features/brief.h"
#include "core/features/fast.h"
#include "core/features/grid_bucketing.h"
#include "core/geometry/association.h"
#include "core/geometry/camera.h"
#include "core/geometry/euler.h"
#include "core/geometry/pose_solver.h"
#include "core/geometry/ransac_pose.h"
#include "core/geometry/robust_pose.h"
#include "core/image/blur.h"
#include "core/image/grayscale.h"

#ifndef DUB4_SOURCE_DIR
#define DUB4_SOURCE_DIR "."
#endif

namespace {

using Clock = std::chrono::steady_clock;
constexpr double kDegree = std::numbers::pi / 180;

double micros_since(Clock::time_point t0) { return std::chrono::duration<double, std::micro>(Clock::now() - t0).count(); }

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

double mean(const std::vector<double>& v) {
  return v.empty() ? NAN : std::accumulate(v.begin(), v.end(), 0.0) / double(v.size());
}

// ---------------------------------------------------------------------------------------------
// Images

struct Image {
  int width = 0, height = 0, channels = 0;
  std::vector<std::uint8_t> pixels;
};

// Binary PGM (P5) or PPM (P6) with maxval 255; '#' comments are allowed in the header.
bool read_pnm(const std::string& path, Image& img) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::string magic;
  in >> magic;
  if (magic != "P5" && magic != "P6") return false;
  int header[3] = {0, 0, 0};
  for (int n = 0; n < 3;) {
    in >> std::ws;
    if (!in) return false;
    if (in.peek() == '#') {
      std::string comment;
      std::getline(in, comment);
      continue;
    }
    if (!(in >> header[n++])) return false;
  }
  if (header[0] <= 0 || header[1] <= 0 || header[2] != 255) return false;
  in.get();  // exactly one whitespace byte separates the header from the raster
  img.width = header[0];
  img.height = header[1];
  img.channels = magic == "P6" ? 3 : 1;
  img.pixels.resize(std::size_t(img.width) * std::size_t(img.height) * std::size_t(img.channels));
  in.read(reinterpret_cast<char*>(img.pixels.data()), std::streamsize(img.pixels.size()));
  return bool(in);
}

bool file_exists(const std::string& path) { return bool(std::ifstream(path, std::ios::binary)); }

// Gray texture: a smooth gradient, overlapping flat rectangles (corners and edges) and noise.
Image synthetic_gray(int width, int height) {
  Image img{width, height, 1, std::vector<std::uint8_t>(std::size_t(width) * std::size_t(height))};
  std::mt19937 rng(11);
  std::vector<int> v(img.pixels.size());
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) v[std::size_t(y) * std::size_t(width) + std::size_t(x)] = 50 + (3 * x + 2 * y) % 90;
  for (int r = 0; r < 1200; ++r) {
    const int w = 3 + int(rng() % 36), h = 3 + int(rng() % 36);
    const int x0 = int(rng() % unsigned(width - w)), y0 = int(rng() % unsigned(height - h));
    const int level = int(rng() % 256);
    for (int y = y0; y < y0 + h; ++y)
      for (int x = x0; x < x0 + w; ++x) v[std::size_t(y) * std::size_t(width) + std::size_t(x)] = level;
  }
  for (std::size_t i = 0; i < v.size(); ++i) img.pixels[i] = std::uint8_t(std::clamp(v[i] + int(rng() % 7) - 3, 0, 255));
  return img;
}

// ---------------------------------------------------------------------------------------------
// Geometry helpers

// Camera axes (x right, y down, z forward) from vehicle axes (X forward, Y right, Z down).
Eigen::Matrix3d camera_from_vehicle_axes() {
  Eigen::Matrix3d R;
  R << 0, 1, 0,  // camera x = vehicle Y
      0, 0, 1,   // camera y = vehicle Z
      1, 0, 0;   // camera z = vehicle X
  return R;
}

dub4::MonoCamera peer_camera() {
  dub4::MonoCamera cam;
  cam.fx = cam.fy = 492.8;
  cam.cx = 319.5;
  cam.cy = 239.5;
  cam.T_camera_vehicle = Eigen::Isometry3d::Identity();
  cam.T_camera_vehicle.linear() = camera_from_vehicle_axes();
  return cam;
}

double uniform(std::mt19937_64& rng, double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); }

Eigen::Isometry3d pose_from_delta(double dx, double dy, double dz, double roll, double pitch, double yaw) {
  dub4::PoseDelta d;
  d << dx, dy, dz, roll, pitch, yaw;
  return dub4::transform_from_delta(d);
}

// `count` landmarks (Euclidean, w = 1) in the reference frame, seen by the live camera at uniform
// random pixels and depths; Gaussian pixel noise; `outliers` of them (random indices) get a uniform
// random pixel instead (a wrong match). is_outlier receives the flags.
std::vector<dub4::Association> make_problem(std::mt19937_64& rng, const dub4::MonoCamera& cam,
                                            const Eigen::Isometry3d& T_live_ref, int count, double noise_px,
                                            int outliers, double min_depth, double max_depth,
                                            std::vector<std::uint8_t>* is_outlier) {
  const double width = 640, height = 480;
  const Eigen::Isometry3d T_ref_camera = (cam.T_camera_vehicle * T_live_ref).inverse();
  std::normal_distribution<double> noise(0, noise_px);
  std::vector<dub4::Association> a(static_cast<std::size_t>(count));
  for (dub4::Association& s : a) {
    const Eigen::Vector2d uv(uniform(rng, -0.5, width - 0.5), uniform(rng, -0.5, height - 0.5));
    const Eigen::Vector3d ray((uv.x() - cam.cx) / cam.fx, (uv.y() - cam.cy) / cam.fy, 1);
    s.X << T_ref_camera * (uniform(rng, min_depth, max_depth) * ray), 1;
    s.uv = uv + Eigen::Vector2d(noise(rng), noise(rng));
  }
  std::vector<int> order(a.size());
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), rng);
  std::vector<std::uint8_t> flags(a.size(), 0);
  for (int i = 0; i < outliers && i < count; ++i) {
    dub4::Association& s = a[std::size_t(order[std::size_t(i)])];
    s.uv = Eigen::Vector2d(uniform(rng, -0.5, width - 0.5), uniform(rng, -0.5, height - 0.5));
    flags[std::size_t(order[std::size_t(i)])] = 1;
  }
  if (is_outlier) *is_outlier = flags;
  return a;
}

double rotation_error_deg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a * b.transpose()).angle() / kDegree;
}

// The one cost formula both final poses are scored with, written here independently of the solver:
// sum over associations of rho(r), r = |e| / sigma the Mahalanobis error norm, Huber in the 1/2 r^2
// form with threshold c = k / sigma:  rho(r) = r^2 / 2 for r <= c, else c (r - c / 2). This is what
// PoseSolution::cost holds (pose_solver.h) and what Ceres minimises with HuberLoss(c) on e / sigma
// (Ceres' cost is 1/2 sum rho_ceres(|f|^2), rho_ceres(s) = 2 c sqrt(s) - c^2 above c^2).
double huber_cost(const std::vector<dub4::Association>& a, const dub4::MonoCamera& cam, const Eigen::Isometry3d& T,
                  double k_px, double sigma_px, int* not_projected) {
  const Eigen::Isometry3d T_camera_ref = cam.T_camera_vehicle * T;
  const double c = k_px / sigma_px;
  double cost = 0;
  int skipped = 0;
  for (const dub4::Association& s : a) {
    const Eigen::Vector3d p = T_camera_ref.linear() * s.X.head<3>() + T_camera_ref.translation() * s.X[3];
    if (!(p.z() > 0)) {
      ++skipped;
      continue;
    }
    const Eigen::Vector2d h(cam.fx * p.x() / p.z() + cam.cx, cam.fy * p.y() / p.z() + cam.cy);
    const double r = (s.uv - h).norm() / sigma_px;
    cost += r <= c ? 0.5 * r * r : c * (r - 0.5 * c);
  }
  if (not_projected) *not_projected = skipped;
  return cost;
}

// Ceres residual: f = (uv - h(T X)) / sigma with T_live_ref = [R(angle-axis) | t], parameters
// pose = [angle-axis (3), t (3)], X in the reference frame (homogeneous w), h as in pose_solver.h.
struct ReprojectionResidual {
  ReprojectionResidual(const dub4::Association& a, const dub4::MonoCamera& cam, double inv_sigma)
      : u(a.uv.x()), v(a.uv.y()), inv_sigma(inv_sigma), cam(cam) {
    for (int i = 0; i < 4; ++i) X[i] = a.X[i];
  }
  template <typename T>
  bool operator()(const T* pose, T* residual) const {
    const T point[3] = {T(X[0]), T(X[1]), T(X[2])};
    T q[3];
    ceres::AngleAxisRotatePoint(pose, point, q);
    for (int i = 0; i < 3; ++i) q[i] += pose[3 + i] * X[3];  // live vehicle frame
    const Eigen::Matrix3d& R = cam.T_camera_vehicle.linear();
    const Eigen::Vector3d& t = cam.T_camera_vehicle.translation();
    T p[3];
    for (int r = 0; r < 3; ++r) p[r] = R(r, 0) * q[0] + R(r, 1) * q[1] + R(r, 2) * q[2] + t[r] * X[3];
    residual[0] = (u - (cam.fx * p[0] / p[2] + cam.cx)) * inv_sigma;
    residual[1] = (v - (cam.fy * p[1] / p[2] + cam.cy)) * inv_sigma;
    return true;
  }
  double u, v, inv_sigma;
  double X[4];
  dub4::MonoCamera cam;
};

void pose_to_params(const Eigen::Isometry3d& T, double params[6]) {
  const Eigen::Matrix3d R = T.linear();
  ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(R.data()), params);
  for (int i = 0; i < 3; ++i) params[3 + i] = T.translation()[i];
}

Eigen::Isometry3d params_to_pose(const double params[6]) {
  Eigen::Matrix3d R;
  ceres::AngleAxisToRotationMatrix(params, ceres::ColumnMajorAdapter3x3(R.data()));
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = Eigen::Vector3d(params[3], params[4], params[5]);
  return T;
}

Eigen::Isometry3d pose_from_cv(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = R.at<double>(r, c);
    T.translation()[r] = tvec.at<double>(r);
  }
  return T;
}

std::string json_escape(const std::string& in) {
  std::string out;
  for (const char c : in) {
    if (c == '"' || c == '\\') out += '\\';
    if (static_cast<unsigned char>(c) >= 0x20) out += c;
  }
  return out;
}

const char* status_name(dub4::SolveStatus s) {
  switch (s) {
    case dub4::SolveStatus::Converged: return "Converged";
    case dub4::SolveStatus::MaxIterations: return "MaxIterations";
    case dub4::SolveStatus::TooFewAssociations: return "TooFewAssociations";
    case dub4::SolveStatus::Degenerate: return "Degenerate";
    case dub4::SolveStatus::NotFinite: return "NotFinite";
  }
  return "?";
}

}  // namespace

int main(int argc, char** argv) {
  using namespace dub4;
  // Our code is single-threaded; so is every peer call timed here.
  cv::setNumThreads(1);
  std::printf("bench_peers: OpenCV %s (threads %d), Ceres %s\n", CV_VERSION, cv::getNumThreads(), CERES_VERSION_STRING);

  // ============================================================================================
  // 1. Features
  Image input;
  std::string source;
  const std::string default_image = std::string(DUB4_SOURCE_DIR) + "/.cache/logs/overcast-300m-s1/left/000100.ppm";
  if (argc > 1 && std::string(argv[1]) == "synthetic") {
    source = "synthetic";
    input = synthetic_gray(640, 480);
  } else if (argc > 1) {
    source = argv[1];
    if (!read_pnm(source, input)) {
      std::fprintf(stderr, "cannot read %s (binary PGM/PPM, maxval 255)\n", argv[1]);
      return 2;
    }
  } else if (file_exists(default_image) && read_pnm(default_image, input)) {
    source = default_image;
  } else {
    source = "synthetic";
    input = synthetic_gray(640, 480);
  }
  const int w = input.width, h = input.height;
  if (w != 640 || h != 480) std::printf("note: image is %dx%d, not 640x480\n", w, h);
  std::vector<std::uint8_t> gray(std::size_t(w) * std::size_t(h));
  const ImageU8 gray_view = make_view(gray.data(), w, h);
  const ConstImageU8 in_view{input.pixels.data(), w, h, input.channels, std::ptrdiff_t(w) * input.channels};
  if (input.channels == 3 ? !rgb_to_gray(in_view, gray_view) : !copy_gray(in_view, gray_view)) {
    std::fprintf(stderr, "gray conversion failed\n");
    return 2;
  }

  // Ours: the configuration of bench_features (FAST 20 with NMS, 12x8 grid of 14, binomial r = 2).
  const FastConfig fast;
  const BucketConfig grid{12, 8, 14};
  const BlurConfig smoothing{BlurKernel::binomial, 2};
  std::vector<std::uint8_t> smooth(gray.size()), score(gray.size());
  std::vector<std::uint16_t> blur_scratch(blur_scratch_size(w));
  BoundedVector<Keypoint> raw(40000), kept(std::size_t(grid.cols * grid.rows * grid.per_cell));
  std::vector<Descriptor256> descriptors(kept.capacity());
  std::vector<std::uint8_t> valid(kept.capacity());
  const BriefPattern pattern = make_brief_pattern();
  const ImageU8 smooth_view = make_view(smooth.data(), w, h), score_view = make_view(score.data(), w, h);
  std::size_t ours_found = 0, ours_described = 0;
  auto run_ours = [&] {
    blur(as_const(gray_view), smooth_view, smoothing, blur_scratch);
    ours_found = detect_fast(as_const(gray_view), fast, score_view, raw);
    bucket_keypoints(raw, w, h, grid, kept);
    ours_described = compute_brief(as_const(smooth_view), kept, pattern, descriptors, valid);
  };
  run_ours();
  const int N = int(ours_described);

  // OpenCV. Our detector tests only pixels at least `border` from the edge; OpenCV's FAST has no
  // border option and tests from 3 px, so it runs on the ROI whose 3-px-inset interior is exactly
  // our tested area (same work, same corners up to the score and NMS definitions), and the corners
  // are shifted back. ORB: one level, edge threshold = our border so that it drops none of them,
  // 31-px patch like our BRIEF; ORB::compute blurs (7x7 Gaussian) inside, as we blur for BRIEF.
  const cv::Mat cv_gray(h, w, CV_8UC1, gray.data());
  const int roi_inset = fast.border - 3;
  const cv::Mat cv_roi = cv_gray(cv::Rect(roi_inset, roi_inset, w - 2 * roi_inset, h - 2 * roi_inset));
  const cv::Ptr<cv::FastFeatureDetector> cv_fast =
      cv::FastFeatureDetector::create(fast.threshold, fast.nonmax, cv::FastFeatureDetector::TYPE_9_16);
  const cv::Ptr<cv::ORB> cv_orb = cv::ORB::create(std::max(N, 1), 1.2f, 1, fast.border, 0, 2, cv::ORB::FAST_SCORE, 31,
                                                   fast.threshold);
  std::vector<cv::KeyPoint> cv_kps;
  cv::Mat cv_desc;
  std::size_t cv_found = 0, cv_retained_with_ties = 0;
  auto run_opencv = [&] {
    cv_fast->detect(cv_roi, cv_kps);
    cv_found = cv_kps.size();
    for (cv::KeyPoint& k : cv_kps) k.pt += cv::Point2f(float(roi_inset), float(roi_inset));
    cv::KeyPointsFilter::retainBest(cv_kps, N);
    // retainBest also keeps every corner tied with the N-th response (FAST scores are integers, so
    // ties are common); after its nth_element the first N are a valid N-best set.
    cv_retained_with_ties = cv_kps.size();
    if (cv_kps.size() > std::size_t(N)) cv_kps.resize(std::size_t(N));
    cv_orb->compute(cv_gray, cv_kps, cv_desc);
  };
  run_opencv();

  const int feature_runs = 200;
  std::vector<double> ours_ms, cv_ms;
  for (int i = 0; i < 5; ++i) {  // warm up both
    run_ours();
    run_opencv();
  }
  for (int i = 0; i < feature_runs; ++i) {  // interleaved: both see the same machine state
    auto t0 = Clock::now();
    run_ours();
    ours_ms.push_back(micros_since(t0) / 1000);
    t0 = Clock::now();
    run_opencv();
    cv_ms.push_back(micros_since(t0) / 1000);
  }
  const double feat_ours_ms = median(ours_ms), feat_cv_ms = median(cv_ms);
  const double feat_ratio = feat_ours_ms / feat_cv_ms;
  const int cv_described = cv_desc.rows;

  // The stages alone (information only; the comparison above is end to end).
  std::vector<double> t_blur, t_fast, t_bucket, t_brief, t_cvfast, t_cvorb;
  BoundedVector<Keypoint> raw_copy(raw.capacity());
  std::vector<cv::KeyPoint> cv_copy;
  for (int i = 0; i < feature_runs; ++i) {
    auto t0 = Clock::now();
    blur(as_const(gray_view), smooth_view, smoothing, blur_scratch);
    t_blur.push_back(micros_since(t0) / 1000);
    t0 = Clock::now();
    detect_fast(as_const(gray_view), fast, score_view, raw);
    t_fast.push_back(micros_since(t0) / 1000);
    t0 = Clock::now();
    bucket_keypoints(raw, w, h, grid, kept);
    t_bucket.push_back(micros_since(t0) / 1000);
    t0 = Clock::now();
    compute_brief(as_const(smooth_view), kept, pattern, descriptors, valid);
    t_brief.push_back(micros_since(t0) / 1000);
    t0 = Clock::now();
    cv_fast->detect(cv_roi, cv_kps);
    t_cvfast.push_back(micros_since(t0) / 1000);
    for (cv::KeyPoint& k : cv_kps) k.pt += cv::Point2f(float(roi_inset), float(roi_inset));
    cv::KeyPointsFilter::retainBest(cv_kps, N);
    if (cv_kps.size() > std::size_t(N)) cv_kps.resize(std::size_t(N));
    t0 = Clock::now();
    cv_orb->compute(cv_gray, cv_kps, cv_desc);
    t_cvorb.push_back(micros_since(t0) / 1000);
  }

  std::printf("\n1. Features: %s, %dx%d, %d channel(s) -> gray; FAST-9 threshold %d, border %d, nonmax %d\n",
              source.c_str(), w, h, input.channels, fast.threshold, fast.border, int(fast.nonmax));
  std::printf("  ours    blur+FAST+bucket(%dx%d/%d)+BRIEF-256  median %7.3f ms  (%zu corners, %d described)\n",
              grid.cols, grid.rows, grid.per_cell, feat_ours_ms, ours_found, N);
  std::printf("  OpenCV  FAST+retainBest(%d)+ORB-256 (1 level)   median %7.3f ms  (%zu corners, %zu with ties, %d described)\n",
              N, feat_cv_ms, cv_found, cv_retained_with_ties, cv_described);
  std::printf("  ratio ours/OpenCV %.3f  (target <= 1.5)  %s\n", feat_ratio, feat_ratio <= 1.5 ? "PASS" : "MISS");
  std::printf("  stages: ours blur %.3f, FAST %.3f, bucket %.3f, BRIEF %.3f ms; OpenCV FAST %.3f, ORB compute %.3f ms\n",
              median(t_blur), median(t_fast), median(t_bucket), median(t_brief), median(t_cvfast), median(t_cvorb));
  if (cv_described != N) std::printf("  WARNING: keypoint counts differ (%d vs %d)\n", cv_described, N);

  // ============================================================================================
  // 2. Pose accuracy
  const MonoCamera cam = peer_camera();
  const int trials = 200, points = 300, outliers = 90;
  const double noise_px = 0.7;
  RansacConfig ransac_cfg;  // 2 px, 0.999, 300 samples
  const SolverConfig solver_cfg;
  const cv::Matx33d K(cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
  std::vector<double> ours_rot, ours_trans, cv_rot, cv_trans, ours_us, cv_us;
  // Diagnostics (not part of the comparison): where a gap between the two comes from.
  //  reselect: ours, then inliers re-selected over all associations at the refined pose (RANSAC
  //            threshold) and solved again, as solvePnPRansac re-selects after its non-minimal refit;
  //  lm_ours:  OpenCV's solvePnPRefineLM (least squares) on our RANSAC inliers from our RANSAC pose;
  //  oracle:   solve_pose on exactly the true inliers, from the truth.
  std::vector<double> resel_rot, resel_trans, lm_rot, lm_trans, oracle_rot, oracle_trans;
  SolverConfig select_only = solver_cfg;
  select_only.max_iterations = 0;
  select_only.inlier_threshold_px = ransac_cfg.inlier_threshold_px;
  int ours_fail = 0, cv_fail = 0;
  double ours_inl = 0, cv_inl = 0, ours_samples = 0;
  int true_kept = 0;  // true inliers inside our RANSAC inlier sets, summed
  std::mt19937_64 rng(20240613);
  RobustPoseEstimator robust(2 * points);
  for (int trial = 0; trial < trials; ++trial) {
    const Eigen::Isometry3d truth =
        pose_from_delta(uniform(rng, -1.5, 1.5), uniform(rng, -0.3, 0.3), uniform(rng, -0.2, 0.2),
                        uniform(rng, -2, 2) * kDegree, uniform(rng, -2, 2) * kDegree, uniform(rng, -10, 10) * kDegree);
    std::vector<std::uint8_t> is_outlier;
    const std::vector<Association> a = make_problem(rng, cam, truth, points, noise_px, outliers, 3, 60, &is_outlier);
    const int n = int(a.size());

    // Ours.
    std::vector<std::uint8_t> mask(a.size());
    std::vector<Association> inl;
    inl.reserve(a.size());
    auto t0 = Clock::now();
    bool robust_ok = false;
    const PoseSolution sol =
        robust.estimate(a.data(), n, cam, ransac_cfg, solver_cfg, std::uint64_t(trial), nullptr, robust_ok);
    ours_us.push_back(micros_since(t0));
    // RANSAC alone again, outside the timing, for the diagnostics below.
    const RansacResult ransac = ransac_pose(a.data(), n, cam, ransac_cfg, std::uint64_t(trial), mask.data());
    for (int i = 0; i < n; ++i)
      if (mask[std::size_t(i)]) inl.push_back(a[std::size_t(i)]);
    const bool ours_ok = robust_ok && (sol.status == SolveStatus::Converged || sol.status == SolveStatus::MaxIterations);
    ours_fail += !ours_ok;
    ours_inl += ransac.inliers;
    ours_samples += ransac.iterations;
    // A failed trial keeps whatever pose came out, so its error counts.
    const Eigen::Isometry3d ours_T = ours_ok ? sol.T_live_ref : ransac.T_live_ref;
    ours_rot.push_back(rotation_error_deg(ours_T.linear(), truth.linear()));
    ours_trans.push_back((ours_T.translation() - truth.translation()).norm());

    {  // diagnostics
      std::vector<std::uint8_t> m2(a.size());
      const PoseSolution check = solve_pose(a.data(), n, cam, ours_T, select_only, m2.data());
      std::vector<Association> sel, truly;
      std::vector<cv::Point3d> obj_ours;
      std::vector<cv::Point2d> img_ours;
      for (std::size_t i = 0; i < a.size(); ++i) {
        if (m2[i]) sel.push_back(a[i]);
        if (!is_outlier[i]) truly.push_back(a[i]);
        true_kept += mask[i] && !is_outlier[i];
        if (mask[i]) {
          const Eigen::Vector3d X = a[i].X.head<3>() / a[i].X[3];
          obj_ours.emplace_back(X.x(), X.y(), X.z());
          img_ours.emplace_back(a[i].uv.x(), a[i].uv.y());
        }
      }
      const PoseSolution re = solve_pose(sel.data(), int(sel.size()), cam, check.T_live_ref, solver_cfg, nullptr);
      resel_rot.push_back(rotation_error_deg(re.T_live_ref.linear(), truth.linear()));
      resel_trans.push_back((re.T_live_ref.translation() - truth.translation()).norm());
      const PoseSolution orc = solve_pose(truly.data(), int(truly.size()), cam, truth, solver_cfg, nullptr);
      oracle_rot.push_back(rotation_error_deg(orc.T_live_ref.linear(), truth.linear()));
      oracle_trans.push_back((orc.T_live_ref.translation() - truth.translation()).norm());
      const Eigen::Isometry3d T0 = cam.T_camera_vehicle * ransac.T_live_ref;
      const Eigen::AngleAxisd aa0(T0.linear());
      cv::Mat rv = (cv::Mat_<double>(3, 1) << aa0.angle() * aa0.axis().x(), aa0.angle() * aa0.axis().y(),
                    aa0.angle() * aa0.axis().z());
      cv::Mat tv = (cv::Mat_<double>(3, 1) << T0.translation().x(), T0.translation().y(), T0.translation().z());
      if (obj_ours.size() >= 4) cv::solvePnPRefineLM(obj_ours, img_ours, K, cv::noArray(), rv, tv);
      const Eigen::Isometry3d lm_T = cam.T_camera_vehicle.inverse() * pose_from_cv(rv, tv);
      lm_rot.push_back(rotation_error_deg(lm_T.linear(), truth.linear()));
      lm_trans.push_back((lm_T.translation() - truth.translation()).norm());
    }

    // OpenCV: its pose maps world (our reference frame) straight to the camera, so its truth is
    // T_camera_ref = T_camera_vehicle * T_live_ref. (The rotation angle and translation-error norm
    // are the same in either frame, as T_camera_vehicle here is a pure rotation.)
    const Eigen::Isometry3d truth_cam = cam.T_camera_vehicle * truth;
    std::vector<cv::Point3d> object(a.size());
    std::vector<cv::Point2d> image(a.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      const Eigen::Vector3d X = a[i].X.head<3>() / a[i].X[3];
      object[i] = cv::Point3d(X.x(), X.y(), X.z());
      image[i] = cv::Point2d(a[i].uv.x(), a[i].uv.y());
    }
    cv::Mat rvec, tvec;
    std::vector<int> cv_inliers;
    t0 = Clock::now();
    bool cv_ok = cv::solvePnPRansac(object, image, K, cv::noArray(), rvec, tvec, false, ransac_cfg.max_iterations,
                                    float(ransac_cfg.inlier_threshold_px), ransac_cfg.confidence, cv_inliers,
                                    cv::SOLVEPNP_P3P);
    if (cv_ok && cv_inliers.size() >= 4) {
      std::vector<cv::Point3d> obj_in;
      std::vector<cv::Point2d> img_in;
      for (int i : cv_inliers) {
        obj_in.push_back(object[std::size_t(i)]);
        img_in.push_back(image[std::size_t(i)]);
      }
      cv::solvePnPRefineLM(obj_in, img_in, K, cv::noArray(), rvec, tvec);
    } else {
      cv_ok = false;
    }
    cv_us.push_back(micros_since(t0));
    cv_fail += !cv_ok;
    cv_inl += double(cv_inliers.size());
    if (rvec.empty() || tvec.empty()) {
      cv_rot.push_back(180);
      cv_trans.push_back(truth_cam.translation().norm());
    } else {
      const Eigen::Isometry3d cv_T = pose_from_cv(rvec, tvec);
      cv_rot.push_back(rotation_error_deg(cv_T.linear(), truth_cam.linear()));
      cv_trans.push_back((cv_T.translation() - truth_cam.translation()).norm());
    }
  }
  const double pose_ours_rot_med = median(ours_rot), pose_ours_rot_mean = mean(ours_rot);
  const double pose_ours_tr_med = median(ours_trans), pose_ours_tr_mean = mean(ours_trans);
  const double pose_cv_rot_med = median(cv_rot), pose_cv_rot_mean = mean(cv_rot);
  const double pose_cv_tr_med = median(cv_trans), pose_cv_tr_mean = mean(cv_trans);
  const bool pose_pass = pose_ours_rot_med <= pose_cv_rot_med && pose_ours_tr_med <= pose_cv_tr_med &&
                         pose_ours_rot_mean <= pose_cv_rot_mean && pose_ours_tr_mean <= pose_cv_tr_mean;
  std::printf("\n2. Pose accuracy: %d trials, %d points at 3-60 m, %.1f px noise, %d %% outliers; fx=fy=%.1f\n", trials,
              points, noise_px, 100 * outliers / points, cam.fx);
  std::printf("  RANSAC threshold %.1f px, cap %d, confidence %.3f\n", ransac_cfg.inlier_threshold_px,
              ransac_cfg.max_iterations, ransac_cfg.confidence);
  std::printf("  %-34s rot median %.4f mean %.4f deg; trans median %.4f mean %.4f m; %d failed; %.1f inliers; %.0f us\n",
              "ours (RobustPoseEstimator: ransac_pose, solve_pose, re-select, solve_pose)", pose_ours_rot_med, pose_ours_rot_mean, pose_ours_tr_med,
              pose_ours_tr_mean, ours_fail, ours_inl / trials, median(ours_us));
  std::printf("  %-34s rot median %.4f mean %.4f deg; trans median %.4f mean %.4f m; %d failed; %.1f inliers; %.0f us\n",
              "OpenCV (PnPRansac P3P + RefineLM)", pose_cv_rot_med, pose_cv_rot_mean, pose_cv_tr_med, pose_cv_tr_mean,
              cv_fail, cv_inl / trials, median(cv_us));
  std::printf("  ours at least as accurate (medians and means): %s\n", pose_pass ? "PASS" : "MISS");
  std::printf("  diagnostics: our RANSAC drew %.1f 3-point samples on average (OpenCV's P3P RANSAC draws 4-point\n"
              "    samples and does not report its count); %.1f of our %.1f inliers are true ones (of %d)\n",
              ours_samples / trials, double(true_kept) / trials, ours_inl / trials, points - outliers);
  std::printf("  rot median/mean deg, trans median/mean m:\n");
  std::printf("    ours + reselect + solve_pose       %.4f %.4f; %.4f %.4f\n", median(resel_rot), mean(resel_rot),
              median(resel_trans), mean(resel_trans));
  std::printf("    OpenCV RefineLM on our inliers     %.4f %.4f; %.4f %.4f\n", median(lm_rot), mean(lm_rot),
              median(lm_trans), mean(lm_trans));
  std::printf("    solve_pose on the true inliers     %.4f %.4f; %.4f %.4f\n", median(oracle_rot), mean(oracle_rot),
              median(oracle_trans), mean(oracle_trans));

  // ============================================================================================
  // 3. Gauss-Newton speed against Ceres
  std::mt19937_64 rng3(77);
  const Eigen::Isometry3d truth3 = pose_from_delta(1.2, -0.2, 0.05, 0.5 * kDegree, -1.0 * kDegree, 4.0 * kDegree);
  const std::vector<Association> a3 = make_problem(rng3, cam, truth3, 300, noise_px, 15, 3, 60, nullptr);
  const int n3 = int(a3.size());
  const double u3 = 1 / std::sqrt(3.0);  // offset 5 cm along (1,-1,1), 1 degree about (1,-1,1)
  const Eigen::Isometry3d offset3 = pose_from_delta(0.05 * u3, -0.05 * u3, 0.05 * u3, kDegree * u3, -kDegree * u3, kDegree * u3);
  const Eigen::Isometry3d start3 = offset3 * truth3;
  SolverConfig gn_cfg;
  gn_cfg.sigma_px[int(FeatureType::BriefGray)] = noise_px;  // the true noise: costs in Mahalanobis units
  const double k3 = gn_cfg.huber_k[int(FeatureType::BriefGray)], sigma3 = gn_cfg.sigma_px[int(FeatureType::BriefGray)];
  const int gn_runs = 1000;

  // Ceres: the problem is built once (its construction is timed separately), the parameters reset to
  // the start before every Solve. Ours and Ceres alternate so that both see the same machine state.
  ceres::HuberLoss huber(k3 / sigma3);
  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;  // one loss shared by all blocks
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = gn_cfg.max_iterations;
  options.function_tolerance = 1e-12;
  options.num_threads = 1;
  options.minimizer_progress_to_stdout = false;
  options.logging_type = ceres::SILENT;
  double params[6];
  ceres::Problem problem(problem_options);
  for (const Association& s : a3)
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<ReprojectionResidual, 2, 6>(new ReprojectionResidual(s, cam, 1 / sigma3)),
        &huber, params);
  ceres::Solver::Summary summary;
  PoseSolution gn;
  std::vector<double> gn_us, ceres_us, ceres_build_us;
  for (int i = 0; i < 10; ++i) {  // warm up both
    gn = solve_pose(a3.data(), n3, cam, start3, gn_cfg, nullptr);
    pose_to_params(start3, params);
    ceres::Solve(options, &problem, &summary);
  }
  for (int i = 0; i < gn_runs; ++i) {
    auto t0 = Clock::now();
    gn = solve_pose(a3.data(), n3, cam, start3, gn_cfg, nullptr);
    gn_us.push_back(micros_since(t0));
    pose_to_params(start3, params);
    t0 = Clock::now();
    ceres::Solve(options, &problem, &summary);
    ceres_us.push_back(micros_since(t0));
  }
  const Eigen::Isometry3d ceres_T = params_to_pose(params);
  for (int i = 0; i < 200; ++i) {  // build + solve, for reference
    double local[6];
    pose_to_params(start3, local);
    const auto t0 = Clock::now();
    ceres::Problem p(problem_options);
    for (const Association& s : a3)
      p.AddResidualBlock(new ceres::AutoDiffCostFunction<ReprojectionResidual, 2, 6>(
                             new ReprojectionResidual(s, cam, 1 / sigma3)),
                         &huber, local);
    ceres::Solver::Summary sm;
    ceres::Solve(options, &p, &sm);
    ceres_build_us.push_back(micros_since(t0));
  }

  int np_ours = 0, np_ceres = 0, np_start = 0;
  const double cost_start = huber_cost(a3, cam, start3, k3, sigma3, &np_start);
  const double cost_ours = huber_cost(a3, cam, gn.T_live_ref, k3, sigma3, &np_ours);
  const double cost_ceres = huber_cost(a3, cam, ceres_T, k3, sigma3, &np_ceres);
  const double cost_rel = std::abs(cost_ours - cost_ceres) / std::abs(cost_ceres);
  const double gn_med = median(gn_us), ceres_med = median(ceres_us), ceres_build_med = median(ceres_build_us);
  const double speed_ratio = ceres_med / gn_med;
  const double pose_diff_mm = 1000 * (gn.T_live_ref.translation() - ceres_T.translation()).norm();
  const double pose_diff_deg = rotation_error_deg(gn.T_live_ref.linear(), ceres_T.linear());
  std::printf("\n3. Gauss-Newton vs Ceres: %d points, %.1f px noise, 15 outliers (5 %%), start 5 cm / 1 deg off;\n",
              n3, noise_px);
  std::printf("  Huber k = %.2f px, sigma = %.2f px; max %d iterations; Ceres DENSE_QR, angle-axis + t, autodiff, 1 thread\n",
              k3, sigma3, gn_cfg.max_iterations);
  std::printf("  ours   solve_pose   median %8.1f us  (%s, %d iterations, solver cost %.9g)\n", gn_med,
              status_name(gn.status), gn.iterations, gn.cost);
  std::printf("  Ceres  Solve        median %8.1f us  (%s, %d iterations, final_cost %.9g); build + Solve %.1f us\n",
              ceres_med, summary.termination_type == ceres::CONVERGENCE ? "CONVERGENCE" : "NO_CONVERGENCE",
              int(summary.iterations.size()) - 1, summary.final_cost, ceres_build_med);
  std::printf("  speed ratio Ceres/ours %.1fx (target >= 10)  %s\n", speed_ratio, speed_ratio >= 10 ? "PASS" : "MISS");
  std::printf("  Huber cost (one formula): start %.9g, ours %.12g, Ceres %.12g; relative difference %.3g (target <= 1e-6)  %s\n",
              cost_start, cost_ours, cost_ceres, cost_rel, cost_rel <= 1e-6 ? "PASS" : "MISS");
  std::printf("  final poses differ by %.4f mm / %.6f deg; points not projecting: ours %d, Ceres %d\n", pose_diff_mm,
              pose_diff_deg, np_ours, np_ceres);
  std::printf("  Ceres termination: %s\n", summary.message.c_str());
  std::printf("  Ceres breakdown (last Solve, us): preprocessor %.1f, minimizer %.1f (residual evals %d, jacobian evals %d: "
              "%.1f; linear solver %.1f), postprocessor %.1f\n",
              1e6 * summary.preprocessor_time_in_seconds, 1e6 * summary.minimizer_time_in_seconds,
              summary.num_residual_evaluations, summary.num_jacobian_evaluations,
              1e6 * (summary.residual_evaluation_time_in_seconds + summary.jacobian_evaluation_time_in_seconds),
              1e6 * summary.linear_solver_time_in_seconds, 1e6 * summary.postprocessor_time_in_seconds);
  std::printf("  ours per linearisation (%d passes over the points): %.1f us\n", gn.iterations + 1,
              gn_med / (gn.iterations + 1));

  // ============================================================================================
  std::printf(
      "{\"features\":{\"image\":\"%s\",\"width\":%d,\"height\":%d,\"fast_threshold\":%d,\"keypoints\":%d,"
      "\"opencv_keypoints\":%d,\"ours_corners\":%zu,\"opencv_corners\":%zu,\"runs\":%d,\"ours_ms\":%.4f,"
      "\"opencv_ms\":%.4f,\"ratio\":%.4f,\"target_ratio_max\":1.5,\"pass\":%s},"
      "\"pose_accuracy\":{\"trials\":%d,\"points\":%d,\"noise_px\":%.2f,\"outlier_fraction\":%.2f,"
      "\"ours\":{\"rot_deg_median\":%.6f,\"rot_deg_mean\":%.6f,\"trans_m_median\":%.6f,\"trans_m_mean\":%.6f,"
      "\"failures\":%d,\"median_us\":%.1f},"
      "\"opencv\":{\"rot_deg_median\":%.6f,\"rot_deg_mean\":%.6f,\"trans_m_median\":%.6f,\"trans_m_mean\":%.6f,"
      "\"failures\":%d,\"median_us\":%.1f},\"pass\":%s},"
      "\"gauss_newton\":{\"points\":%d,\"runs\":%d,\"ours_us\":%.2f,\"ceres_us\":%.2f,\"ceres_build_solve_us\":%.2f,"
      "\"speed_ratio\":%.3f,\"target_ratio_min\":10,\"ours_iterations\":%d,\"ceres_iterations\":%d,"
      "\"cost_start\":%.12g,\"cost_ours\":%.12g,\"cost_ceres\":%.12g,\"cost_rel_diff\":%.4g,\"target_cost_rel_max\":1e-6,"
      "\"speed_pass\":%s,\"cost_pass\":%s}}\n",
      json_escape(source).c_str(), w, h, fast.threshold, N, cv_described, ours_found, cv_found, feature_runs, feat_ours_ms,
      feat_cv_ms, feat_ratio, feat_ratio <= 1.5 ? "true" : "false", trials, points, noise_px,
      double(outliers) / points, pose_ours_rot_med, pose_ours_rot_mean, pose_ours_tr_med, pose_ours_tr_mean, ours_fail,
      median(ours_us), pose_cv_rot_med, pose_cv_rot_mean, pose_cv_tr_med, pose_cv_tr_mean, cv_fail, median(cv_us),
      pose_pass ? "true" : "false", n3, gn_runs, gn_med, ceres_med, ceres_build_med, speed_ratio, gn.iterations,
      int(summary.iterations.size()) - 1, cost_start, cost_ours, cost_ceres, cost_rel,
      speed_ratio >= 10 ? "true" : "false", cost_rel <= 1e-6 ? "true" : "false");
  return 0;
}
