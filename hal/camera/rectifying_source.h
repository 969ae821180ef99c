#pragma once
// A stereo log as rectified frames, whatever its calib.yml model: a rectified log passes through; a
// raw_stereo log (docs/LOG_FORMAT.md) is rectified with maps built once at open. read_frame reads the
// raw pair into buffers preallocated at open and remaps into the caller's, so it allocates nothing
// for PPM/PGM frames.
#include <cstdint>
#include <string>
#include <vector>

#include "core/camera/rectification.h"
#include "hal/log/stereo_log.h"

namespace dub4::hal {

class RectifyingSource {
 public:
  // Opens the log as StereoLogReader::open does (`png` may be null), then, if calib.yml is raw_stereo,
  // computes the rectification and builds the maps and raw buffers.
  static Status open(const std::string& dir, RectifyingSource& out, const ImageDecoder* png = nullptr);

  int frame_count() const { return log_.frame_count(); }
  int channels() const { return log_.channels(); }
  const StereoCalib& calib() const { return rect_.calib; }            // of the frames read_frame delivers
  bool rectifying() const { return raw_; }                            // the log holds raw frames
  const StereoRectification& rectification() const { return rect_; }  // identity rotations if not raw
  const StereoLogReader& log() const { return log_; }                 // times, ground truth, meta

  // Fills left and right (each calib().width x height x channels(), caller-owned) with rectified frame i.
  // Uses the internal raw buffers, so one source serves one thread.
  Status read_frame(int i, ImageU8 left, ImageU8 right);

 private:
  StereoLogReader log_;
  bool raw_ = false;
  RawStereoRig rig_;
  StereoRectification rect_;
  RectifyMaps left_maps_, right_maps_;
  std::vector<std::uint8_t> raw_left_, raw_right_;
};

}  // namespace dub4::hal
