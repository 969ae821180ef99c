#include <algorithm>
#include <cmath>
#include <filesystem>
#include <utility>

#include "hal/log/pnm_io.h"
#include "hal/log/stereo_log.h"
#include "hal/log/text_io.h"

namespace dub4::hal {
namespace {

namespace fs = std::filesystem;

// Frame files are NNNNNN.d4i, .ppm, .pgm or .png; returns the frame index, or -1 for any other name.
int frame_index(const std::string& name) {
  if (name.size() != 10 || name[6] != '.') return -1;
  const std::string ext = name.substr(7);
  if (ext != kCompressedFrameExtension && ext != "ppm" && ext != "pgm" && ext != "png") return -1;
  int index = 0;
  for (int i = 0; i < 6; ++i) {
    if (name[i] < '0' || name[i] > '9') return -1;
    index = index * 10 + (name[i] - '0');
  }
  return index;
}

}  // namespace

Status read_groundtruth(const std::string& path, const std::vector<double>& times,
                        std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>>& out) {
  out.clear();
  Status s = for_each_data_line(path, [&](int line, const std::string& text) {
    double v[8];  // TUM: t x y z qx qy qz qw
    if (!parse_numbers(text, v, 8)) return Status::error("%s:%d: expected 't x y z qx qy qz qw'", path.c_str(), line);
    const std::size_t k = out.size();
    if (k >= times.size())
      return Status::error("%s:%d: more poses than the %zu frames of times.txt", path.c_str(), line, times.size());
    if (!(std::abs(v[0] - times[k]) <= 1e-6))
      return Status::error("%s:%d: time %.9f does not match times.txt %.9f", path.c_str(), line, v[0], times[k]);
    Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    if (!(std::abs(q.norm() - 1.0) <= 1e-3)) return Status::error("%s:%d: quaternion is not unit", path.c_str(), line);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = q.normalized().toRotationMatrix();
    T.translation() = Eigen::Vector3d(v[1], v[2], v[3]);
    out.push_back(T);
    return Status::success();
  });
  if (s && out.size() != times.size())
    return Status::error("%s: %zu poses for %zu frames", path.c_str(), out.size(), times.size());
  return s;
}

namespace {

// `expected_channels` 0 accepts 1 or 3.
Status check_shape(const std::string& path, int width, int height, int channels, const StereoCalib& calib,
                   int expected_channels) {
  if (width != calib.width || height != calib.height)
    return Status::error("%s: image is %dx%d, calib says %dx%d", path.c_str(), width, height, calib.width,
                         calib.height);
  if (channels != 1 && channels != 3) return Status::error("%s: %d channels, not 1 or 3", path.c_str(), channels);
  if (expected_channels != 0 && channels != expected_channels)
    return Status::error("%s: image has %d channels, expected %d", path.c_str(), channels, expected_channels);
  return Status::success();
}

// Checks the header against calib (and `expected_channels` unless 0), reporting the file's channels;
// then, if `out` is given, decodes into it (no allocation for PPM/PGM and .d4i).
Status read_image(const std::string& path, const ImageDecoder* png, CompressedFrameReader& d4i,
                  const StereoCalib& calib, int expected_channels, int& channels, const ImageU8* out) {
  int width = 0, height = 0;
  if (path.ends_with(kCompressedFrameExtension)) {
    Status s = d4i.probe(path, width, height, channels);
    if (s) s = check_shape(path, width, height, channels, calib, expected_channels);
    return s && out ? d4i.read(path, *out) : s;
  }
  if (png && png->handles(path)) {
    Status s = png->probe(path, width, height, channels);
    if (s) s = check_shape(path, width, height, channels, calib, expected_channels);
    return s && out ? png->decode(path, *out) : s;
  }
  PnmFile file;
  Status s = file.open(path.c_str());
  if (!s) return s;
  channels = file.channels();
  s = check_shape(path, file.width(), file.height(), channels, calib, expected_channels);
  return s && out ? file.read_pixels(*out) : s;
}

}  // namespace

Status list_frame_files(const std::string& dir, const ImageDecoder* png, std::vector<std::string>& out) {
  const fs::path side_dir(dir);
  std::error_code ec;
  if (!fs::is_directory(side_dir, ec)) return Status::error("%s: missing directory", side_dir.c_str());
  std::vector<std::pair<int, std::string>> frames;
  for (const fs::directory_entry& entry : fs::directory_iterator(side_dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.starts_with(".")) continue;
    const int index = frame_index(name);
    if (index < 0 || !entry.is_regular_file())
      return Status::error("%s: not a frame file (NNNNNN.d4i, .ppm, .pgm or .png)", entry.path().c_str());
    if (name.ends_with(".png") && !png)
      return Status::error("%s: PNG frame, but this build reads PPM/PGM only", entry.path().c_str());
    frames.emplace_back(index, entry.path().string());
  }
  if (ec) return Status::error("%s: cannot list: %s", side_dir.c_str(), ec.message().c_str());
  std::sort(frames.begin(), frames.end());
  out.clear();
  for (std::size_t k = 0; k < frames.size(); ++k) {
    if (frames[k].first != int(k))
      return Status::error("%s: frame %06zu is %s (frames must be contiguous from 000000)", side_dir.c_str(), k,
                           frames[k].first < int(k) ? "duplicated" : "missing");
    out.push_back(frames[k].second);
  }
  return Status::success();
}

Status read_times(const std::string& path, std::vector<double>& out) {
  out.clear();
  return for_each_data_line(path, [&](int line, const std::string& text) {
    double t;
    if (!parse_numbers(text, &t, 1)) return Status::error("%s:%d: expected one time in seconds", path.c_str(), line);
    if (!out.empty() && !(t > out.back()))
      return Status::error("%s:%d: time %.9f is not after the previous %.9f", path.c_str(), line, t, out.back());
    out.push_back(t);
    return Status::success();
  });
}

Status StereoLogReader::open(const std::string& dir, StereoLogReader& out, const ImageDecoder* png) {
  const fs::path root(dir);
  StereoLogReader r;
  r.dir_ = dir;
  r.png_ = png;
  Status s = read_calib((root / "calib.yml").string(), r.calib_);
  if (s) s = read_meta((root / "meta.yml").string(), r.meta_);
  if (s) s = read_times((root / "times.txt").string(), r.times_);
  if (s) s = list_frame_files((root / "left").string(), png, r.left_paths_);
  if (s) s = list_frame_files((root / "right").string(), png, r.right_paths_);
  if (!s) return s;
  if (r.times_.empty()) return Status::error("%s: no frames", (root / "times.txt").c_str());
  if (r.left_paths_.size() != r.times_.size() || r.right_paths_.size() != r.times_.size())
    return Status::error("%s: left/ has %zu frames, right/ %zu, times.txt %zu", dir.c_str(), r.left_paths_.size(),
                         r.right_paths_.size(), r.times_.size());
  const fs::path gt_path = root / "groundtruth.txt";
  if (fs::exists(gt_path) && !(s = read_groundtruth(gt_path.string(), r.times_, r.gt_))) return s;
  if (r.meta_.log_format > kLogFormat)
    return Status::error("%s: log_format %d is newer than this build reads (%d)", (root / "meta.yml").c_str(),
                         r.meta_.log_format, kLogFormat);
  r.d4i_ = std::make_unique<CompressedFrameReader>(r.calib_.width, r.calib_.height);
  // The first pair stands for the log: later frames are checked as they are read.
  int right_channels = 0;
  if (!(s = read_image(r.left_paths_[0], png, *r.d4i_, r.calib_, 0, r.channels_, nullptr))) return s;
  if (!(s = read_image(r.right_paths_[0], png, *r.d4i_, r.calib_, r.channels_, right_channels, nullptr))) return s;
  out = std::move(r);
  return Status::success();
}

// No allocation on this path for PPM/PGM and .d4i: paths are prebuilt, PnmFile reads into the buffers
// directly, and the compressed-frame reader's buffer and decoder were sized at open.
Status StereoLogReader::read_frame(int i, ImageU8 left, ImageU8 right) const {
  if (i < 0 || i >= frame_count())
    return Status::error("%s: frame %d out of range [0, %d)", dir_.c_str(), i, frame_count());
  for (const ImageU8* out : {&left, &right}) {
    const std::string& path = out == &left ? left_paths_[i] : right_paths_[i];
    if (out->width != calib_.width || out->height != calib_.height)
      return Status::error("%s: buffer is %dx%d, calib says %dx%d", path.c_str(), out->width, out->height,
                           calib_.width, calib_.height);
    int channels = 0;
    Status s = read_image(path, png_, *d4i_, calib_, out->channels, channels, out);
    if (!s) return s;
  }
  return Status::success();
}

}  // namespace dub4::hal
