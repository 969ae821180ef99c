#include "tools/common/png_io.h"

#include <png.h>

#include <cerrno>
#include <csetjmp>
#include <cstdio>
#include <cstring>

#include "hal/log/text_io.h"

namespace dub4::host {
namespace {

using hal::Status;

// libpng reports errors by longjmp. Everything a setjmp frame touches lives in one of these structs
// (memory, not registers), and no object with a destructor lives in a frame libpng jumps out of.
struct PngError {
  char message[200] = "unknown libpng error";
};

struct PngReadState {
  std::FILE* file = nullptr;
  png_structp png = nullptr;
  png_infop info = nullptr;
  PngError error;
  int width = 0, height = 0, channels = 0;
};

struct PngWriteState {
  png_structp png = nullptr;
  png_infop info = nullptr;
  PngError error;
};

[[noreturn]] void on_error(png_structp png, png_const_charp message) {
  auto* error = static_cast<PngError*>(png_get_error_ptr(png));
  std::snprintf(error->message, sizeof(error->message), "%s", message);
  png_longjmp(png, 1);
}

void on_warning(png_structp, png_const_charp) {}  // e.g. an odd sRGB profile: harmless for us

// Transforms so that rows come out 8-bit gray or RGB.
void request_8bit_gray_or_rgb(png_structp png, png_infop info) {
  const int color = png_get_color_type(png, info);
  const int depth = png_get_bit_depth(png, info);
  if (depth == 16) png_set_strip_16(png);
  if (color == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);  // also turns tRNS into alpha
  if (color == PNG_COLOR_TYPE_GRAY && depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  if ((color & PNG_COLOR_MASK_ALPHA) || png_get_valid(png, info, PNG_INFO_tRNS)) png_set_strip_alpha(png);
}

// Reads the header and, if `out` is given, the pixels into it. False with s.error set on failure.
bool read_png(PngReadState& s, const ImageU8* out) {
  s.png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &s.error, on_error, on_warning);
  if (!s.png) return false;
  s.info = png_create_info_struct(s.png);
  if (!s.info) return false;
  if (setjmp(png_jmpbuf(s.png))) return false;
  png_init_io(s.png, s.file);
  png_read_info(s.png, s.info);
  request_8bit_gray_or_rgb(s.png, s.info);
  const int passes = png_set_interlace_handling(s.png);
  png_read_update_info(s.png, s.info);
  s.width = int(png_get_image_width(s.png, s.info));
  s.height = int(png_get_image_height(s.png, s.info));
  s.channels = png_get_channels(s.png, s.info);
  if (png_get_bit_depth(s.png, s.info) != 8 || (s.channels != 1 && s.channels != 3)) {
    std::snprintf(s.error.message, sizeof(s.error.message), "cannot convert to 8-bit gray or RGB");
    return false;
  }
  if (!out) return true;
  if (out->width != s.width || out->height != s.height || out->channels != s.channels) {
    std::snprintf(s.error.message, sizeof(s.error.message), "image is %dx%dx%d, buffer is %dx%dx%d", s.width,
                  s.height, s.channels, out->width, out->height, out->channels);
    return false;
  }
  // Interlaced images take several passes over the same rows; libpng merges them in place.
  for (int pass = 0; pass < passes; ++pass)
    for (int y = 0; y < s.height; ++y) png_read_row(s.png, out->row(y), nullptr);
  png_read_end(s.png, nullptr);
  return true;
}

Status read_png_file(const std::string& path, const ImageU8* out, PngReadState& s) {
  s.file = std::fopen(path.c_str(), "rb");
  if (!s.file) {
    if (errno == ENOENT) return Status::error("%s: missing", path.c_str());
    return Status::error("%s: cannot open: %s", path.c_str(), std::strerror(errno));
  }
  const bool ok = read_png(s, out);
  png_destroy_read_struct(&s.png, &s.info, nullptr);
  std::fclose(s.file);
  if (!ok) return Status::error("%s: PNG: %s", path.c_str(), s.error.message);
  return Status::success();
}

bool write_png_rows(PngWriteState& s, std::FILE* file, ConstImageU8 image) {
  s.png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &s.error, on_error, on_warning);
  if (!s.png) return false;
  s.info = png_create_info_struct(s.png);
  if (!s.info) return false;
  if (setjmp(png_jmpbuf(s.png))) return false;
  png_init_io(s.png, file);
  png_set_IHDR(s.png, s.info, png_uint_32(image.width), png_uint_32(image.height), 8,
               image.channels == 1 ? PNG_COLOR_TYPE_GRAY : PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(s.png, s.info);
  for (int y = 0; y < image.height; ++y) png_write_row(s.png, image.row(y));
  png_write_end(s.png, nullptr);
  return true;
}

}  // namespace

bool PngDecoder::handles(const std::string& path) const { return path.ends_with(".png") || path.ends_with(".PNG"); }

Status PngDecoder::probe(const std::string& path, int& width, int& height, int& channels) const {
  PngReadState s;
  Status status = read_png_file(path, nullptr, s);
  width = s.width;
  height = s.height;
  channels = s.channels;
  return status;
}

Status PngDecoder::decode(const std::string& path, ImageU8 out) const {
  PngReadState s;
  return read_png_file(path, &out, s);
}

Status write_png(const std::string& path, ConstImageU8 image) {
  if (image.empty() || (image.channels != 1 && image.channels != 3))
    return Status::error("%s: not written: image must be non-empty with 1 or 3 channels", path.c_str());
  // Inputs are checked above, so a libpng error here is an I/O error, reported as one.
  return hal::write_file_with(path, [&](std::FILE* file) {
    PngWriteState s;
    const bool ok = write_png_rows(s, file, image);
    png_destroy_write_struct(&s.png, &s.info);
    return ok;
  });
}

}  // namespace dub4::host
