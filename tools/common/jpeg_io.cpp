#include "tools/common/jpeg_io.h"

#include <cerrno>
#include <csetjmp>
#include <cstdio>
#include <cstring>

#include <jpeglib.h>

#include "hal/log/text_io.h"

namespace dub4::host {
namespace {

using hal::Status;

// libjpeg reports errors through error_exit, which must not return: we longjmp back to the frame that
// called setjmp. As in png_io.cpp, everything that frame touches after setjmp lives in these structs
// (memory, not registers), and no object with a destructor lives in a frame libjpeg jumps out of.
struct JpegError {
  jpeg_error_mgr mgr;  // first member: libjpeg's pointer to it is a pointer to the whole struct
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX + 32] = "unknown libjpeg error";
  char warning[JMSG_LENGTH_MAX] = "";
};

[[noreturn]] void on_error(j_common_ptr cinfo) {
  auto* e = reinterpret_cast<JpegError*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, e->message);
  std::longjmp(e->jump, 1);
}

// level -1: a warning (corrupt or truncated data that libjpeg would paper over); keep the first.
// Trace messages (level >= 0) are ignored.
void on_message(j_common_ptr cinfo, int level) {
  auto* e = reinterpret_cast<JpegError*>(cinfo->err);
  if (level >= 0) return;
  if (e->mgr.num_warnings++ == 0) (*cinfo->err->format_message)(cinfo, e->warning);
}

struct JpegReadState {
  std::FILE* file = nullptr;
  jpeg_decompress_struct cinfo;
  JpegError error;
  bool created = false;
  int width = 0, height = 0, channels = 0;
};

// Reads the header and, if `out` is given, the pixels into it. False with s.error.message set.
bool read_jpeg(JpegReadState& s, const ImageU8* out) {
  s.cinfo.err = jpeg_std_error(&s.error.mgr);
  s.error.mgr.error_exit = on_error;
  s.error.mgr.emit_message = on_message;
  if (setjmp(s.error.jump)) return false;
  jpeg_create_decompress(&s.cinfo);
  s.created = true;
  jpeg_stdio_src(&s.cinfo, s.file);
  jpeg_read_header(&s.cinfo, TRUE);
  switch (s.cinfo.jpeg_color_space) {
    case JCS_GRAYSCALE:
      s.cinfo.out_color_space = JCS_GRAYSCALE;
      break;
    case JCS_YCbCr:
    case JCS_RGB:
      s.cinfo.out_color_space = JCS_RGB;
      break;
    default:
      std::snprintf(s.error.message, sizeof(s.error.message), "colour space %d (CMYK/YCCK) is not supported",
                    int(s.cinfo.jpeg_color_space));
      return false;
  }
  jpeg_calc_output_dimensions(&s.cinfo);
  s.width = int(s.cinfo.output_width);
  s.height = int(s.cinfo.output_height);
  s.channels = s.cinfo.output_components;
  if (s.error.mgr.num_warnings > 0) {
    std::snprintf(s.error.message, sizeof(s.error.message), "%s", s.error.warning);
    return false;
  }
  if (!out) return true;
  if (out->width != s.width || out->height != s.height || out->channels != s.channels) {
    std::snprintf(s.error.message, sizeof(s.error.message), "image is %dx%dx%d, buffer is %dx%dx%d", s.width,
                  s.height, s.channels, out->width, out->height, out->channels);
    return false;
  }
  jpeg_start_decompress(&s.cinfo);
  while (s.cinfo.output_scanline < s.cinfo.output_height) {
    JSAMPROW row = out->row(int(s.cinfo.output_scanline));
    jpeg_read_scanlines(&s.cinfo, &row, 1);
  }
  jpeg_finish_decompress(&s.cinfo);
  if (s.error.mgr.num_warnings > 0) {  // e.g. "Premature end of JPEG file": the rest was padded
    std::snprintf(s.error.message, sizeof(s.error.message), "corrupt data: %s", s.error.warning);
    return false;
  }
  return true;
}

Status read_jpeg_file(const std::string& path, const ImageU8* out, JpegReadState& s) {
  s.file = std::fopen(path.c_str(), "rb");
  if (!s.file) {
    if (errno == ENOENT) return Status::error("%s: missing", path.c_str());
    return Status::error("%s: cannot open: %s", path.c_str(), std::strerror(errno));
  }
  const bool ok = read_jpeg(s, out);
  if (s.created) jpeg_destroy_decompress(&s.cinfo);
  std::fclose(s.file);
  if (!ok) return Status::error("%s: JPEG: %s", path.c_str(), s.error.message);
  return Status::success();
}

struct JpegWriteState {
  jpeg_compress_struct cinfo;
  JpegError error;
  bool created = false;
};

bool write_jpeg_rows(JpegWriteState& s, std::FILE* file, ConstImageU8 image, int quality) {
  s.cinfo.err = jpeg_std_error(&s.error.mgr);
  s.error.mgr.error_exit = on_error;
  s.error.mgr.emit_message = on_message;
  if (setjmp(s.error.jump)) return false;
  jpeg_create_compress(&s.cinfo);
  s.created = true;
  jpeg_stdio_dest(&s.cinfo, file);
  s.cinfo.image_width = JDIMENSION(image.width);
  s.cinfo.image_height = JDIMENSION(image.height);
  s.cinfo.input_components = image.channels;
  s.cinfo.in_color_space = image.channels == 1 ? JCS_GRAYSCALE : JCS_RGB;
  jpeg_set_defaults(&s.cinfo);
  jpeg_set_quality(&s.cinfo, quality, TRUE);
  jpeg_start_compress(&s.cinfo, TRUE);
  while (s.cinfo.next_scanline < s.cinfo.image_height) {
    // libjpeg's API takes non-const rows; it does not write through them.
    JSAMPROW row = const_cast<JSAMPROW>(image.row(int(s.cinfo.next_scanline)));
    jpeg_write_scanlines(&s.cinfo, &row, 1);
  }
  jpeg_finish_compress(&s.cinfo);
  return true;
}

}  // namespace

bool JpegDecoder::handles(const std::string& path) const {
  for (const char* ext : {".jpg", ".jpeg", ".JPG", ".JPEG"})
    if (path.ends_with(ext)) return true;
  return false;
}

Status JpegDecoder::probe(const std::string& path, int& width, int& height, int& channels) const {
  JpegReadState s;
  Status status = read_jpeg_file(path, nullptr, s);
  width = s.width;
  height = s.height;
  channels = s.channels;
  return status;
}

Status JpegDecoder::decode(const std::string& path, ImageU8 out) const {
  JpegReadState s;
  return read_jpeg_file(path, &out, s);
}

Status write_jpeg(const std::string& path, ConstImageU8 image, int quality) {
  if (image.empty() || (image.channels != 1 && image.channels != 3))
    return Status::error("%s: not written: image must be non-empty with 1 or 3 channels", path.c_str());
  if (quality < 1 || quality > 100) return Status::error("%s: not written: quality %d outside 1 .. 100", path.c_str(), quality);
  return hal::write_file_with(path, [&](std::FILE* file) {
    JpegWriteState s;
    const bool ok = write_jpeg_rows(s, file, image, quality);
    if (s.created) jpeg_destroy_compress(&s.cinfo);
    return ok;
  });
}

}  // namespace dub4::host
