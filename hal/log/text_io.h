#pragma once
// Small file helpers shared by the log reader, the log writer and the importers.
#include <cerrno>
#include <cstddef>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>

#include "hal/log/status.h"

namespace dub4::hal {

// Creates `path` and lets write(FILE*) fill it. write() returning false or a failed close (a full
// disk may only show when fclose flushes) is an error naming the file, and the file is removed.
template <typename Fn>
Status write_file_with(const std::string& path, Fn&& write) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return Status::error("%s: cannot create: %s", path.c_str(), std::strerror(errno));
  const bool written = write(f);
  const int write_errno = errno;
  const bool closed = std::fclose(f) == 0;
  if (written && closed) return Status::success();
  Status s = Status::error("%s: write failed: %s", path.c_str(), std::strerror(written ? errno : write_errno));
  std::remove(path.c_str());
  return s;
}

// Writes a whole file from one buffer, as write_file_with.
Status write_file(const std::string& path, const void* data, std::size_t size);

// Flushes a file or directory to disk (fsync), so a rename after it is durable.
Status sync_path(const std::string& path);

// Reads a whole file into out, refusing one larger than max_bytes (checked while reading, so a FIFO
// or a file that grows cannot exceed it). Errors: "PATH: missing", "PATH: cannot read: ...",
// "PATH: larger than N bytes".
Status read_text_file(const std::string& path, std::size_t max_bytes, std::string& out);

// Parses exactly n finite numbers separated by whitespace; anything else on the line fails.
bool parse_numbers(const std::string& text, double* out, int n);

// Calls fn(line_number, line) for each line that is neither blank nor a '#' comment, stopping at
// the first error fn returns. A missing or unreadable file is an error naming it.
template <typename Fn>
Status for_each_data_line(const std::string& path, Fn&& fn) {
  std::ifstream in(path);
  if (!in) return Status::error("%s: missing or unreadable", path.c_str());
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    Status s = fn(number, line);
    if (!s) return s;
  }
  if (in.bad()) return Status::error("%s: read error", path.c_str());
  return Status::success();
}

}  // namespace dub4::hal
