#pragma once
// Error reporting without heap or exceptions: a fixed buffer message, usable on the pod's frame path.
#include <cstdarg>
#include <cstdio>

namespace dub4::hal {

struct Status {
  bool ok = true;
  char message[320] = {0};

  static Status success() { return {}; }
  [[gnu::format(printf, 1, 2)]] static Status error(const char* fmt, ...) {
    Status s;
    s.ok = false;
    va_list ap;
    va_start(ap, fmt);
    std::vsnprintf(s.message, sizeof(s.message), fmt, ap);
    va_end(ap);
    return s;
  }
  explicit operator bool() const { return ok; }
};

}  // namespace dub4::hal
