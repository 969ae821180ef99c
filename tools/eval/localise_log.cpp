#include "tools/eval/localise_log.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>

#include "core/localise/open_loop.h"
#include "firmware/journal/pod_journal.h"
#include "firmware/pipeline/frame_pipeline.h"
#include "firmware/pod/journal_recorder.h"
#include "hal/camera/rectifying_source.h"
#include "mapstore/journal_merge.h"
#include "tools/common/png_io.h"
#include "tools/eval/global_accuracy.h"

namespace dub4::eval {
namespace {

using mapstore::Result;

// The log an experience was recorded from, for its ground truth: a built experience names its log
// directory; one this evaluation's pod journal brought home names the journal's pod, which the
// evaluation calls "dub4-eval:LOG" (mapstore/journal_merge: "pod ID journal UUID experience N").
constexpr const char* kEvalPod = "dub4-eval:";
std::string log_of(const std::string& source) {
  const std::string pod = std::string("pod ") + kEvalPod;
  if (source.rfind(pod, 0) != 0) return source.substr(0, source.find('#'));
  const std::size_t end = source.rfind(" journal ");
  return end == std::string::npos || end < pod.size() ? source : source.substr(pod.size(), end - pod.size());
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(p * double(v.size() - 1) + 0.5))];
}

std::string journal_scratch_path() {
  static int serial = 0;
  const std::filesystem::path dir = std::filesystem::temp_directory_path();
  return (dir / ("dub4-eval-" + std::to_string(::getpid()) + "-" + std::to_string(serial++) + ".journal")).string();
}

void remove_journal(const std::string& p) {
  std::error_code ec;
  for (const char* s : {"", "-wal", "-shm", "-journal"}) std::filesystem::remove(p + s, ec);
}

}  // namespace

Result node_ground_truth(const mapstore::MapDb& db, std::vector<Eigen::Isometry3d>& out,
                         std::vector<std::int64_t>& node_experience) {
  std::vector<mapstore::ExperienceInfo> exps;
  std::vector<mapstore::NodeInfo> nodes;
  if (auto r = db.experiences(exps); !r) return r;
  if (auto r = db.nodes(nodes); !r) return r;
  std::map<std::int64_t, std::unique_ptr<hal::StereoLogReader>> logs;
  for (const auto& e : exps) {
    const std::string dir = log_of(e.source);
    auto log = std::make_unique<hal::StereoLogReader>();
    if (auto st = hal::StereoLogReader::open(dir, *log); !st || !log->has_ground_truth())
      return Result::error("ground truth of experience " + std::to_string(e.id) + " (" + dir + "): " +
                           (st ? "the log has none" : st.message));
    logs[e.id] = std::move(log);
  }
  out.clear();
  node_experience.clear();
  for (const auto& n : nodes) {
    const hal::StereoLogReader& log = *logs.at(n.experience);
    int lo = 0, hi = log.frame_count() - 1;
    while (lo < hi) {  // the frame whose time is the node's
      const int mid = (lo + hi) / 2;
      if (log.time(mid) < n.timestamp - 1e-6) lo = mid + 1;
      else hi = mid;
    }
    if (std::fabs(log.time(lo) - n.timestamp) > 1e-6) return Result::error("node " + std::to_string(n.id) + ": no frame at its time");
    out.push_back(log.ground_truth(lo));
    node_experience.push_back(n.experience);
  }
  return {};
}

pipeline::PipelineConfig pipeline_config(const EvalSettings& set, int channels) {
  pipeline::PipelineConfig pc = set.pod.pipeline;
  pc.localiser.policy = set.policy;
  pc.pool.threads = set.np;
  pc.pool.max_rounds = set.nr;
  pc.camera_channels = channels;
  return pc;
}

runtime::FrameClock eval_clock(const EvalSettings& set) {
  return set.unbounded ? runtime::FrameClock::virtual_clock(1e-3, 0)  // a 1000 s frame: every round runs
                       : runtime::FrameClock::virtual_clock(set.pod.rate_hz > 0 ? set.pod.rate_hz : 16.0, set.pod.publish_margin_ms);
}

Result localise_log(mapstore::MapDb& db, const std::string& bundle_path, const std::string& log_dir,
                    const EvalSettings& set, TraverseResult& res, double* new_metres) {
  const host::PngDecoder png;
  hal::RectifyingSource src;
  if (auto st = hal::RectifyingSource::open(log_dir, src, &png); !st) return Result::error(st.message);
  if (!src.log().has_ground_truth()) return Result::error(log_dir + ": no ground truth to evaluate against");
  const StereoCalib& c = src.calib();
  pipeline::FramePipeline pipe(c, pipeline_config(set, src.channels()));
  if (auto st = pipe.open_map(bundle_path.c_str()); !st) return Result::error(st.message);
  const mapstore::MapBundle& bundle = pipe.bundle();
  std::vector<Eigen::Isometry3d> T_world_node;
  std::vector<std::int64_t> node_experience;
  if (auto r = node_ground_truth(db, T_world_node, node_experience); !r) return r;
  if (T_world_node.size() != bundle.header().node_count) return Result::error("the bundle is not an export of this map");
  GlobalReference reference;
  if (auto r = GlobalReference::build(node_experience, bundle.graph(), T_world_node, set.reference_experience, reference); !r)
    return r;
  if (!pipe.start(set.start_node)) return Result::error("start node outside the map");

  // The pod's journal: what it learns on this drive, merged into the host map afterwards.
  const bool learn = set.experiences || set.record_paths;
  std::unique_ptr<journal::PodJournal> journal;
  std::unique_ptr<pod::JournalRecorder> recorder;
  std::string journal_path;
  if (learn) {
    journal::JournalCapacity jc = set.pod.journal_capacity;
    jc.max_landmarks_per_node = std::max(jc.max_landmarks_per_node, pipe.cues().capacity());
    journal = std::make_unique<journal::PodJournal>(jc);
    journal_path = journal_scratch_path();
    remove_journal(journal_path);
    if (auto st = journal->open(journal_path, bundle.header().map_revision, c, kEvalPod + log_dir); !st)
      return Result::error("journal " + journal_path + ": " + st.message);
    // Paths only: every failed stretch is bridged, none becomes an experience.
    const double min_m = set.experiences ? set.pod.min_experience_m : std::numeric_limits<double>::infinity();
    recorder = std::make_unique<pod::JournalRecorder>(*journal, bundle, min_m, pipe.cues().capacity());
  }
  const runtime::FrameClock clock = eval_clock(set);

  const int ch = src.channels();
  std::vector<std::uint8_t> l(std::size_t(c.width) * c.height * ch), r(l.size());
  res = TraverseResult{};
  res.name = (log_dir.back() == '/' ? std::filesystem::path(log_dir).parent_path() : std::filesystem::path(log_dir)).filename().string();
  res.condition = src.log().meta().condition;
  res.policy = ranking_policy_name(set.policy);
  res.np = set.np;
  res.nr = set.nr;
  AccuracyScorer scorer(reference);
  OpenLoopStretches open_loop;
  long long inliers_by_cue[kFeatureTypeCount] = {};  // summed over the localised frames
  constexpr int kMatchStatusCount = int(MatchStatus::TooFewInliers) + 1;
  int failures[kMatchStatusCount] = {};
  std::vector<double> latency;
  int handed_over = 0;
  for (int i = 0; i < src.frame_count(); ++i) {
    const ImageU8 lv = make_view(l.data(), c.width, c.height, ch), rv = make_view(r.data(), c.width, c.height, ch);
    if (auto st = src.read_frame(i, lv, rv); !st) return Result::error(st.message);
    const auto t0 = runtime::Clock::now();
    const pipeline::FrameOutput& fo = pipe.process(as_const(lv), as_const(rv), std::uint64_t(i), clock, t0);
    if (recorder) {
      recorder->frame(src.log().time(i), fo, pipe.features());
      // The pod's writer keeps up at 16 Hz; replayed faster, wait for it whenever an experience was
      // handed over (and now and then for path edges), so its capacity limits act as on the pod and
      // the journal's content does not depend on thread timing.
      if (recorder->experiences_handed_over() != handed_over || i % 256 == 255) {
        handed_over = recorder->experiences_handed_over();
        journal->flush();
      }
    }
    latency.push_back(std::chrono::duration<double, std::milli>(runtime::Clock::now() - t0).count());
    const LocaliserOutput& out = fo.loc.out;
    // Scoring only, after the frame was decided: ground truth never reaches the pipeline.
    const Eigen::Isometry3d& gt = src.log().ground_truth(i);
    scorer.frame(gt, T_world_node[out.node], out.node, out.T_node_robot);
    const double step = i > 0 ? (gt.translation() - src.log().ground_truth(i - 1).translation()).norm() : 0;
    open_loop.frame(step, out.localised);
    res.localised_frames += out.localised;
    if (out.localised)
      for (int t = 0; t < kFeatureTypeCount; ++t) inliers_by_cue[t] += out.inliers_by_type[t];
    else if (out.attempts - out.unavailable > 0)
      ++failures[std::min(int(out.best_failure), kMatchStatusCount - 1)];
    res.attempts += out.attempts;
    res.deadline_frames += fo.loc.rounds.deadline_missed();
    res.x.push_back(gt.translation().x());
    res.y.push_back(gt.translation().y());
    res.localised.push_back(out.localised ? 1 : 0);
    if (set.progress) set.progress(i + 1, src.frame_count());
  }
  open_loop.finish();
  res.frames = src.frame_count();
  for (int s = 0; s < kMatchStatusCount; ++s)
    if (failures[s]) res.failures.emplace_back(match_status_name(MatchStatus(s)), failures[s]);
  for (int t = 0; t < kFeatureTypeCount; ++t)
    if (t < kPointCueCount ? pipe.cues().active(FeatureType(t)) : pipe.patches_active()) {
      res.cues.push_back(feature_type_name(FeatureType(t)));
      res.mean_inliers_by_cue.push_back(res.localised_frames ? double(inliers_by_cue[t]) / res.localised_frames : 0.0);
    }
  res.length_m = open_loop.driven_m();
  res.open_loop_m = open_loop.stretches();
  scorer.finish(res);
  res.p_fail_5m = p_fail(res, 5);
  res.p_fail_20m = p_fail(res, 20);
  res.latency_ms_median = percentile(latency, 0.5);
  res.latency_ms_p99 = percentile(latency, 0.99);
  if (new_metres) *new_metres = 0;
  if (!learn) return {};

  recorder->finish();  // a traverse that ends off the map still keeps its stretch
  journal->close();
  const auto jc = journal->counters();
  if (jc.write_errors > 0) {
    char why[256];
    journal->last_error(why, sizeof why);
    remove_journal(journal_path);
    return Result::error("journal " + journal_path + ": " + why);
  }
  res.experiences_dropped = int(jc.experiences_dropped);
  const mapstore::MergeReport m = mapstore::merge_journal(db, journal_path);
  remove_journal(journal_path);
  if (!m.ok()) return Result::error("merge of the eval's journal: " + m.message);
  res.new_experiences = m.experiences;
  if (new_metres) *new_metres = recorder->metres_handed_over();
  return {};
}

}  // namespace dub4::eval
