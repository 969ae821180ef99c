#include "tools/place/image_sequence.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <system_error>

#include "tools/common/jpeg_io.h"
#include "tools/common/png_io.h"

namespace dub4::place {

namespace fs = std::filesystem;
using hal::Status;

namespace {

constexpr std::int64_t kMaxPixels = std::int64_t(1) << 26;  // 64 Mpx: a larger "image" is a damaged header

const host::PngDecoder& png_decoder() {
  static const host::PngDecoder d;
  return d;
}
const host::JpegDecoder& jpeg_decoder() {
  static const host::JpegDecoder d;
  return d;
}

const hal::ImageDecoder* decoder_for(const std::string& path) {
  if (png_decoder().handles(path)) return &png_decoder();
  if (jpeg_decoder().handles(path)) return &jpeg_decoder();
  return nullptr;
}

Status open_folder(const std::string& dir, std::vector<std::string>& names) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return Status::error("%s: missing directory", dir.c_str());
  std::vector<std::string> found;
  for (const fs::directory_entry& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.starts_with(".")) continue;
    if (!entry.is_regular_file(ec) || !decoder_for(name))
      return Status::error("%s: not an image file (an image folder holds only *.png, *.jpg or *.jpeg files)",
                           entry.path().c_str());
    found.push_back(name);
  }
  if (ec) return Status::error("%s: cannot list: %s", dir.c_str(), ec.message().c_str());
  if (found.empty()) return Status::error("%s: no images (*.png, *.jpg, *.jpeg)", dir.c_str());
  std::sort(found.begin(), found.end());  // byte order of the names
  names.clear();
  for (const std::string& n : found) names.push_back((fs::path(dir) / n).string());
  return Status::success();
}

}  // namespace

void OwnedImage::resize(int w, int h, int c) {
  width = w;
  height = h;
  channels = c;
  pixels.assign(std::size_t(w) * std::size_t(h) * std::size_t(c), 0);
}

bool is_log_dir(const std::string& dir) {
  std::error_code ec;
  return fs::is_regular_file(fs::path(dir) / "calib.yml", ec);
}

Status ImageSequence::open(const std::string& dir, double spacing_m, ImageSequence& out) {
  ImageSequence s;
  s.dir_ = dir;
  if (!is_log_dir(dir)) {
    if (Status st = open_folder(dir, s.names_); !st) return st;
    out = std::move(s);
    return Status::success();
  }
  if (!(spacing_m >= 0)) return Status::error("%s: spacing %g m must be >= 0", dir.c_str(), spacing_m);
  auto log = std::make_shared<hal::StereoLogReader>();
  if (Status st = hal::StereoLogReader::open(dir, *log, &png_decoder()); !st) return st;
  if (spacing_m > 0 && !log->has_ground_truth())
    return Status::error("%s: no groundtruth.txt, so the log cannot be sampled by distance (--spacing 0 takes "
                         "every frame)",
                         dir.c_str());
  double path = 0, next = 0;
  for (int f = 0; f < log->frame_count(); ++f) {
    if (f > 0 && log->has_ground_truth())
      path += (log->ground_truth(f).translation() - log->ground_truth(f - 1).translation()).norm();
    if (spacing_m > 0 && path < next) continue;
    s.frames_.push_back(f);
    s.distances_.push_back(path);
    s.names_.push_back(dir + "/left frame " + std::to_string(f));
    // The next sample is the next multiple of the spacing not yet reached (a jump of more than one
    // spacing between frames skips the multiples it passed).
    if (spacing_m > 0) next = (std::floor(path / spacing_m) + 1) * spacing_m;
  }
  const StereoCalib& c = log->calib();
  s.right_ = std::make_shared<OwnedImage>();
  s.right_->resize(c.width, c.height, log->channels());
  s.log_ = std::move(log);
  out = std::move(s);
  return Status::success();
}

Status ImageSequence::read(int i, OwnedImage& out) const {
  if (i < 0 || i >= size()) return Status::error("%s: no image %d (the sequence has %d)", dir_.c_str(), i, size());
  if (log_) {
    const StereoCalib& c = log_->calib();
    if (out.width != c.width || out.height != c.height || out.channels != log_->channels())
      out.resize(c.width, c.height, log_->channels());
    return log_->read_frame(frames_[std::size_t(i)], out.view(), right_->view());
  }
  const std::string& path = names_[std::size_t(i)];
  const hal::ImageDecoder* d = decoder_for(path);
  int w = 0, h = 0, ch = 0;
  if (Status st = d->probe(path, w, h, ch); !st) return st;
  if (w <= 0 || h <= 0 || (ch != 1 && ch != 3))
    return Status::error("%s: image is %dx%d with %d channels (want 1 or 3)", path.c_str(), w, h, ch);
  if (std::int64_t(w) * h > kMaxPixels)
    return Status::error("%s: image is %dx%d, more than %lld pixels", path.c_str(), w, h, (long long)kMaxPixels);
  if (out.width != w || out.height != h || out.channels != ch) out.resize(w, h, ch);
  return d->decode(path, out.view());
}

}  // namespace dub4::place
