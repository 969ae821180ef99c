#include "firmware/pod/rate_limited_log.h"

#include <unistd.h>

#include <cerrno>
#include <cstdarg>
#include <cstdio>

namespace dub4::pod {

namespace {
constexpr int kLineBytes = 512;
}

void RateLimitedLog::write_line(const char* text, int n) {
  for (int done = 0; done < n;) {
    const ssize_t w = ::write(fd_, text + done, std::size_t(n - done));
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return;  // nowhere to log to: the counters still say what happened
    done += int(w);
  }
}

bool RateLimitedLog::log(std::int64_t now_ns, const char* fmt, ...) {
  if (any_ && now_ns - last_ns_ < interval_ns_) {
    ++pending_;
    ++suppressed_total_;
    return false;
  }
  char line[kLineBytes];
  int n = std::snprintf(line, sizeof line, "dub4: %s: ", kind_);
  if (n < 0) return false;
  va_list ap;
  va_start(ap, fmt);
  const int m = std::vsnprintf(line + n, sizeof line - std::size_t(n), fmt, ap);
  va_end(ap);
  if (m > 0) n += m;
  if (n > kLineBytes - 1) n = kLineBytes - 1;  // vsnprintf cut it: n is what it would have written
  if (pending_ > 0 && n < kLineBytes - 1) {
    const int k = std::snprintf(line + n, sizeof line - std::size_t(n), " (%llu more suppressed)", (unsigned long long)pending_);
    if (k > 0) n += k;
  }
  if (n > kLineBytes - 2) n = kLineBytes - 2;  // cut: room for the newline
  line[n++] = '\n';
  write_line(line, n);
  any_ = true;
  last_ns_ = now_ns;
  pending_ = 0;
  ++written_;
  return true;
}

void RateLimitedLog::flush() {
  if (pending_ == 0) return;
  char line[kLineBytes];
  const int n = std::snprintf(line, sizeof line, "dub4: %s: %llu more suppressed\n", kind_, (unsigned long long)pending_);
  if (n > 0) write_line(line, n < kLineBytes ? n : kLineBytes - 1);
  pending_ = 0;
}

}  // namespace dub4::pod
