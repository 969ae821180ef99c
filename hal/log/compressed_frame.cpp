#include "hal/log/compressed_frame.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "hal/log/text_io.h"

namespace dub4::hal {

CompressedFrameReader::CompressedFrameReader(int width, int height)
    : buffer_(lossless::max_encoded_bytes(width, height, 3)), decoder_(width, 3) {}

Status CompressedFrameReader::load(const std::string& path, lossless::Header& header) {
  size_ = 0;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    if (errno == ENOENT) return Status::error("%s: missing", path.c_str());
    return Status::error("%s: cannot open: %s", path.c_str(), std::strerror(errno));
  }
  struct stat info;
  if (::fstat(fd, &info) != 0) {
    const int e = errno;
    ::close(fd);
    return Status::error("%s: cannot stat: %s", path.c_str(), std::strerror(e));
  }
  const std::size_t file_size = std::size_t(info.st_size);
  if (file_size > buffer_.size()) {
    ::close(fd);
    return Status::error("%s: %zu bytes, more than any frame of the log's size can take (%zu)", path.c_str(),
                         file_size, buffer_.size());
  }
  std::size_t got = 0;
  while (got < file_size) {
    const ssize_t n = ::read(fd, buffer_.data() + got, file_size - got);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int e = errno;
      ::close(fd);
      return Status::error("%s: read error: %s", path.c_str(), std::strerror(e));
    }
    if (n == 0) break;
    got += std::size_t(n);
  }
  ::close(fd);
  size_ = got;
  const lossless::Error e = lossless::read_header(buffer_.data(), size_, header);
  if (e != lossless::Error::kNone) return Status::error("%s: %s", path.c_str(), lossless::error_text(e));
  if (size_ < header.total_bytes())
    return Status::error("%s: truncated: %zu of %zu bytes", path.c_str(), size_, header.total_bytes());
  if (size_ > header.total_bytes())
    return Status::error("%s: %zu bytes after the frame's %zu", path.c_str(), size_ - header.total_bytes(),
                         header.total_bytes());
  return Status::success();
}

Status CompressedFrameReader::probe(const std::string& path, int& width, int& height, int& channels) {
  lossless::Header header;
  Status s = load(path, header);
  if (!s) return s;
  width = header.width;
  height = header.height;
  channels = header.channels;
  return Status::success();
}

Status CompressedFrameReader::read(const std::string& path, ImageU8 out) {
  lossless::Header header;
  Status s = load(path, header);
  if (!s) return s;
  if (out.width != header.width || out.height != header.height || out.channels != header.channels)
    return Status::error("%s: image is %dx%dx%d, buffer is %dx%dx%d", path.c_str(), header.width, header.height,
                         header.channels, out.width, out.height, out.channels);
  const lossless::Error e = decoder_.decode(buffer_.data(), size_, out);
  if (e != lossless::Error::kNone) return Status::error("%s: %s", path.c_str(), lossless::error_text(e));
  return Status::success();
}

Status write_compressed_frame(const std::string& path, ConstImageU8 image, lossless::Encoder& encoder,
                              std::vector<std::uint8_t>& scratch) {
  if (image.empty() || (image.channels != 1 && image.channels != 3))
    return Status::error("%s: not written: image must be non-empty with 1 or 3 channels", path.c_str());
  scratch.resize(lossless::max_encoded_bytes(image.width, image.height, image.channels));
  std::size_t size = 0;
  const lossless::Error e = encoder.encode(image, scratch.data(), scratch.size(), size);
  if (e != lossless::Error::kNone) return Status::error("%s: not written: %s", path.c_str(), lossless::error_text(e));
  return write_file(path, scratch.data(), size);
}

}  // namespace dub4::hal
