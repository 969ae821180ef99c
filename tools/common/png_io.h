#pragma once
// PNG for host tools (libpng), behind hal::ImageDecoder so that logs and KITTI frames stored as PNG
// read like PPM/PGM. The pod reads PPM/PGM only.
#include <string>

#include "core/image/image_view.h"
#include "hal/log/stereo_log.h"

namespace dub4::host {

// Delivers 8-bit gray or RGB: 16-bit samples are reduced to 8, low bit depths and palettes expanded,
// alpha dropped. Gray(+alpha) files are 1 channel, everything else 3.
class PngDecoder final : public hal::ImageDecoder {
 public:
  bool handles(const std::string& path) const override;  // *.png
  hal::Status probe(const std::string& path, int& width, int& height, int& channels) const override;
  hal::Status decode(const std::string& path, ImageU8 out) const override;
};

// Writes 1 channel as 8-bit gray, 3 as 8-bit RGB. On failure the file is removed.
hal::Status write_png(const std::string& path, ConstImageU8 image);

}  // namespace dub4::host
