#pragma once
// The stereo log on disk (docs/LOG_FORMAT.md):
//   DIR/calib.yml  DIR/meta.yml  DIR/times.txt  [DIR/groundtruth.txt]
//   DIR/left/NNNNNN.d4i|ppm|pgm|png  DIR/right/NNNNNN.d4i|ppm|pgm|png
// Log format 2 writes losslessly compressed .d4i frames (hal/log/compressed_frame.h); format 1 logs
// (PPM/PGM, or PNG on host tools) still read. Reading fills caller-owned, preallocated buffers;
// every error names the file and what is wrong.
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "core/camera/rectification.h"
#include "core/camera/stereo_calib.h"
#include "core/image/image_view.h"
#include "hal/log/compressed_frame.h"
#include "hal/log/status.h"

namespace dub4::hal {

// meta.yml `log_format`: 1 (absent) = PPM/PGM/PNG frames; 2 = compressed .d4i frames. Readers of
// format 2 read both; a log of a later format is refused.
constexpr int kLogFormat = 2;

// What a log says about itself: how it was made. Free text fields are single-line.
struct LogMeta {
  std::string condition = "unknown";  // e.g. overcast, night; "real" for imported data
  std::uint64_t seed = 0;             // traverse seed (sim)
  int world = 0;                      // world id (sim)
  std::string route = "";             // route name, e.g. town-loop-1000m, kitti-excerpt
  std::string source = "";            // generator and version, or import source path
  std::string params_hash = "";       // hash of every parameter that produced the log (render cache key)
  int log_format = kLogFormat;        // set by StereoLogWriter from the frames it writes
  // Lateral offset profile: knots (arc length s metres, offset metres, + = right of lane centre).
  std::vector<double> lateral_s, lateral_offset;
};

// Decodes an image file of another format (PNG, in host tools) into a caller-owned buffer.
// Must fill `out` (already sized to the log's image size, 1 or 3 channels) or return an error.
class ImageDecoder {
 public:
  virtual ~ImageDecoder() = default;
  virtual bool handles(const std::string& path) const = 0;
  // Reports the file's size and channels (1 gray, 3 RGB) without decoding pixels.
  virtual Status probe(const std::string& path, int& width, int& height, int& channels) const = 0;
  virtual Status decode(const std::string& path, ImageU8 out) const = 0;
};

class StereoLogReader {
 public:
  // Reads calib.yml, meta.yml, times.txt, groundtruth.txt (if present) and lists frames; checks that
  // left/ and right/ hold the same frames and that the first image matches calib's size.
  // `png` may be null (pod); then PNG frames are an error.
  static Status open(const std::string& dir, StereoLogReader& out, const ImageDecoder* png = nullptr);

  int frame_count() const { return int(times_.size()); }
  int channels() const { return channels_; }  // 1 or 3, of the image files
  const StereoCalib& calib() const { return calib_; }
  const LogMeta& meta() const { return meta_; }
  double time(int i) const { return times_[i]; }
  bool has_ground_truth() const { return !gt_.empty(); }
  const Eigen::Isometry3d& ground_truth(int i) const { return gt_[i]; }  // T_world_vehicle at frame i
  const std::string& dir() const { return dir_; }

  // Fills left and right (each width x height x channels(), caller-owned). No allocation (PPM/PGM
  // and .d4i; the decoder's buffers are sized at open). Not for concurrent calls on one reader.
  Status read_frame(int i, ImageU8 left, ImageU8 right) const;

 private:
  std::string dir_;
  StereoCalib calib_;
  LogMeta meta_;
  int channels_ = 0;
  std::vector<double> times_;
  std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>> gt_;
  std::vector<std::string> left_paths_, right_paths_;
  const ImageDecoder* png_ = nullptr;
  mutable std::unique_ptr<CompressedFrameReader> d4i_;  // file buffer and decoder, sized from calib
};

// Writes a log into DIR.partial and renames it to DIR only on commit(), so a crash or error never
// leaves a half log under the final name. An existing DIR is replaced only at commit.
// Any error from open, write_frame or commit aborts the log: DIR.partial is removed, DIR untouched.
enum class FrameFormat {
  kCompressed,  // NNNNNN.d4i, lossless (log format 2): the default
  kPnm,         // NNNNNN.ppm / .pgm (log format 1), for tests of old logs and tools that want raw files
};

class StereoLogWriter {
 public:
  ~StereoLogWriter();  // removes DIR.partial if not committed
  // meta.log_format is set from `format`.
  Status open(const std::string& dir, const StereoCalib& calib, const LogMeta& meta,
              FrameFormat format = FrameFormat::kCompressed);
  // Images are width x height, 1 channel or 3. T_world_vehicle optional.
  Status write_frame(double time, ConstImageU8 left, ConstImageU8 right,
                     const Eigen::Isometry3d* T_world_vehicle = nullptr);
  // Another file for the log's directory, published with it (e.g. the simulator's route.txt): a plain
  // name, none of the log's own files.
  Status add_file(const std::string& name, const std::string& contents);
  Status commit();
  int frames_written() const { return frames_; }

 private:
  std::string dir_, partial_;
  StereoCalib calib_;
  LogMeta meta_;
  int frames_ = 0;
  int channels_ = 0;  // of the first frame; every frame must match
  FrameFormat format_ = FrameFormat::kCompressed;
  lossless::Encoder encoder_;
  std::vector<std::uint8_t> encoded_;
  bool open_ = false, any_gt_ = false, all_gt_ = true;
  std::vector<double> times_;
  std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>> gt_;

  void abort();  // removes DIR.partial; the writer must be opened again
};

// validate_calib, plus invariance_alpha agreeing with eq. 2.46 for the wavelengths (within 1e-3):
// a calibration whose alpha belongs to another camera must not pass. nullptr if usable.
const char* validate_log_calib(const StereoCalib& calib);

// times.txt: one time in seconds per line, strictly increasing. Errors name file:line.
Status read_times(const std::string& path, std::vector<double>& out);

// groundtruth.txt (TUM: t x y z qx qy qz qw per line): one unit-quaternion pose per time of `times`, in
// order, each line's t equal to its frame's time (within 1e-6). Errors name file:line.
Status read_groundtruth(const std::string& path, const std::vector<double>& times,
                        std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>>& out);

// The frame files of one camera directory: every visible entry is NNNNNN.d4i, .ppm, .pgm or .png, numbered
// contiguously from 000000; `out` holds their paths in frame order. PNG is an error without `png`.
Status list_frame_files(const std::string& dir, const ImageDecoder* png, std::vector<std::string>& out);

// calib.yml in either model (docs/LOG_FORMAT.md): rectified, or `model: raw_stereo` (two distorted
// pinhole cameras and their relative pose, rectified by hal before VO, see hal/camera/rectifying_source.h).
struct LogCalib {
  bool raw = false;   // model: raw_stereo; the log's images are unrectified
  RawStereoRig rig;   // raw only: the cameras as recorded
  StereoCalib calib;  // rectified: as stored, or for raw what compute_rectification gives (same image size)
};
Status read_log_calib(const std::string& path, LogCalib& out);
// Writes the raw_stereo model; refuses a rig that does not rectify or channels that do not match alpha.
Status write_raw_calib(const std::string& path, const RawStereoRig& rig,
                       const std::array<double, 3>& channel_wavelength_nm, double invariance_alpha);

// calib.yml and meta.yml alone (OpenCV FileStorage YAML, read by core/common/yaml_text.h's reader,
// the file at most yaml::Limits{}.max_bytes). For a raw_stereo calib.yml, read_calib gives the
// rectified calibration (so StereoLogReader opens raw logs), but the frames are still raw: read them
// through RectifyingSource, or check read_log_calib(...).raw.
Status read_calib(const std::string& path, StereoCalib& out);
Status write_calib(const std::string& path, const StereoCalib& calib);
Status read_meta(const std::string& path, LogMeta& out);
Status write_meta(const std::string& path, const LogMeta& meta);

// The same from memory: what read_log_calib and read_meta do after reading the file. `name` (the
// file's path) starts every error message. Never throw, hang or crash on any text; these names are
// the fuzz targets' entry points (issue 14), keep them stable.
Status parse_calibration_text(std::string_view text, const std::string& name, LogCalib& out);
Status parse_meta_text(std::string_view text, const std::string& name, LogMeta& out);

}  // namespace dub4::hal
