#pragma once
// Log lines from the pod's frame path, at most one per interval per kind, with no heap: each line is
// formatted into a fixed buffer on the stack and written with one write(2). Lines of a kind that come
// within the interval of the last one written are counted, not written; the next line of that kind
// says how many were suppressed since, and flush() writes what is still pending at the end of a run.
// One object per kind; not for concurrent calls on one object (the frame thread owns it).
#include <cstdint>

namespace dub4::pod {

class RateLimitedLog {
 public:
  // kind: the line's prefix after "dub4: " (e.g. "camera"); interval_ns: at most one line per interval.
  RateLimitedLog(const char* kind, std::int64_t interval_ns, int fd = 2) : kind_(kind), interval_ns_(interval_ns), fd_(fd) {}

  // Writes "dub4: KIND: MESSAGE[ (N more suppressed)]\n" unless a line of this kind was written less
  // than the interval before now_ns; then counts it. True when written. Lines longer than the buffer
  // (512 bytes) are cut, still ending in a newline.
  [[gnu::format(printf, 3, 4)]] bool log(std::int64_t now_ns, const char* fmt, ...);
  // "dub4: KIND: N more suppressed" if any are pending.
  void flush();
  std::uint64_t written() const { return written_; }
  std::uint64_t suppressed() const { return suppressed_total_; }

 private:
  void write_line(const char* text, int n);
  const char* kind_;
  std::int64_t interval_ns_;
  int fd_;
  bool any_ = false;
  std::int64_t last_ns_ = 0;
  std::uint64_t pending_ = 0, written_ = 0, suppressed_total_ = 0;
};

}  // namespace dub4::pod
