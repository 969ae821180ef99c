#include "firmware/runtime/localisation_runner.h"

#include <algorithm>

namespace dub4::runtime {

LocalisationRunner::LocalisationRunner(Localiser& localiser, const PoolConfig& pool) : loc_(localiser), pool_(pool) {}

Micros LocalisationRunner::run_attempt(int rank, int worker, void* ctx) noexcept {
  auto* self = static_cast<LocalisationRunner*>(ctx);
  self->loc_.attempt(rank, worker);
  // Modelled from what the attempt matched, never timed: virtual rounds are the same on every run.
  return self->clock_->attempt_cost(self->loc_.live_count(), int(self->loc_.slot(rank).landmarks),
                                    int(self->loc_.slot(rank).patches), self->loc_.slot(rank).recognised);
}

// Stop after a round that already localised: later rounds hold worse-ranked candidates (fig. 5.2).
bool LocalisationRunner::localised(int rounds_done, void* ctx) noexcept {
  auto* self = static_cast<LocalisationRunner*>(ctx);
  const int done = std::min(rounds_done * self->pool_.jobs_per_round(), int(self->loc_.config().max_attempts));
  for (int r = 0; r < done; ++r) {
    const AttemptSlot& s = self->loc_.slot(r);
    if (s.ran && s.match.ok() && s.agrees) return true;
  }
  return false;
}

FrameLocalisation LocalisationRunner::process(const Eigen::Isometry3d& T_k_km1, const Eigen::Matrix<double, 6, 6>& motion_cov,
                                              const LiveFeature* live, int n_live, std::uint64_t frame_index,
                                              const Deadline& deadline, const FrameClock& clock) {
  FrameLocalisation f;
  clock_ = &clock;
  const int n = loc_.begin_frame(T_k_km1, motion_cov, live, n_live, frame_index);
  if (n > 0) f.rounds = pool_.run(n, &run_attempt, this, deadline, &localised);
  f.out = loc_.end_frame(f.rounds.jobs_run);
  return f;
}

FrameLocalisation LocalisationRunner::coast(const Eigen::Isometry3d& T_k_km1, const Eigen::Matrix<double, 6, 6>& motion_cov,
                                            std::uint64_t frame_index) {
  FrameLocalisation f;
  loc_.begin_frame(T_k_km1, motion_cov, nullptr, 0, frame_index);
  f.out = loc_.end_frame(0);
  return f;
}

}  // namespace dub4::runtime
