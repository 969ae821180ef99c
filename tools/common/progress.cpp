#include "tools/common/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace dub4::host {
namespace {

using Clock = std::chrono::steady_clock;

constexpr double kBarRedrawS = 0.1, kLinesEveryS = 10, kHeartbeatBarS = 1;
constexpr int kBarWidth = 30;

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

std::string fmt_seconds(double s) {
  char b[32];
  if (s < 100) std::snprintf(b, sizeof b, "%.0f s", s);
  else std::snprintf(b, sizeof b, "%d min %02d s", int(s) / 60, int(s) % 60);
  return b;
}

// The whole line in one write, so lines of processes sharing a terminal or a pipe do not interleave.
void emit(const std::string& s) {
  std::fwrite(s.data(), 1, s.size(), stderr);
  std::fflush(stderr);
}

// A bar redraws its line in place ("\r", then clear to the end); lines end with a newline.
void emit_line(ProgressStyle style, const std::string& text, bool newline = true) {
  std::string s;
  if (style == ProgressStyle::Bar) s += '\r';
  s += text;
  if (style == ProgressStyle::Bar) s += "\x1b[K";
  if (newline) s += '\n';
  emit(s);
}

}  // namespace

ProgressStyle progress_style() {
  if (const char* e = std::getenv("DUB4_PROGRESS")) {
    if (!std::strcmp(e, "bar")) return ProgressStyle::Bar;
    if (!std::strcmp(e, "lines")) return ProgressStyle::Lines;
    if (!std::strcmp(e, "off")) return ProgressStyle::Off;
  }
  return isatty(STDERR_FILENO) ? ProgressStyle::Bar : ProgressStyle::Lines;
}

std::string ProgressReporter::describe(const std::string& label, const std::string& unit, long done, long total,
                                       double seconds) {
  char b[256];
  if (total > 0) {
    const double f = double(done) / double(total);
    std::snprintf(b, sizeof b, "%s: %3d %% (%ld/%ld %s), %s", label.c_str(), int(100 * f), done, total, unit.c_str(),
                  fmt_seconds(seconds).c_str());
    std::string s = b;
    if (done > 0 && done < total && seconds >= 1) s += ", ~" + fmt_seconds(seconds * (1 - f) / f) + " left";
    return s;
  }
  std::snprintf(b, sizeof b, "%s: %ld %s, %s", label.c_str(), done, unit.c_str(), fmt_seconds(seconds).c_str());
  return b;
}

ProgressReporter::ProgressReporter(std::string label, std::string unit, long total)
    : ProgressReporter(std::move(label), std::move(unit), total, progress_style()) {}

ProgressReporter::ProgressReporter(std::string label, std::string unit, long total, ProgressStyle style)
    : label_(std::move(label)), unit_(std::move(unit)), total_(total), style_(style), start_(Clock::now()) {}

ProgressReporter::~ProgressReporter() { finish(); }

void ProgressReporter::update(long done, long total) {
  std::lock_guard<std::mutex> lock(mu_);
  if (finished_) return;
  done_ = done;
  if (total >= 0) total_ = total;
  draw_locked(false);
}

void ProgressReporter::draw_locked(bool force) {
  if (style_ == ProgressStyle::Off) return;
  const double t = since(start_), since_draw = drawn_ ? std::chrono::duration<double>(Clock::now() - last_draw_).count() : 1e9;
  const std::string text = describe(label_, unit_, done_, total_, t);
  if (style_ == ProgressStyle::Bar) {
    if (!force && since_draw < kBarRedrawS && !(total_ > 0 && done_ >= total_)) return;
    std::string line = "\r";
    if (total_ > 0) {
      const int filled = int(double(kBarWidth) * double(std::min(done_, total_)) / double(total_));
      line += '[';
      line.append(std::size_t(filled), '#');
      line.append(std::size_t(kBarWidth - filled), '.');
      line += "] ";
    }
    line += text;
    line += "\x1b[K";  // clear what a longer earlier line left
    emit(line);
  } else {
    const int decile = total_ > 0 ? int(10 * done_ / total_) : -1;
    if (!force && decile <= last_decile_ && since_draw < kLinesEveryS) return;
    if (decile > last_decile_) last_decile_ = decile;
    emit_line(ProgressStyle::Lines, text);
  }
  drawn_ = true;
  last_draw_ = Clock::now();
}

void ProgressReporter::finish(const std::string& note) {
  std::lock_guard<std::mutex> lock(mu_);
  if (finished_) return;
  finished_ = true;
  if (style_ == ProgressStyle::Off) return;
  std::string line = label_ + ": " + (note.empty() ? "done" : note);
  if (note.empty() && done_ > 0) line += ", " + std::to_string(done_) + " " + unit_;
  line += " in " + fmt_seconds(since(start_));
  emit_line(style_, line);
}

Heartbeat::Heartbeat(std::string label) : Heartbeat(std::move(label), progress_style()) {}

Heartbeat::Heartbeat(std::string label, ProgressStyle style)
    : label_(std::move(label)), style_(style), start_(Clock::now()) {
  if (style_ == ProgressStyle::Off) return;
  emit_line(style_, label_ + " ...", style_ != ProgressStyle::Bar);
  thread_ = std::thread([this] { loop(); });
}

Heartbeat::~Heartbeat() { stop(); }

void Heartbeat::loop() {
  const auto every = std::chrono::duration<double>(style_ == ProgressStyle::Bar ? kHeartbeatBarS : kLinesEveryS);
  std::unique_lock<std::mutex> lock(mu_);
  while (!cv_.wait_for(lock, every, [this] { return stop_; })) {
    const std::string text = label_ + ": " + fmt_seconds(since(start_)) + " so far";
    emit_line(style_, text, style_ != ProgressStyle::Bar);
  }
}

void Heartbeat::stop(const std::string& note) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (stopped_) return;
    stopped_ = stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  if (style_ == ProgressStyle::Off) return;
  const std::string line = label_ + ": " + (note.empty() ? "done" : note) + " in " + fmt_seconds(since(start_));
  emit_line(style_, line);
}

}  // namespace dub4::host
