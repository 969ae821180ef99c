#include "hal/log/text_io.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>

namespace dub4::hal {

Status write_file(const std::string& path, const void* data, std::size_t size) {
  return write_file_with(path, [&](std::FILE* f) { return std::fwrite(data, 1, size, f) == size; });
}

Status sync_path(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return Status::error("%s: cannot open to sync: %s", path.c_str(), std::strerror(errno));
  const bool synced = ::fsync(fd) == 0;
  const int sync_errno = errno;
  ::close(fd);
  if (!synced) return Status::error("%s: fsync failed: %s", path.c_str(), std::strerror(sync_errno));
  return Status::success();
}

Status read_text_file(const std::string& path, std::size_t max_bytes, std::string& out) {
  out.clear();
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) {
    if (errno == ENOENT) return Status::error("%s: missing", path.c_str());
    return Status::error("%s: cannot open: %s", path.c_str(), std::strerror(errno));
  }
  char buf[8192];
  std::size_t n = 0;
  bool too_large = false;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) {
    if (out.size() + n > max_bytes) {
      too_large = true;
      break;
    }
    out.append(buf, n);
  }
  const bool failed = !too_large && std::ferror(f);
  const int read_errno = errno;
  std::fclose(f);
  if (too_large) {
    out.clear();
    return Status::error("%s: larger than %zu bytes", path.c_str(), max_bytes);
  }
  if (failed) return Status::error("%s: cannot read: %s", path.c_str(), std::strerror(read_errno));
  return Status::success();
}

bool parse_numbers(const std::string& text, double* out, int n) {
  const char* p = text.data();
  const char* end = p + text.size();
  auto skip_space = [&] {
    while (p < end && (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n')) ++p;
  };
  for (int i = 0; i < n; ++i) {
    skip_space();
    if (p < end && *p == '+') ++p;  // from_chars rejects a leading '+', some writers emit one
    const auto [next, ec] = std::from_chars(p, end, out[i]);
    if (ec != std::errc() || !std::isfinite(out[i])) return false;
    // Numbers must be separated: "1.5.2" is not two numbers.
    if (next < end && *next != ' ' && *next != '\t' && *next != '\r' && *next != '\n') return false;
    p = next;
  }
  skip_space();
  return p == end;
}

}  // namespace dub4::hal
