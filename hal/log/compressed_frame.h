#pragma once
// Compressed frame files (NNNNNN.d4i, docs/LOG_FORMAT.md "Compressed frames"): one image coded by
// the lossless codec of core/image/lossless_codec.h. Reading goes through a buffer sized once, at
// construction, with POSIX read(), so reading a frame touches no heap.
#include <cstdint>
#include <string>
#include <vector>

#include "core/image/image_view.h"
#include "core/image/lossless_codec.h"
#include "hal/log/status.h"

namespace dub4::hal {

constexpr const char* kCompressedFrameExtension = "d4i";

class CompressedFrameReader {
 public:
  // Frames up to width x height x 3 (any channel count up to 3) read; larger ones are an error.
  CompressedFrameReader(int width, int height);
  // The size and channels in the file's header, without decoding.
  Status probe(const std::string& path, int& width, int& height, int& channels);
  // Reads, checks (size, checksum) and decodes the file into `out` (its size and channels).
  Status read(const std::string& path, ImageU8 out);

 private:
  Status load(const std::string& path, lossless::Header& header);  // whole file into buffer_
  std::vector<std::uint8_t> buffer_;
  std::size_t size_ = 0;
  lossless::Decoder decoder_;
};

// Host side (writer): encodes and writes `image`, reusing `encoder` and `scratch` across frames.
// On failure (e.g. a full disk) the file is removed.
Status write_compressed_frame(const std::string& path, ConstImageU8 image, lossless::Encoder& encoder,
                              std::vector<std::uint8_t>& scratch);

}  // namespace dub4::hal
