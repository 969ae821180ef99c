#pragma once
// The pod run's records in memory fixed at init, whatever the run's length (a 24-hour drive too):
// - PoseRing: the last `capacity` poses; with a pose log file it is also the queue in front of it,
//   drained by its own writer thread every 100 ms (sooner when half full), so the file gets every
//   pose and memory stays fixed.
// - LatencyHistogram: frame latencies in fixed-width bins; the median and p99 are exact to the bin
//   width (reported as their bin's upper edge, never above the maximum), the maximum is exact.
// Both allocate in their constructors and open_log() only. push() and add() run on the frame thread:
// no heap and no lock; push() wakes the writer (a futex wake) only when the queue reaches half full.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "hal/log/status.h"

namespace dub4::pod {

struct PoseRecord {
  std::uint32_t frame = 0, node = 0;
  std::uint8_t state = 0;  // can::PodState
  bool localised = false;
  float open_loop_m = 0;   // as the status frame carries it
  float latency_ms = 0;    // frame in (before the camera read) to pose out on CAN
  // T_node_robot in the CAN message's axes (x forward, y left, z up; can_axes_pose): what an
  // independent decoder of the pose frames must find.
  double x_m = 0, y_m = 0, z_m = 0, roll_rad = 0, pitch_rad = 0, yaw_rad = 0;
};

class PoseRing {
 public:
  explicit PoseRing(std::uint32_t capacity);  // at least 1
  ~PoseRing();
  PoseRing(const PoseRing&) = delete;
  PoseRing& operator=(const PoseRing&) = delete;

  // Creates (truncates) the pose log, writes its header line and starts the writer. Before the run.
  hal::Status open_log(const std::string& path);
  // Frame thread. With a log, a record that would overwrite one the writer has not written yet is
  // dropped instead (counted; the file then has a gap). Without, the oldest record is overwritten.
  void push(const PoseRecord& r);
  // Stops the writer after it has written everything queued, and closes the file. Idempotent.
  void finish();

  // After finish() (or without a log, whenever the frame thread is not pushing): the last
  // min(pushed(), capacity) records, oldest first.
  std::vector<PoseRecord> last() const;
  std::uint64_t pushed() const { return head_.load(std::memory_order_acquire); }
  // Records waiting for the writer (log only; 0 without).
  std::uint64_t queued() const { return logging_ ? pushed() - tail_.load(std::memory_order_acquire) : 0; }
  std::uint64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }
  std::uint64_t write_errors() const { return write_errors_.load(std::memory_order_relaxed); }
  std::uint32_t capacity() const { return std::uint32_t(slots_.size()); }
  // What the constructor allocates (pod_memory_budget's records term mirrors it).
  static std::uint64_t bytes(std::uint32_t capacity) { return std::uint64_t(capacity ? capacity : 1) * sizeof(PoseRecord); }

 private:
  void writer_loop();
  void drain();  // writer thread (or finish): everything pushed so far to the file
  void write_out(const char* p, std::size_t n);

  std::vector<PoseRecord> slots_;
  std::atomic<std::uint64_t> head_{0}, tail_{0};  // pushed; written to the file (log only)
  std::atomic<std::uint64_t> dropped_{0}, write_errors_{0};
  bool logging_ = false;
  int fd_ = -1;
  std::vector<char> text_;  // the writer's formatting buffer, allocated by open_log
  std::thread writer_;
  std::mutex stop_mutex_;
  std::condition_variable stop_cv_;
  bool stop_ = false;
};

class LatencyHistogram {
 public:
  LatencyHistogram(std::uint32_t bin_us, std::uint32_t range_ms);
  void add(double ms);  // frame thread
  std::uint64_t count() const { return count_; }
  // The sample of 0-based rank floor(q * count) (q = 0.5: the median; the rank the pod always used),
  // as the upper edge of its bin, capped at the maximum. 0 with no samples.
  double quantile_ms(double q) const;
  double max_ms() const { return max_ms_; }
  double bin_ms() const { return bin_us_ * 1e-3; }
  static std::uint64_t bins(std::uint32_t bin_us, std::uint32_t range_ms);  // the last one: beyond the range
  static std::uint64_t bytes(std::uint32_t bin_us, std::uint32_t range_ms) {
    return bins(bin_us, range_ms) * sizeof(std::uint32_t);
  }

 private:
  double bin_us_;
  std::vector<std::uint32_t> counts_;
  std::uint64_t count_ = 0;
  double max_ms_ = 0;
};

}  // namespace dub4::pod
