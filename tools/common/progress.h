#pragma once
// Progress of a long host step (rendering, map building, export, evaluation, import, VO), on stderr.
// One reporter for every tool and the demo, so all of them look and behave alike:
//   - on a terminal: one line redrawn in place, at most 10 times a second:
//       render dusk          [############..................]  41 %  412/1000 frames  38 s, ~54 s left
//   - otherwise (a pipe, a log file, or several processes sharing one terminal): a plain line at every
//     10 % and at least every 10 s, so a log shows the step is alive and how far it got:
//       render dusk: 41 % (412/1000 frames), 38 s, ~54 s left
//   - when the total is not known, a heartbeat with the count so far (Heartbeat: elapsed time only).
// The environment variable DUB4_PROGRESS=bar|lines|off overrides the choice (the demo sets "lines"
// for its parallel renders). Host side only: never used on the pod's frame path. Thread-safe.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>

namespace dub4::host {

enum class ProgressStyle { Bar, Lines, Off };

// DUB4_PROGRESS if set (bar, lines, off), else Bar when stderr is a terminal and Lines otherwise.
ProgressStyle progress_style();

class ProgressReporter {
 public:
  // label: the step ("render dusk", "export"); unit: what is counted ("frames", "nodes").
  // total <= 0: not known yet (set it with update's total).
  ProgressReporter(std::string label, std::string unit, long total = 0);
  ProgressReporter(std::string label, std::string unit, long total, ProgressStyle style);
  ~ProgressReporter();  // finishes if finish() was not called
  ProgressReporter(const ProgressReporter&) = delete;
  ProgressReporter& operator=(const ProgressReporter&) = delete;

  // done of total units so far (total < 0: keep the one given before). Cheap to call every unit.
  void update(long done, long total = -1);
  // The closing line: "label: done, N units in T s" (or a note, e.g. "up to date").
  void finish(const std::string& note = "");

  ProgressStyle style() const { return style_; }
  // The text of one report, without the bar or the line ending (for tests and the Lines style).
  static std::string describe(const std::string& label, const std::string& unit, long done, long total, double seconds);

 private:
  void draw_locked(bool force);
  std::mutex mu_;
  std::string label_, unit_;
  long done_ = 0, total_ = 0;
  int last_decile_ = -1;
  ProgressStyle style_;
  bool finished_ = false, drawn_ = false;
  std::chrono::steady_clock::time_point start_, last_draw_;
};

// For a step with no progress of its own (a merge, a subprocess): reports the elapsed time every
// second on a terminal and every 10 s otherwise, from a thread, until it goes out of scope or stop().
class Heartbeat {
 public:
  explicit Heartbeat(std::string label);
  Heartbeat(std::string label, ProgressStyle style);
  ~Heartbeat();
  Heartbeat(const Heartbeat&) = delete;
  Heartbeat& operator=(const Heartbeat&) = delete;
  void stop(const std::string& note = "");

 private:
  void loop();
  std::string label_;
  ProgressStyle style_;
  std::chrono::steady_clock::time_point start_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false, stopped_ = false;
  std::thread thread_;
};

}  // namespace dub4::host
