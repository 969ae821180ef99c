#pragma once
// The one clock interface of the frame path. A frame has 1/rate seconds (the pod's budget: 1/16 s), less
// a margin kept free for publishing on CAN; VO runs first, and the localisation rounds get what is left.
// Two clocks implement it:
// - wall: the pod. The rounds' deadline is an absolute steady_clock point, t_in + period - margin, so a
//   frame really ends on time however loaded the machine is.
// - virtual: dub4-eval and the tests. Nothing is timed: VO and every attempt are charged a modelled
//   cost (CostModel), and the worker pool charges each round its slowest attempt against the budget. The
//   same log with the same N_p and N_r then runs the same rounds on every run and every machine, and the
//   budget is the pod's, so what is evaluated is what the pod would do on a machine like the one the
//   model was measured on (docs/BENCHMARKS.md, "cost model").
#include <algorithm>
#include <cstdint>

#include "firmware/runtime/deadline.h"

namespace dub4::runtime {

// Modelled costs in microseconds, fitted to this project's own timings (bench_frame_costs): VO per
// frame, and one localisation attempt as a function of the features it matches. Measured on a held-out
// 1 km log against the 2-experience map, one core, rounded least-squares fits (docs/BENCHMARKS.md,
// "Issue #10: cost model").
struct CostModel {
  double vo_us = 2000, vo_per_feature_us = 11;
  // Extracting the point cues other than VO's own BRIEF-gray (PointCues): per cue, and per feature kept.
  double cue_us = 1500, cue_per_feature_us = 3;
  double attempt_us = 0, attempt_per_live_us = 0.4, attempt_per_landmark_us = 0.75;
  // The patch cue: the live frame's ACF channels, and each detector an attempt runs in its window.
  double acf_us = 2500, attempt_per_patch_us = 15;
  // Place recognition (no pose, or lost): quantising the live SURF descriptors and the FAB-MAP query;
  // an attempt with no prior matches over the whole frame.
  double place_query_us = 1000, place_per_descriptor_us = 1.5;
  double attempt_global_us = 2000;
};

class FrameClock {
 public:
  static FrameClock wall(double rate_hz, double publish_margin_ms) { return FrameClock(false, rate_hz, publish_margin_ms, {}); }
  static FrameClock virtual_clock(double rate_hz, double publish_margin_ms, const CostModel& model = {}) {
    return FrameClock(true, rate_hz, publish_margin_ms, model);
  }

  bool is_virtual() const { return virtual_; }
  double period_s() const { return period_s_; }
  const CostModel& model() const { return model_; }

  // The deadline for the localisation rounds of a frame that came in at t_in (wall) and whose VO saw
  // vo_features features, after `cues` more point cues gave cue_features features (virtual: VO and the
  // cues are charged their modelled cost first).
  // acf: the patch cue's channels were computed too; place_descriptors: a place-recognition query
  // quantised this many descriptors (0: no query).
  Deadline localisation(Clock::time_point t_in, int vo_features, int cues = 0, int cue_features = 0, bool acf = false,
                        int place_descriptors = 0) const {
    if (!virtual_) return Deadline(t_in + std::chrono::duration_cast<Clock::duration>(usable()));
    const Micros vo = cost(model_.vo_us + model_.vo_per_feature_us * std::max(0, vo_features) +
                           model_.cue_us * std::max(0, cues) + model_.cue_per_feature_us * std::max(0, cue_features) +
                           (acf ? model_.acf_us : 0.0) +
                           (place_descriptors > 0 ? model_.place_query_us + model_.place_per_descriptor_us * place_descriptors : 0.0));
    return Deadline::virtual_budget(std::max(Micros{0}, usable() - vo));
  }
  // What one attempt is charged on the virtual clock (the wall clock times attempts instead).
  Micros attempt_cost(int n_live, int n_landmarks, int n_patches = 0, bool global = false) const {
    return cost(model_.attempt_us + (global ? model_.attempt_global_us : 0.0) + model_.attempt_per_live_us * std::max(0, n_live) +
                model_.attempt_per_landmark_us * std::max(0, n_landmarks) +
                model_.attempt_per_patch_us * std::max(0, n_patches));
  }

 private:
  FrameClock(bool v, double rate_hz, double margin_ms, const CostModel& m)
      : virtual_(v), period_s_(1.0 / (rate_hz > 0 ? rate_hz : 16.0)), margin_ms_(std::max(0.0, margin_ms)), model_(m) {}
  static Micros cost(double us) { return Micros(std::int64_t(us + 0.5)); }
  Micros usable() const { return std::max(Micros{0}, cost(period_s_ * 1e6 - margin_ms_ * 1e3)); }

  bool virtual_ = false;
  double period_s_ = 1.0 / 16, margin_ms_ = 2;
  CostModel model_;
};

}  // namespace dub4::runtime
