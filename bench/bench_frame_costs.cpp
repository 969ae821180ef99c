// The virtual clock's cost model (firmware/runtime/frame_clock.h), measured: a log is localised through
// the pod's pipeline against an exported map, and on the side every frame's VO and every attempt the
// localiser ran are timed again, alone, on this core. Prints the per-frame VO time, the point cues'
// extraction time (the cues other than VO's BRIEF-gray), the attempt times, least-squares fits
// attempt_us = a + b * n_live + c * n_landmarks and cues_us = a + b * cue_features, and how the model
// compares. With a map that carries a vocabulary it also times place recognition on every frame (the
// live SURF words, the FAB-MAP query) and each attempt again with no prior (a recognised place's
// verification, whole-frame matching), for place_query_us, place_per_descriptor_us and attempt_global_us.
//   bench_frame_costs MAP.dub4map LOG [max_frames]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include <Eigen/Dense>

#include "core/localise/node_matcher.h"
#include "core/place/fabmap.h"
#include "core/place/vocabulary.h"
#include "core/vo/visual_odometry.h"
#include "firmware/pipeline/frame_pipeline.h"
#include "firmware/pod/run_pod.h"
#include "hal/camera/rectifying_source.h"

using namespace dub4;
using Clock = std::chrono::steady_clock;

namespace {

double us_since(Clock::time_point t0) { return std::chrono::duration<double, std::micro>(Clock::now() - t0).count(); }

double pct(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(p * double(v.size() - 1) + 0.5))];
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: bench_frame_costs MAP.dub4map LOG [max_frames]\n");
    return 2;
  }
  const int max_frames = argc > 3 ? std::atoi(argv[3]) : 1 << 30;
  hal::RectifyingSource src;
  if (auto st = hal::RectifyingSource::open(argv[2], src); !st) {
    std::fprintf(stderr, "bench_frame_costs: %s\n", st.message);
    return 1;
  }
  const StereoCalib& c = src.calib();
  const pod::PodOptions po = pod::default_options();
  pipeline::PipelineConfig pc = po.pipeline;
  pc.pool.threads = 1;  // attempts inline: nothing else runs while they are timed
  pipeline::FramePipeline pipe(c, pc);
  if (auto st = pipe.open_map(argv[1]); !st) {
    std::fprintf(stderr, "bench_frame_costs: %s\n", st.message);
    return 1;
  }
  pipe.start(0);  // seeded: the attempts timed are the tracking ones
  VisualOdometry vo(c, pc.vo);
  PointCues cues(c, pc.cues, src.channels());
  int extra_cues = 0;
  for (int t = 1; t < kPointCueCount; ++t) extra_cues += cues.active(FeatureType(t)) ? 1 : 0;
  std::vector<double> cue_us, cue_model;
  std::vector<Eigen::Vector2d> cue_rows;  // 1, cue features
  NodeMatcher matcher(left_camera(c), c.width, c.height, pc.localiser.max_live, pc.localiser.max_landmarks);
  const runtime::FrameClock clock = runtime::FrameClock::virtual_clock(po.rate_hz > 0 ? po.rate_hz : 16, po.publish_margin_ms);
  const int ch = src.channels();
  std::vector<std::uint8_t> l(std::size_t(c.width) * c.height * ch), r(l.size());
  std::vector<double> vo_us, att_us, att_model;
  std::vector<int> vo_features;
  std::vector<Eigen::Vector3d> rows;  // 1, n_live, n_landmarks
  // Place recognition.
  VocabularyView vocab;
  PlaceIndexView places;
  const bool have_places = pipe.bundle().place_recognition(vocab, places);
  FabMapQuery fabmap(places.place_count, vocab.word_count, pc.localiser.place.max_query_words);
  std::vector<SurfDescriptor> qdesc;
  std::vector<std::uint32_t> qwords;
  std::vector<PlaceCandidate> found(std::size_t(std::max(1, pc.localiser.place.top_k)));
  std::vector<double> query_us, global_us, global_extra_us;
  std::vector<Eigen::Vector2d> query_rows;  // 1, descriptors
  if (have_places) fabmap.prepare(places, pc.localiser.place.fabmap);
  const int n = std::min(src.frame_count(), max_frames);
  for (int i = 0; i < n; ++i) {
    const ImageU8 lv = make_view(l.data(), c.width, c.height, ch), rv = make_view(r.data(), c.width, c.height, ch);
    if (auto st = src.read_frame(i, lv, rv); !st) {
      std::fprintf(stderr, "bench_frame_costs: %s\n", st.message);
      return 1;
    }
    auto t0 = Clock::now();
    const VoResult v = vo.process(as_const(lv), as_const(rv), std::uint64_t(i));
    vo_us.push_back(us_since(t0));
    vo_features.push_back(v.features);
    t0 = Clock::now();
    cues.extract(as_const(lv), as_const(rv), vo.last_frame());
    cue_us.push_back(us_since(t0));
    const int cue_features = cues.view().count - cues.count(FeatureType::BriefGray);
    cue_rows.push_back(Eigen::Vector2d(1, cue_features));
    {
      const runtime::CostModel& m = clock.model();
      cue_model.push_back(m.cue_us * extra_cues + m.cue_per_feature_us * cue_features);
    }
    const pipeline::FrameOutput& fo = pipe.process(as_const(lv), as_const(rv), std::uint64_t(i), clock, Clock::now());
    const Localiser& loc = pipe.localiser();
    for (int k = 0; k < fo.loc.rounds.jobs_run; ++k) {
      const AttemptSlot& s = loc.slot(k);
      if (!s.available) continue;
      const mapstore::CachedNode* node = pipe.bundle().node(s.node);
      if (!node) continue;
      t0 = Clock::now();
      const NodeMatch m = matcher.match(loc.live(), loc.live_count(), node->landmarks, int(node->count), &loc.prior(k),
                                        pc.localiser.match, std::uint64_t(i) * 977 + s.node);
      att_us.push_back(us_since(t0));
      (void)m;
      rows.push_back(Eigen::Vector3d(1, loc.live_count(), node->count));
      att_model.push_back(double(clock.attempt_cost(loc.live_count(), int(node->count)).count()));
      if (have_places) {  // the same node verified with no prior, as a recognised place is
        t0 = Clock::now();
        const NodeMatch g = matcher.match(loc.live(), loc.live_count(), node->landmarks, int(node->count), nullptr,
                                          pc.localiser.match, std::uint64_t(i) * 977 + s.node);
        global_us.push_back(us_since(t0));
        global_extra_us.push_back(global_us.back() - att_us.back());
        (void)g;
      }
    }
    if (have_places) {
      const CueFrameView f = pipe.features();
      t0 = Clock::now();
      qdesc.clear();
      for (int k = 0; k < f.count; ++k)
        if (is_surf(f.live[k].type)) qdesc.push_back(f.live[k].descriptor.surf);
      qwords.resize(qdesc.size());
      const int nw = quantise_words(vocab, qdesc.data(), int(qdesc.size()), qwords.data());
      fabmap.query(places, pc.localiser.place.fabmap, qwords.data(), nw, found.data(), int(found.size()));
      query_us.push_back(us_since(t0));
      query_rows.push_back(Eigen::Vector2d(1, double(qdesc.size())));
    }
    if (i % 200 == 0) std::fprintf(stderr, "\rbench_frame_costs: frame %d/%d", i, n);
  }
  std::fprintf(stderr, "\n");
  Eigen::MatrixXd A(rows.size(), 3);
  Eigen::VectorXd b(rows.size());
  for (std::size_t k = 0; k < rows.size(); ++k) {
    A.row(Eigen::Index(k)) = rows[k].transpose();
    b(Eigen::Index(k)) = att_us[k];
  }
  const Eigen::Vector3d fit = rows.size() >= 3 ? Eigen::Vector3d(A.colPivHouseholderQr().solve(b)) : Eigen::Vector3d::Zero();
  const runtime::CostModel& m = clock.model();
  std::printf("frames %d, attempts timed %zu\n", n, att_us.size());
  std::printf("VO per frame: median %.0f us, p90 %.0f us, p99 %.0f us (model %.0f us)\n", pct(vo_us, 0.5), pct(vo_us, 0.9),
              pct(vo_us, 0.99), m.vo_us);
  Eigen::MatrixXd C(cue_rows.size(), 2);
  Eigen::VectorXd cb(cue_rows.size());
  for (std::size_t k = 0; k < cue_rows.size(); ++k) {
    C.row(Eigen::Index(k)) = cue_rows[k].transpose();
    cb(Eigen::Index(k)) = cue_us[k];
  }
  const Eigen::Vector2d cfit = cue_rows.size() >= 2 ? Eigen::Vector2d(C.colPivHouseholderQr().solve(cb)) : Eigen::Vector2d::Zero();
  std::printf("point cues (%d besides brief-gray) per frame: median %.0f us, p90 %.0f us, p99 %.0f us; model median %.0f us\n",
              extra_cues, pct(cue_us, 0.5), pct(cue_us, 0.9), pct(cue_us, 0.99), pct(cue_model, 0.5));
  std::printf("least squares: cues_us = %.1f + %.3f * cue_features (model: %.1f + %.3f)\n", cfit(0), cfit(1),
              m.cue_us * extra_cues, m.cue_per_feature_us);
  std::printf("attempt: median %.0f us, p90 %.0f us, p99 %.0f us; model: median %.0f us, p90 %.0f us\n", pct(att_us, 0.5),
              pct(att_us, 0.9), pct(att_us, 0.99), pct(att_model, 0.5), pct(att_model, 0.9));
  std::printf("least squares: attempt_us = %.1f + %.3f * n_live + %.3f * n_landmarks\n", fit(0), fit(1), fit(2));
  std::printf("model:         attempt_us = %.1f + %.3f * n_live + %.3f * n_landmarks\n", m.attempt_us, m.attempt_per_live_us,
              m.attempt_per_landmark_us);
  if (have_places && query_rows.size() >= 2) {
    Eigen::MatrixXd Q(query_rows.size(), 2);
    Eigen::VectorXd qb(query_rows.size());
    for (std::size_t k = 0; k < query_rows.size(); ++k) {
      Q.row(Eigen::Index(k)) = query_rows[k].transpose();
      qb(Eigen::Index(k)) = query_us[k];
    }
    const Eigen::Vector2d qfit = Q.colPivHouseholderQr().solve(qb);
    std::printf("place recognition (%u places, %u words): query median %.0f us, p99 %.0f us; least squares: "
                "query_us = %.1f + %.3f * descriptors (model: %.1f + %.3f)\n",
                places.place_count, vocab.word_count, pct(query_us, 0.5), pct(query_us, 0.99), qfit(0), qfit(1),
                m.place_query_us, m.place_per_descriptor_us);
    std::printf("attempt with no prior: median %.0f us, p90 %.0f us, p99 %.0f us; more than windowed: median %.0f us, "
                "p90 %.0f us (model attempt_global_us %.0f)\n",
                pct(global_us, 0.5), pct(global_us, 0.9), pct(global_us, 0.99), pct(global_extra_us, 0.5),
                pct(global_extra_us, 0.9), m.attempt_global_us);
  }
  return 0;
}
