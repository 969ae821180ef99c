#include "hal/log/pnm_io.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "hal/log/text_io.h"

namespace dub4::hal {
namespace {

bool is_space(unsigned char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f'; }
bool is_digit(unsigned char c) { return c >= '0' && c <= '9'; }

// Reads until `size` bytes or end of file; returns the count, or -1 on a read error.
long long read_fully(int fd, unsigned char* dst, std::size_t size) {
  std::size_t got = 0;
  while (got < size) {
    const ssize_t n = ::read(fd, dst + got, size - got);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return -1;
    if (n == 0) break;
    got += std::size_t(n);
  }
  return (long long)got;
}

}  // namespace

PnmFile::~PnmFile() { close(); }

void PnmFile::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

// Byte at a time: the header is a few dozen bytes, and this leaves the file exactly at the pixels.
bool PnmFile::next_byte(unsigned char& c) { return ::read(fd_, &c, 1) == 1; }

bool PnmFile::skip_comment() {
  unsigned char c;
  do
    if (!next_byte(c)) return false;
  while (c != '\n');
  return true;
}

// Skips whitespace and comments, reads a decimal number; `after` is the byte that ended it.
bool PnmFile::read_header_number(int& value, unsigned char& after) {
  unsigned char c;
  if (!next_byte(c)) return false;
  while (is_space(c) || c == '#') {
    if (c == '#' && !skip_comment()) return false;
    if (!next_byte(c)) return false;
  }
  if (!is_digit(c)) return false;
  value = 0;
  while (is_digit(c)) {
    value = value * 10 + (c - '0');
    if (value > 1000000) return false;
    if (!next_byte(c)) return false;
  }
  after = c;
  return true;
}

Status PnmFile::open(const char* path) {
  close();
  path_ = path;
  width_ = height_ = channels_ = 0;
  fd_ = ::open(path, O_RDONLY | O_CLOEXEC);
  if (fd_ < 0) {
    if (errno == ENOENT) return Status::error("%s: missing", path);
    return Status::error("%s: cannot open: %s", path, std::strerror(errno));
  }
  unsigned char magic[2];
  if (!next_byte(magic[0]) || !next_byte(magic[1]) || magic[0] != 'P' || (magic[1] != '5' && magic[1] != '6'))
    return Status::error("%s: not a binary PGM/PPM (P5/P6)", path);
  // Width and height may be followed by a comment; maxval by exactly one whitespace byte, then pixels.
  auto ends_field = [&](unsigned char after) { return is_space(after) || (after == '#' && skip_comment()); };
  int width, height, maxval;
  unsigned char after;
  if (!read_header_number(width, after) || !ends_field(after) || !read_header_number(height, after) ||
      !ends_field(after) || !read_header_number(maxval, after) || !is_space(after))
    return Status::error("%s: malformed PGM/PPM header", path);
  if (maxval != 255) return Status::error("%s: maxval is %d, only 8-bit (255) is supported", path, maxval);
  if (width <= 0 || height <= 0) return Status::error("%s: image is %dx%d", path, width, height);
  width_ = width;
  height_ = height;
  channels_ = magic[1] == '5' ? 1 : 3;
  return Status::success();
}

Status PnmFile::read_pixels(ImageU8 out) {
  if (fd_ < 0) return Status::error("%s: not open", path_);
  if (out.width != width_ || out.height != height_ || out.channels != channels_)
    return Status::error("%s: image is %dx%dx%d, buffer is %dx%dx%d", path_, width_, height_, channels_, out.width,
                         out.height, out.channels);
  const std::size_t row_bytes = std::size_t(width_) * std::size_t(channels_);
  const std::size_t total = row_bytes * std::size_t(height_);
  std::size_t got = 0;
  // Contiguous buffers take one read; strided ones a read per row.
  const bool contiguous = out.stride == std::ptrdiff_t(row_bytes);
  for (int y = 0; y < (contiguous ? 1 : height_); ++y) {
    const std::size_t want = contiguous ? total : row_bytes;
    const long long n = read_fully(fd_, out.row(y), want);
    if (n < 0) return Status::error("%s: read error: %s", path_, std::strerror(errno));
    got += std::size_t(n);
    if (std::size_t(n) < want) break;
  }
  close();
  if (got < total) return Status::error("%s: truncated: %zu of %zu pixel bytes", path_, got, total);
  return Status::success();
}

Status probe_pnm(const std::string& path, int& width, int& height, int& channels) {
  PnmFile file;
  Status s = file.open(path.c_str());
  if (!s) return s;
  width = file.width();
  height = file.height();
  channels = file.channels();
  return Status::success();
}

Status write_pnm(const std::string& path, ConstImageU8 image) {
  if (image.empty() || (image.channels != 1 && image.channels != 3))
    return Status::error("%s: not written: image must be non-empty with 1 or 3 channels", path.c_str());
  return write_file_with(path, [&](std::FILE* f) {
    bool ok = std::fprintf(f, "P%c\n%d %d\n255\n", image.channels == 1 ? '5' : '6', image.width, image.height) > 0;
    const std::size_t row_bytes = std::size_t(image.width) * std::size_t(image.channels);
    for (int y = 0; ok && y < image.height; ++y) ok = std::fwrite(image.row(y), 1, row_bytes, f) == row_bytes;
    return ok;
  });
}

}  // namespace dub4::hal
