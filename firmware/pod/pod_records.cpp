#include "firmware/pod/pod_records.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>

namespace dub4::pod {
namespace {
constexpr std::size_t kTextBytes = 64 * 1024;
constexpr std::size_t kMaxLine = 192;  // one record's line, with room to spare
constexpr auto kWriterPeriod = std::chrono::milliseconds(100);
}  // namespace

PoseRing::PoseRing(std::uint32_t capacity) : slots_(std::max<std::uint32_t>(capacity, 1)) {}

PoseRing::~PoseRing() { finish(); }

hal::Status PoseRing::open_log(const std::string& path) {
  if (logging_) return hal::Status::error("pose log %s: already open", path.c_str());
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) return hal::Status::error("cannot write %s: %s", path.c_str(), std::strerror(errno));
  text_.assign(kTextBytes, 0);
  static const char kHeader[] = "# frame node state localised x_m y_m z_m roll_rad pitch_rad yaw_rad\n";
  write_out(kHeader, sizeof kHeader - 1);
  if (write_errors_.load() != 0) {
    ::close(fd_);
    fd_ = -1;
    return hal::Status::error("cannot write %s", path.c_str());
  }
  logging_ = true;
  stop_ = false;
  writer_ = std::thread([this] { writer_loop(); });
  return hal::Status::success();
}

void PoseRing::push(const PoseRecord& r) {
  const std::uint64_t h = head_.load(std::memory_order_relaxed);  // one producer: the frame thread
  if (logging_ && h - tail_.load(std::memory_order_acquire) >= slots_.size()) {
    dropped_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  slots_[h % slots_.size()] = r;
  head_.store(h + 1, std::memory_order_release);
  // Half full: wake the writer now rather than at its next period (no lock: a wake-up the writer
  // misses only delays it to that period).
  if (logging_ && h + 1 - tail_.load(std::memory_order_relaxed) == (slots_.size() + 1) / 2) stop_cv_.notify_one();
}

void PoseRing::write_out(const char* p, std::size_t n) {
  while (n > 0) {
    const ssize_t w = ::write(fd_, p, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) {  // a full disk: these lines are lost, later ones are tried again
      write_errors_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    p += w, n -= std::size_t(w);
  }
}

void PoseRing::drain() {
  const std::uint64_t h = head_.load(std::memory_order_acquire);
  std::uint64_t t = tail_.load(std::memory_order_relaxed);
  std::size_t used = 0;
  for (; t < h; ++t) {
    const PoseRecord& p = slots_[t % slots_.size()];
    const int n = std::snprintf(text_.data() + used, text_.size() - used, "%u %u %u %d %.6f %.6f %.6f %.7f %.7f %.7f\n",
                                p.frame, p.node, unsigned(p.state), p.localised ? 1 : 0, p.x_m, p.y_m, p.z_m,
                                p.roll_rad, p.pitch_rad, p.yaw_rad);
    if (n > 0) used += std::min(std::size_t(n), text_.size() - used - 1);
    if (text_.size() - used < kMaxLine) {
      write_out(text_.data(), used);
      used = 0;
      tail_.store(t + 1, std::memory_order_release);  // the slots written out may be reused
    }
  }
  if (used) write_out(text_.data(), used);
  tail_.store(h, std::memory_order_release);
}

void PoseRing::writer_loop() {
  std::unique_lock<std::mutex> lock(stop_mutex_);
  while (!stop_) {
    stop_cv_.wait_for(lock, kWriterPeriod, [this] {
      return stop_ || 2 * (head_.load(std::memory_order_acquire) - tail_.load(std::memory_order_relaxed)) >= slots_.size();
    });
    lock.unlock();
    drain();
    lock.lock();
  }
}

void PoseRing::finish() {
  if (!logging_) return;
  {
    std::lock_guard<std::mutex> lock(stop_mutex_);
    stop_ = true;
  }
  stop_cv_.notify_all();
  if (writer_.joinable()) writer_.join();
  drain();  // anything pushed after the writer's last pass
  if (fd_ >= 0 && ::close(fd_) != 0) write_errors_.fetch_add(1, std::memory_order_relaxed);
  fd_ = -1;
  logging_ = false;
}

std::vector<PoseRecord> PoseRing::last() const {
  const std::uint64_t h = head_.load(std::memory_order_acquire), n = std::min<std::uint64_t>(h, slots_.size());
  std::vector<PoseRecord> out;
  out.reserve(n);
  for (std::uint64_t i = h - n; i < h; ++i) out.push_back(slots_[i % slots_.size()]);
  return out;
}

std::uint64_t LatencyHistogram::bins(std::uint32_t bin_us, std::uint32_t range_ms) {
  const std::uint64_t w = std::max<std::uint32_t>(bin_us, 1), range_us = std::uint64_t(std::max<std::uint32_t>(range_ms, 1)) * 1000;
  return (range_us + w - 1) / w + 1;
}

LatencyHistogram::LatencyHistogram(std::uint32_t bin_us, std::uint32_t range_ms)
    : bin_us_(std::max<std::uint32_t>(bin_us, 1)), counts_(bins(bin_us, range_ms), 0) {}

void LatencyHistogram::add(double ms) {
  const double us = std::max(0.0, ms * 1e3);
  const double b = std::floor(us / bin_us_);
  const std::size_t k = b < double(counts_.size() - 1) ? std::size_t(b) : counts_.size() - 1;
  ++counts_[k];
  ++count_;
  max_ms_ = std::max(max_ms_, ms);
}

double LatencyHistogram::quantile_ms(double q) const {
  if (count_ == 0) return 0;
  const std::uint64_t rank = std::min(count_ - 1, std::uint64_t(std::clamp(q, 0.0, 1.0) * double(count_)));
  std::uint64_t seen = 0;
  for (std::size_t k = 0; k < counts_.size(); ++k) {
    seen += counts_[k];
    if (seen > rank) return k + 1 == counts_.size() ? max_ms_ : std::min(max_ms_, double(k + 1) * bin_us_ * 1e-3);
  }
  return max_ms_;
}

}  // namespace dub4::pod
