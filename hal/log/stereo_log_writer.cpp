#include <cmath>
#include <cstdio>
#include <filesystem>

#include "hal/log/pnm_io.h"
#include "hal/log/stereo_log.h"
#include "hal/log/text_io.h"

namespace dub4::hal {
namespace {

namespace fs = std::filesystem;

std::string times_text(const std::vector<double>& times) {
  std::string text;
  char line[64];
  for (double t : times) {
    std::snprintf(line, sizeof(line), "%.9f\n", t);
    text += line;
  }
  return text;
}

// TUM format: t x y z qx qy qz qw.
std::string groundtruth_text(const std::vector<double>& times,
                             const std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>>& poses) {
  std::string text = "# t x y z qx qy qz qw (T_world_vehicle)\n";
  char line[256];
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const Eigen::Vector3d p = poses[k].translation();
    const Eigen::Quaterniond q(poses[k].linear());
    std::snprintf(line, sizeof(line), "%.9f %.9f %.9f %.9f %.12f %.12f %.12f %.12f\n", times[k], p.x(), p.y(), p.z(),
                  q.x(), q.y(), q.z(), q.w());
    text += line;
  }
  return text;
}

// Every file, then every directory, of the finished log reaches the disk before the rename that
// publishes it: otherwise a power cut could leave a complete-looking DIR with empty files.
Status sync_tree(const std::string& root) {
  std::error_code ec;
  for (const fs::directory_entry& entry : fs::recursive_directory_iterator(root, ec)) {
    Status s = sync_path(entry.path().string());
    if (!s) return s;
  }
  if (ec) return Status::error("%s: cannot list: %s", root.c_str(), ec.message().c_str());
  return sync_path(root);
}

}  // namespace

StereoLogWriter::~StereoLogWriter() {
  if (open_) abort();
}

void StereoLogWriter::abort() {
  std::error_code ec;
  if (!partial_.empty()) fs::remove_all(partial_, ec);
  open_ = false;
}

Status StereoLogWriter::open(const std::string& dir, const StereoCalib& calib, const LogMeta& meta,
                             FrameFormat format) {
  if (open_) abort();
  std::string d = dir;
  while (d.size() > 1 && d.back() == '/') d.pop_back();
  if (d.empty() || d == "/") return Status::error("log directory name '%s' is not usable", dir.c_str());
  dir_ = d;
  partial_ = d + ".partial";
  calib_ = calib;
  meta_ = meta;
  format_ = format;
  meta_.log_format = format == FrameFormat::kCompressed ? kLogFormat : 1;
  frames_ = channels_ = 0;
  any_gt_ = false;
  all_gt_ = true;
  times_.clear();
  gt_.clear();
  std::error_code ec;
  fs::remove_all(partial_, ec);  // left by a crashed run
  if (!ec) fs::create_directories(fs::path(partial_) / "left", ec);
  if (!ec) fs::create_directories(fs::path(partial_) / "right", ec);
  if (ec) {
    Status s = Status::error("%s: cannot create: %s", partial_.c_str(), ec.message().c_str());
    abort();
    return s;
  }
  open_ = true;
  // write_calib refuses a calibration the reader would reject.
  Status s = write_calib(partial_ + "/calib.yml", calib_);
  if (s) s = write_meta(partial_ + "/meta.yml", meta_);
  if (!s) abort();
  return s;
}

Status StereoLogWriter::write_frame(double time, ConstImageU8 left, ConstImageU8 right,
                                    const Eigen::Isometry3d* T_world_vehicle) {
  if (!open_) return Status::error("%s: writer is not open", dir_.c_str());
  auto fail = [&](Status s) {
    abort();
    return s;
  };
  for (const ConstImageU8* image : {&left, &right}) {
    if (image->data == nullptr || image->width != calib_.width || image->height != calib_.height)
      return fail(Status::error("%s: frame %d: image is %dx%d, calib says %dx%d", dir_.c_str(), frames_,
                                image->width, image->height, calib_.width, calib_.height));
    if (image->channels != 1 && image->channels != 3)
      return fail(Status::error("%s: frame %d: %d channels, not 1 or 3", dir_.c_str(), frames_, image->channels));
  }
  const int channels = frames_ == 0 ? left.channels : channels_;
  if (left.channels != channels || right.channels != channels)
    return fail(Status::error("%s: frame %d: channels %d/%d, the log has %d", dir_.c_str(), frames_, left.channels,
                              right.channels, channels));
  if (!std::isfinite(time) || (!times_.empty() && !(time > times_.back())))
    return fail(Status::error("%s: frame %d: time %.9f is not after the previous one", dir_.c_str(), frames_, time));
  if (frames_ > 999999) return fail(Status::error("%s: more than 1000000 frames", dir_.c_str()));
  char name[32];
  const bool compressed = format_ == FrameFormat::kCompressed;
  std::snprintf(name, sizeof(name), "%06d.%s", frames_,
                compressed ? kCompressedFrameExtension : channels == 1 ? "pgm" : "ppm");
  auto write = [&](const std::string& path, ConstImageU8 image) {
    return compressed ? write_compressed_frame(path, image, encoder_, encoded_) : write_pnm(path, image);
  };
  Status s = write(partial_ + "/left/" + name, left);
  if (s) s = write(partial_ + "/right/" + name, right);
  if (!s) return fail(s);
  channels_ = channels;
  times_.push_back(time);
  if (T_world_vehicle) {
    any_gt_ = true;
    gt_.push_back(*T_world_vehicle);
  } else {
    all_gt_ = false;
  }
  ++frames_;
  return Status::success();
}

Status StereoLogWriter::add_file(const std::string& name, const std::string& contents) {
  if (!open_) return Status::error("%s: writer is not open", dir_.c_str());
  static const char* own[] = {"calib.yml", "meta.yml", "times.txt", "groundtruth.txt", "left", "right"};
  bool plain = !name.empty() && name[0] != '.' && name.find('/') == std::string::npos;
  for (const char* o : own) plain = plain && name != o;
  if (!plain) {
    abort();
    return Status::error("%s: '%s' cannot be added to a log", dir_.c_str(), name.c_str());
  }
  Status s = write_file(partial_ + "/" + name, contents.data(), contents.size());
  if (!s) abort();
  return s;
}

Status StereoLogWriter::commit() {
  if (!open_) return Status::error("%s: writer is not open", dir_.c_str());
  auto fail = [&](Status s) {
    abort();
    return s;
  };
  if (frames_ == 0) return fail(Status::error("%s: no frames written", dir_.c_str()));
  if (any_gt_ && !all_gt_)
    return fail(Status::error("%s: %zu of %d frames had ground truth; it must be all or none", dir_.c_str(),
                              gt_.size(), frames_));
  const std::string times = times_text(times_);
  Status s = write_file(partial_ + "/times.txt", times.data(), times.size());
  if (s && any_gt_) {
    const std::string gt = groundtruth_text(times_, gt_);
    s = write_file(partial_ + "/groundtruth.txt", gt.data(), gt.size());
  }
  if (s) s = sync_tree(partial_);
  if (!s) return fail(s);

  // Publish: DIR -> DIR.old, DIR.partial -> DIR, then drop DIR.old. A failure puts DIR back.
  const std::string old = dir_ + ".old";
  std::error_code ec;
  const bool replacing = fs::exists(dir_, ec);
  if (replacing) {
    fs::remove_all(old, ec);
    fs::rename(dir_, old, ec);
    if (ec) return fail(Status::error("%s: cannot move aside: %s", dir_.c_str(), ec.message().c_str()));
  }
  fs::rename(partial_, dir_, ec);
  if (ec) {
    Status err = Status::error("%s: cannot rename %s to it: %s", dir_.c_str(), partial_.c_str(), ec.message().c_str());
    std::error_code restore_ec;
    if (replacing) fs::rename(old, dir_, restore_ec);
    return fail(err);
  }
  open_ = false;
  const fs::path parent = fs::path(dir_).parent_path();
  s = sync_path(parent.empty() ? "." : parent.string());
  if (replacing) fs::remove_all(old, ec);
  return s;
}

}  // namespace dub4::hal
