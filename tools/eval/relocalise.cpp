#include "tools/eval/relocalise.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "core/common/splitmix64.h"
#include "firmware/pipeline/frame_pipeline.h"
#include "hal/camera/rectifying_source.h"
#include "tools/common/png_io.h"

namespace dub4::eval {
namespace {

using mapstore::Result;

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string name_of(const std::string& dir) {
  const std::filesystem::path p(dir);
  return (dir.back() == '/' ? p.parent_path() : p).filename().string();
}

// One log's source, pipeline and scoring, reused by every trial on that log.
struct LogRun {
  hal::RectifyingSource src;
  std::unique_ptr<pipeline::FramePipeline> pipe;
  std::vector<std::uint8_t> l, r;
  std::uint64_t frame_serial = 0;  // the pipeline's frame index: increases over trials (seeds RANSAC)
};

}  // namespace

Result relocalise_logs(mapstore::MapDb& db, const std::string& bundle_path, const std::vector<std::string>& logs,
                       const RelocaliseSettings& set, std::vector<RelocaliseTrial>& trials, RelocaliseSummary& sum) {
  trials.clear();
  sum = RelocaliseSummary{};
  if (logs.empty()) return Result::error("no logs");
  const host::PngDecoder png;
  std::vector<Eigen::Isometry3d> T_world_node;
  std::vector<std::int64_t> node_experience;
  if (auto r = node_ground_truth(db, T_world_node, node_experience); !r) return r;
  std::vector<std::unique_ptr<LogRun>> runs;
  for (const std::string& dir : logs) {
    auto run = std::make_unique<LogRun>();
    if (auto st = hal::RectifyingSource::open(dir, run->src, &png); !st) return Result::error(st.message);
    if (!run->src.log().has_ground_truth()) return Result::error(dir + ": no ground truth to score against");
    const StereoCalib& c = run->src.calib();
    run->pipe = std::make_unique<pipeline::FramePipeline>(c, pipeline_config(set.eval, run->src.channels()));
    if (auto st = run->pipe->open_map(bundle_path.c_str()); !st) return Result::error(st.message);
    if (T_world_node.size() != run->pipe->bundle().header().node_count)
      return Result::error("the bundle is not an export of this map");
    if (!run->pipe->localiser().has_place_recognition())
      return Result::error("the map has no place recognition (no vocabulary): export it from a map built with one");
    run->l.resize(std::size_t(c.width) * c.height * run->src.channels());
    run->r.resize(run->l.size());
    runs.push_back(std::move(run));
  }
  const runtime::FrameClock clock = eval_clock(set.eval);
  const double rate = set.eval.pod.rate_hz > 0 ? set.eval.pod.rate_hz : 16.0;
  const int window = int(std::lround(set.window_s * rate)), track = int(std::lround(set.track_s * rate)),
            cover = int(std::lround(set.cover_s * rate));
  std::vector<double> fix_times, recover_times;
  int covers_left = set.cover_trials;
  for (int t = 0; t < set.trials; ++t) {
    LogRun& run = *runs[std::size_t(t) % runs.size()];
    const int n_frames = run.src.frame_count();
    if (n_frames <= window + 1) return Result::error(logs[std::size_t(t) % runs.size()] + ": shorter than the trial window");
    RelocaliseTrial tr;
    tr.log = name_of(logs[std::size_t(t) % runs.size()]);
    // Start frames from the seed (not from the truth): uniform over where a whole window fits.
    SplitMix64 rng(set.seed * 0x9E3779B97F4A7C15ull + std::uint64_t(t));
    tr.start_frame = rng.below(n_frames - window);
    pipeline::FramePipeline& pipe = *run.pipe;
    pipe.restart(-1);  // VO forgets its last frame; the localiser has no pose: place recognition only
    const StereoCalib& c = run.src.calib();
    const int ch = run.src.channels();
    const ImageU8 lv = make_view(run.l.data(), c.width, c.height, ch), rv = make_view(run.r.data(), c.width, c.height, ch);
    // Runs frame i (blank: the camera covered); returns the output.
    auto step = [&](int i, bool blank, Result& err) -> const LocaliserOutput* {
      if (blank) {
        std::fill(run.l.begin(), run.l.end(), std::uint8_t(0));
        std::fill(run.r.begin(), run.r.end(), std::uint8_t(0));
      } else if (auto st = run.src.read_frame(i, lv, rv); !st) {
        err = Result::error(st.message);
        return nullptr;
      }
      return &pipe.process(as_const(lv), as_const(rv), run.frame_serial++, clock, runtime::Clock::now()).loc.out;
    };
    // Scoring only: the fix's pose in the world through its node's own ground truth.
    auto error_of = [&](const LocaliserOutput& o, int i) {
      const Eigen::Isometry3d est = T_world_node[o.node] * o.T_node_robot;
      return (est.translation() - run.src.log().ground_truth(i).translation()).norm();
    };
    Result err;
    int i = tr.start_frame, fix_frame = -1;
    for (; i < tr.start_frame + window && i < n_frames; ++i) {
      const LocaliserOutput* o = step(i, false, err);
      if (!o) return err;
      if (!o->localised) continue;
      tr.fixed = true;
      tr.time_to_fix_s = run.src.log().time(i) - run.src.log().time(tr.start_frame);
      tr.fix_error_m = error_of(*o, i);
      tr.wrong_place = tr.fix_error_m > set.wrong_place_m;
      fix_frame = i;
      break;
    }
    ++sum.trials;
    if (tr.fixed && !tr.wrong_place) {
      ++sum.fixed_correct;
      fix_times.push_back(tr.time_to_fix_s);
    }
    sum.wrong_place += tr.wrong_place ? 1 : 0;
    // The forced loss: track, cover, uncover, and wait for a correct fix.
    if (covers_left > 0 && tr.fixed && !tr.wrong_place && fix_frame + track + cover + window < n_frames) {
      --covers_left;
      tr.covered = true;
      for (i = fix_frame + 1; i <= fix_frame + track; ++i)
        if (!step(i, false, err)) return err;
      for (; i <= fix_frame + track + cover; ++i)
        if (!step(i, true, err)) return err;
      tr.lost_under_cover = pipe.localiser().state() == LocaliserState::Lost;
      const int uncovered = i;
      for (; i < uncovered + window; ++i) {
        const LocaliserOutput* o = step(i, false, err);
        if (!o) return err;
        if (!o->localised) continue;
        const double e = error_of(*o, i);
        if (e > set.wrong_place_m) {  // a fix in the wrong place: counted, and the trial goes on
          tr.recover_wrong_place = true;
          continue;
        }
        tr.recovered = true;
        tr.time_to_recover_s = run.src.log().time(i) - run.src.log().time(uncovered);
        tr.recover_error_m = e;
        break;
      }
      ++sum.cover_trials;
      sum.recovered += tr.recovered ? 1 : 0;
      sum.recover_wrong_place += tr.recover_wrong_place ? 1 : 0;
      sum.lost_under_cover += tr.lost_under_cover ? 1 : 0;
      if (tr.recovered) recover_times.push_back(tr.time_to_recover_s);
    }
    std::fprintf(stderr, "trial %d: %s from frame %d: ", t, tr.log.c_str(), tr.start_frame);
    if (tr.fixed)
      std::fprintf(stderr, "%s after %.2f s, %.2f m from the truth", tr.wrong_place ? "WRONG-PLACE fix" : "fix",
                   tr.time_to_fix_s, tr.fix_error_m);
    else
      std::fprintf(stderr, "no fix in %.0f s", set.window_s);
    if (tr.covered) {
      std::fprintf(stderr, "; covered %.0f s (%s): ", set.cover_s, tr.lost_under_cover ? "lost" : "not lost");
      if (tr.recovered) std::fprintf(stderr, "found again after %.2f s, %.2f m", tr.time_to_recover_s, tr.recover_error_m);
      else std::fprintf(stderr, "not found again in %.0f s", set.window_s);
      if (tr.recover_wrong_place) std::fprintf(stderr, " (a wrong-place fix on the way)");
    }
    std::fprintf(stderr, "\n");
    trials.push_back(tr);
  }
  sum.fraction_correct = sum.trials ? double(sum.fixed_correct) / sum.trials : 0;
  sum.median_time_to_fix_s = median(fix_times);
  sum.fraction_recovered = sum.cover_trials ? double(sum.recovered) / sum.cover_trials : 0;
  sum.median_time_to_recover_s = median(recover_times);
  return {};
}

std::string relocalise_json(const std::vector<RelocaliseTrial>& trials, const RelocaliseSummary& s) {
  std::string out;
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "{\"trials\": %d, \"fixed_correct\": %d, \"fraction_correct\": %.4f, \"median_time_to_fix_s\": %.3f, "
                "\"wrong_place\": %d, \"cover_trials\": %d, \"recovered\": %d, \"fraction_recovered\": %.4f, "
                "\"median_time_to_recover_s\": %.3f, \"recover_wrong_place\": %d, \"lost_under_cover\": %d, \"per_trial\": [",
                s.trials, s.fixed_correct, s.fraction_correct, s.median_time_to_fix_s, s.wrong_place, s.cover_trials,
                s.recovered, s.fraction_recovered, s.median_time_to_recover_s, s.recover_wrong_place, s.lost_under_cover);
  out += buf;
  for (std::size_t k = 0; k < trials.size(); ++k) {
    const RelocaliseTrial& t = trials[k];
    std::snprintf(buf, sizeof buf,
                  "%s{\"log\": \"%s\", \"start_frame\": %d, \"fixed\": %s, \"time_to_fix_s\": %.3f, \"fix_error_m\": %.3f, "
                  "\"wrong_place\": %s, \"covered\": %s, \"recovered\": %s, \"time_to_recover_s\": %.3f, "
                  "\"recover_error_m\": %.3f, \"recover_wrong_place\": %s, \"lost_under_cover\": %s}",
                  k ? ", " : "", t.log.c_str(), t.start_frame, t.fixed ? "true" : "false", t.time_to_fix_s, t.fix_error_m,
                  t.wrong_place ? "true" : "false", t.covered ? "true" : "false", t.recovered ? "true" : "false",
                  t.time_to_recover_s, t.recover_error_m, t.recover_wrong_place ? "true" : "false",
                  t.lost_under_cover ? "true" : "false");
    out += buf;
  }
  out += "]}";
  return out;
}

}  // namespace dub4::eval
