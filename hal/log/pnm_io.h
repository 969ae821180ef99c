#pragma once
// Binary 8-bit PGM (P5, gray) and PPM (P6, RGB). Reading goes straight into caller-owned rows with
// POSIX read(), so it touches no heap (stdio would allocate its FILE and buffer).
#include <string>

#include "core/image/image_view.h"
#include "hal/log/status.h"

namespace dub4::hal {

class PnmFile {
 public:
  PnmFile() = default;
  ~PnmFile();
  PnmFile(const PnmFile&) = delete;
  PnmFile& operator=(const PnmFile&) = delete;

  // Opens the file and parses its header ('#' comments allowed). `path` must outlive this object:
  // it is kept, not copied, to name the file in errors.
  Status open(const char* path);
  int width() const { return width_; }
  int height() const { return height_; }
  int channels() const { return channels_; }  // 1 for P5, 3 for P6
  // Reads the pixels into `out`, which must be width() x height() x channels().
  Status read_pixels(ImageU8 out);

 private:
  bool next_byte(unsigned char& c);
  bool skip_comment();
  bool read_header_number(int& value, unsigned char& after);
  void close();

  int fd_ = -1;
  const char* path_ = "";
  int width_ = 0, height_ = 0, channels_ = 0;
};

// The size and channels of a PGM/PPM without reading its pixels.
Status probe_pnm(const std::string& path, int& width, int& height, int& channels);

// Writes 1 channel as PGM, 3 as PPM. On failure (e.g. disk full) the file is removed.
Status write_pnm(const std::string& path, ConstImageU8 image);

}  // namespace dub4::hal
