#pragma once
// One localisation iteration per frame: the Localiser (core) ranks candidates, the WorkerPool runs the
// attempts N_p at a time for up to N_r rounds within the deadline, the Localiser combines the slots in
// rank order. Pod and dub4-eval both drive localisation through this, so they cannot drift apart.
#include "core/localise/localiser.h"
#include "firmware/runtime/frame_clock.h"
#include "firmware/runtime/worker_pool.h"

namespace dub4::runtime {

struct FrameLocalisation {
  LocaliserOutput out;
  RoundReport rounds;
};

class LocalisationRunner {
 public:
  // The localiser must have been built with max_workers >= pool threads and max_attempts >= N_p * N_r.
  LocalisationRunner(Localiser& localiser, const PoolConfig& pool);

  // deadline: when the rounds must end (FrameClock::localisation); clock: what an attempt costs on a
  // virtual deadline (a wall deadline times the attempts instead).
  FrameLocalisation process(const Eigen::Isometry3d& T_k_km1, const Eigen::Matrix<double, 6, 6>& motion_cov,
                            const LiveFeature* live, int n_live, std::uint64_t frame_index, const Deadline& deadline,
                            const FrameClock& clock);
  // A frame with no image (the camera's frame could not be read): the prior is carried by the motion,
  // nothing is matched, no attempt runs (so nothing enters the recent-attempt window as an observation).
  FrameLocalisation coast(const Eigen::Isometry3d& T_k_km1, const Eigen::Matrix<double, 6, 6>& motion_cov,
                          std::uint64_t frame_index);
  const WorkerPool& pool() const { return pool_; }

 private:
  static Micros run_attempt(int rank, int worker, void* ctx) noexcept;
  static bool localised(int rounds_done, void* ctx) noexcept;
  Localiser& loc_;
  WorkerPool pool_;
  const FrameClock* clock_ = nullptr;  // of the frame being run
};

}  // namespace dub4::runtime
