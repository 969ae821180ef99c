#pragma once
// JPEG for host tools (libjpeg-turbo, Debian libjpeg-dev), behind hal::ImageDecoder like png_io.h, so
// that image folders of JPEG files read like PNG ones. The pod reads no JPEG.
#include <string>

#include "core/image/image_view.h"
#include "hal/log/stereo_log.h"

namespace dub4::host {

// Delivers 8-bit gray (1-channel files) or RGB (YCbCr and RGB files). CMYK files are refused. Strict:
// a file that libjpeg decodes only with a warning (truncated data, corrupt entropy segments, which it
// would pad with gray) is an error, so a damaged image never scores as if it were real.
class JpegDecoder final : public hal::ImageDecoder {
 public:
  bool handles(const std::string& path) const override;  // *.jpg, *.jpeg (either case)
  hal::Status probe(const std::string& path, int& width, int& height, int& channels) const override;
  hal::Status decode(const std::string& path, ImageU8 out) const override;
};

// Writes 1 channel as gray, 3 as RGB (YCbCr in the file), baseline, quality 1 .. 100. On failure the
// file is removed.
hal::Status write_jpeg(const std::string& path, ConstImageU8 image, int quality = 95);

}  // namespace dub4::host
