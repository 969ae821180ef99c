// dub4-vo: runs stereo visual odometry over a log, writes the trajectory (TUM) and reports drift
// against ground truth (KITTI-style segment errors) and the per-frame time distribution.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "core/vo/visual_odometry.h"
#include "hal/camera/rectifying_source.h"
#include "firmware/config/cli_flags.h"
#include "tools/common/odometry_error.h"
#include "tools/common/png_io.h"
#include "tools/common/progress.h"

namespace {

struct Options {
  std::string log_dir, out;
  bool json = false;
  int max_frames = 0, fast_threshold = 0, per_cell = 0;  // 0: all frames / VoConfig's own
};

dub4::cli::Command command(Options& o) {
  namespace cli = dub4::cli;
  const dub4::VoConfig vo;
  return {"dub4-vo",
          "LOG",
          "runs stereo VO over the stereo log LOG; prints drift against the log's ground truth (translational %\n"
          "and deg/m over segments of 10-40 m, or 100-800 m for paths of 200 m or more) and the per-frame time\n"
          "distribution. Raw (unrectified) rigs are rectified on the way in.",
          {cli::value("--out", "FILE", "write the trajectory in TUM format (t x y z qx qy qz qw, vehicle in the first "
                                       "frame's vehicle frame)",
                      o.out),
           cli::flag("--json", "print one JSON object instead of text", o.json),
           cli::custom("--frames", "N", "process only the first N frames", "all",
                       [&o](const std::string& v, std::string& e) {
                         long long n = 0;
                         if (!cli::parse_integer(v, n) || n < 1 || n > 100000000) return e = "'" + v + "' is not a frame count >= 1", false;
                         o.max_frames = int(n);
                         return true;
                       }),
           cli::custom("--fast-threshold", "T", "FAST detector threshold", std::to_string(vo.fast.threshold),
                       [&o](const std::string& v, std::string& e) {
                         long long n = 0;
                         if (!cli::parse_integer(v, n) || n < 1 || n > 255) return e = "'" + v + "' is not in [1, 255]", false;
                         o.fast_threshold = int(n);
                         return true;
                       }),
           cli::custom("--per-cell", "K", "features kept per grid cell", std::to_string(vo.buckets.per_cell),
                       [&o](const std::string& v, std::string& e) {
                         long long n = 0;
                         if (!cli::parse_integer(v, n) || n < 1 || n > 10000) return e = "'" + v + "' is not in [1, 10000]", false;
                         o.per_cell = int(n);
                         return true;
                       })},
          [&o](const std::string& v, std::string&) {
            o.log_dir = v;
            return true;
          },
          1,
          1};
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(q * double(v.size() - 1) + 0.5))];
}

}  // namespace

static int program_main(int argc, char** argv) {
  Options opt;
  const dub4::cli::Command cmd = command(opt);
  if (dub4::cli::wants_help(argc - 1, argv + 1)) {
    std::printf("%s", dub4::cli::help(cmd).c_str());
    return 0;
  }
  if (std::string error; !dub4::cli::parse(cmd, argc - 1, argv + 1, error))
    return dub4::cli::usage_error(error, &cmd, "dub4-vo");
  const std::string& log_dir = opt.log_dir;
  const std::string& out = opt.out;
  const bool json = opt.json;
  const int max_frames = opt.max_frames, fast_threshold = opt.fast_threshold, per_cell = opt.per_cell;
  const dub4::host::PngDecoder png;
  // Raw rigs are rectified on the way in; rectified logs pass through.
  dub4::hal::RectifyingSource source;
  if (auto st = dub4::hal::RectifyingSource::open(log_dir, source, &png); !st) {
    std::fprintf(stderr, "dub4-vo: %s\n", st.message);
    return 1;
  }
  const dub4::hal::StereoLogReader& log = source.log();
  const auto& calib = source.calib();
  const int n = max_frames > 0 ? std::min(max_frames, log.frame_count()) : log.frame_count();
  const int ch = log.channels();
  std::vector<std::uint8_t> left(std::size_t(calib.width) * calib.height * ch), right(left.size());
  dub4::VoConfig cfg;
  if (fast_threshold > 0) cfg.fast.threshold = fast_threshold;
  if (per_cell > 0) cfg.buckets.per_cell = per_cell;
  dub4::VisualOdometry vo(calib, cfg);
  dub4::host::PoseList est, gt;
  Eigen::Isometry3d T_world = Eigen::Isometry3d::Identity();
  std::vector<double> ms;
  int failures = 0;
  dub4::host::ProgressReporter progress("vo " + log_dir, "frames", n);
  double sum_features = 0, sum_stereo = 0, sum_assoc = 0, sum_inliers = 0, sum_rms = 0;
  for (int i = 0; i < n; ++i) {
    if (auto st = source.read_frame(i, dub4::make_view(left.data(), calib.width, calib.height, ch),
                                 dub4::make_view(right.data(), calib.width, calib.height, ch));
        !st) {
      std::fprintf(stderr, "dub4-vo: %s\n", st.message);
      return 1;
    }
    const auto t0 = std::chrono::steady_clock::now();
    const dub4::VoResult r = vo.process(dub4::as_const(dub4::make_view(left.data(), calib.width, calib.height, ch)),
                                        dub4::as_const(dub4::make_view(right.data(), calib.width, calib.height, ch)),
                                        std::uint64_t(i));
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    sum_features += r.features;
    sum_stereo += r.stereo_matches;
    sum_assoc += r.associations;
    sum_inliers += r.inliers;
    sum_rms += r.inlier_rms_px;
    if (r.status == dub4::VoStatus::Ok) T_world = T_world * r.T_k_km1.inverse();
    else if (r.status != dub4::VoStatus::FirstFrame) ++failures;
    est.push_back(T_world);
    if (log.has_ground_truth()) gt.push_back(log.ground_truth(0).inverse() * log.ground_truth(i));
    progress.update(i + 1);
  }
  progress.finish();
  if (!out.empty()) {
    FILE* f = std::fopen(out.c_str(), "w");
    if (!f) {
      std::fprintf(stderr, "dub4-vo: %s: cannot write: %s\n", out.c_str(), std::strerror(errno));
      return 1;
    }
    for (int i = 0; i < n; ++i) {
      const Eigen::Quaterniond q(est[std::size_t(i)].linear());
      const Eigen::Vector3d t = est[std::size_t(i)].translation();
      std::fprintf(f, "%.9f %.6f %.6f %.6f %.9f %.9f %.9f %.9f\n", log.time(i), t.x(), t.y(), t.z(), q.x(), q.y(),
                   q.z(), q.w());
    }
    if (std::fclose(f) != 0) {
      std::fprintf(stderr, "dub4-vo: %s: write failed\n", out.c_str());
      return 1;
    }
  }
  dub4::host::SegmentErrors e;
  double length = 0;
  if (!gt.empty()) {
    length = dub4::host::path_length(gt);
    e = dub4::host::segment_errors(gt, est, dub4::host::default_segment_lengths(length), 1);
  }
  // The first frame only initialises; timing statistics are over the frames that estimate motion.
  std::vector<double> timed(ms.begin() + (ms.size() > 1 ? 1 : 0), ms.end());
  const double med = percentile(timed, 0.5), p99 = percentile(timed, 0.99);
  if (json) {
    std::printf("{\"log\": \"%s\", \"frames\": %d, \"failures\": %d, \"path_length_m\": %.3f, \"segments\": %d, "
                "\"translational_error_pct\": %.4f, \"rotational_error_deg_per_m\": %.6f, \"frame_ms_median\": %.3f, "
                "\"frame_ms_p99\": %.3f, \"segment_lengths_m\": [",
                log_dir.c_str(), n, failures, length, e.segments, e.translational_pct, e.rotational_deg_per_m, med, p99);
    for (std::size_t k = 0; k < e.lengths.size(); ++k) std::printf("%s%.0f", k ? ", " : "", e.lengths[k]);
    std::printf("], \"translational_error_pct_by_length\": [");
    for (std::size_t k = 0; k < e.lengths.size(); ++k) std::printf("%s%.4f", k ? ", " : "", e.t_pct_by_length[k]);
    std::printf("]}\n");
  } else {
    std::printf("%s: %d frames, %d VO failures, path %.1f m\n", log_dir.c_str(), n, failures, length);
    if (!gt.empty()) {
      std::printf("drift over %d segments: %.3f %% translation, %.5f deg/m rotation\n", e.segments,
                  e.translational_pct, e.rotational_deg_per_m);
      for (std::size_t k = 0; k < e.lengths.size(); ++k)
        if (e.segments_by_length[k])
          std::printf("  %4.0f m: %.3f %%  %.5f deg/m  (%d segments)\n", e.lengths[k], e.t_pct_by_length[k],
                      e.r_deg_per_m_by_length[k], e.segments_by_length[k]);
    } else {
      std::printf("no ground truth: drift not measured\n");
    }
    std::printf("per frame: %.0f features, %.0f stereo matches, %.0f associations, %.0f inliers, %.2f px rms\n",
                sum_features / n, sum_stereo / n, sum_assoc / n, sum_inliers / n, sum_rms / n);
    std::printf("frame time: median %.2f ms, p99 %.2f ms, max %.2f ms\n", med, p99, percentile(timed, 1.0));
  }
  return 0;
}

// Any exception is an error message and exit status 70, never an abort (issue 14).
int main(int argc, char** argv) { return dub4::cli::guarded_main("dub4-vo", argc, argv, program_main); }
