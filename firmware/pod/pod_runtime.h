#pragma once
// The pod runtime: camera in, pose out on CAN, within a fixed memory budget and a frame deadline.
// init() locks memory first where the system allows (mlockall(MCL_CURRENT | MCL_FUTURE), before any
// buffer is allocated or thread started, so buffers and stacks are resident; the map bundle unlocks
// its own mapping, which stays pageable), then allocates everything: camera buffers, the pipeline with
// its map cache, CAN, and the run's records, whose sizes are configured, not grown with the run
// (pod_records.h). run() then performs no heap allocation per frame. A status thread sends the
// heartbeat at status_rate_hz whether or not frames arrive, flagging a sensor timeout after
// sensor_timeout_periods without a frame.
//
// States (status frame): INIT until the map is loaded, SEARCHING around the start node until the
// first localisation, then TRACKING / COASTING (VO only, or the constant-velocity model when VO
// fails; open-loop distance and the pose's sigmas grow) / LOST, and FAULT when the map or the camera
// is unusable. A camera frame that cannot be read is skipped and counted (DUB4_StatusExt), and the
// pose coasts over it; max_consecutive_bad_frames of them in a row end the run.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "firmware/can/dub4_messages.h"
#include "firmware/pipeline/frame_pipeline.h"
#include "firmware/journal/pod_journal.h"
#include "firmware/pod/can_publisher.h"
#include "firmware/pod/journal_recorder.h"
#include "firmware/pod/pod_records.h"
#include "firmware/pod/rate_limited_log.h"
#include "hal/camera/rectifying_source.h"
#include "hal/can/can_bus.h"
#include "hal/log/status.h"

namespace dub4::pod {

struct PodOptions {
  std::string map_path, camera = "", can = "none";
  std::string pose_log;            // every pose as the pod held it, streamed to this file; empty: none
  std::string journal;             // new experiences and path memory (docs/JOURNAL.md); empty: none
  double min_experience_m = 5;     // failed stretches shorter than this are bridged by VO, not recorded
  journal::JournalCapacity journal_capacity;  // max_landmarks_per_node is raised to VO's max_features
  double rate_hz = 16;             // camera rate; 0 = as fast as the pipeline runs (deadline: 1/16 s)
  double status_rate_hz = 10;
  int sensor_timeout_periods = 3;
  std::int64_t start_node = -1;    // -1: place recognition (FramePipeline::start)
  int loops = 1;                   // play the log this many times, re-seeding at the start node each time
  double linger_s = 0;             // after the camera stops: keep the heartbeat going this long
  bool mlock = true;
  double publish_margin_ms = 2;    // kept free at the end of the frame period for CAN output
  // The frame path's clock (firmware/runtime/frame_clock.h): the wall clock on a vehicle; the virtual
  // clock (modelled costs against the same budget) for deterministic replay and tests.
  bool virtual_clock = false;
  std::uint32_t pose_records = 4096;  // the last poses kept (and queued for pose_log)
  std::uint32_t latency_bin_us = 50, latency_range_ms = 1000;  // the latency histogram
  // A camera frame that cannot be read (truncated, empty, garbage, wrong size) is skipped, counted
  // (DUB4_StatusExt) and coasted over (FramePipeline::coast); this many in a row stop the run
  // (PodReport::stopped_on_bad_frames). 0: never.
  int max_consecutive_bad_frames = 32;
  pipeline::PipelineConfig pipeline;
  // What init reserves by the capacities' budget (pod_memory_budget, set by options_from_config),
  // named with the buffer when an allocation at init fails: an error, never an abort (issue 14).
  std::uint64_t budget_pipeline_bytes = 0, budget_journal_bytes = 0, budget_records_bytes = 0;
};

struct PodReport {
  int frames = 0, localised = 0, deadline_misses = 0, rounds_skipped = 0, frames_late = 0;
  int unlocalised_cut = 0;        // frames that did not localise and had rounds cut by the deadline
  int constant_velocity = 0;      // frames whose VO failed: coasted on the last good motion
  int bad_frames = 0;             // camera frames that could not be read: skipped and coasted over
  int bad_frames_max_run = 0;     // the longest run of them in a row
  bool stopped_on_bad_frames = false;  // the run ended at max_consecutive_bad_frames in a row
  std::uint64_t map_record_faults = 0;  // node records that failed their checks (each logged, rate-limited)
  double latency_ms_median = 0, latency_ms_p99 = 0, latency_ms_max = 0;  // median, p99: to latency_bin_ms
  double latency_bin_ms = 0;
  std::uint64_t poses_dropped = 0, pose_log_errors = 0;  // pose log: writer behind / write failed
  bool memory_locked = false;     // mlockall succeeded
  std::uint64_t map_page_releases = 0, map_page_release_failures = 0, map_unlock_failures = 0;
  std::uint64_t can_frames = 0, can_errors = 0;
  std::uint64_t experiences_written = 0, experiences_dropped = 0, path_edges_written = 0;
  long rss_kib_frame100 = 0, rss_kib_end = 0;
  can::PodState final_state = can::PodState::init;
  std::uint8_t faults = 0;
};

class PodRuntime {
 public:
  PodRuntime() = default;
  ~PodRuntime();
  // Opens camera, map, CAN and allocates. A map that does not open leaves the pod in FAULT with the
  // map-error flag (run() still publishes status); a camera or CAN spec that cannot open is an error.
  hal::Status init(const PodOptions& options);
  PodReport run();
  // After run(): the last PodOptions::pose_records frames processed, oldest first.
  std::vector<PoseRecord> poses() const { return poses_ ? poses_->last() : std::vector<PoseRecord>{}; }
  const char* map_error() const { return map_error_; }
  // Frames the running loop has handled so far (any thread may ask while run() runs).
  int frames_done() const { return frames_done_.load(); }
  // After run(): resident memory at the end of each pass over the log (--loops), KiB.
  const std::vector<long>& rss_kib_per_loop() const { return loop_rss_; }
  // What init allocates for the run's records (pod_memory_budget's records term mirrors it).
  static std::uint64_t record_bytes(std::uint32_t pose_records, std::uint32_t latency_bin_us, std::uint32_t latency_range_ms);

 private:
  void status_loop();
  // MapBundle's record-fault sink (frame thread): counts and logs, one line a second at most.
  static void record_fault(void* self, std::uint32_t node, const mapstore::BundleStatus& fault);
  void lose_map();  // the bundle file shrank under the pod: FAULT from this frame on, status goes on
  can::StatusMessage status_now() const;
  static long rss_kib();

  PodOptions opt_;
  hal::RectifyingSource camera_;
  std::vector<std::uint8_t> left_, right_;
  std::unique_ptr<pipeline::FramePipeline> pipe_;
  std::unique_ptr<hal::CanBus> bus_;
  std::unique_ptr<CanPublisher> publisher_;
  std::unique_ptr<journal::PodJournal> journal_;
  std::unique_ptr<JournalRecorder> recorder_;
  std::unique_ptr<PoseRing> poses_;
  std::unique_ptr<LatencyHistogram> latency_;
  std::vector<long> loop_rss_;  // sized at init: one per loop
  std::thread status_thread_;
  std::atomic<bool> status_stop_{false};
  // The heartbeat waits on this between frames, so stopping it is prompt at any status rate (a
  // 0.001 Hz heartbeat used to delay exit by its 1000 s period).
  std::mutex status_mutex_;
  std::condition_variable status_wake_;
  void stop_status_thread();
  hal::Status init_unguarded(const PodOptions& options);
  void init_stage(const char* what, std::uint64_t bytes) {
    init_stage_ = what;
    init_stage_bytes_ = bytes;
  }
  const char* init_stage_ = "";  // what init is allocating, for the out-of-memory error
  std::uint64_t init_stage_bytes_ = 0;
  bool memory_locked_ = false;
  // Shared with the status thread.
  std::atomic<std::uint8_t> state_{std::uint8_t(can::PodState::init)}, faults_{0};
  std::atomic<int> inliers_{-1}, deadline_misses_{0};
  std::atomic<int> bad_frames_{0}, consecutive_bad_frames_{0};
  std::atomic<bool> bad_frame_since_status_{false};  // DUB4_StatusExt's BadFrame: cleared as each heartbeat goes
  RateLimitedLog camera_log_{"camera", 1000000000};   // one line a second about unreadable frames
  RateLimitedLog map_log_{"map", 1000000000};         // and about bad node records
  std::atomic<int> map_record_faults_{0}, frames_done_{0};
  std::atomic<bool> vo_measured_{false};  // the last frame's motion came from VO, not the constant-velocity model
  std::atomic<double> open_loop_m_{0};
  std::atomic<std::int64_t> last_frame_ns_{0}, last_pose_ns_{0};
  std::uint16_t map_revision_ = can::kMapRevisionNotAvailable;
  char map_error_[320] = {0};
  double period_s_ = 1.0 / 16;
};

}  // namespace dub4::pod
