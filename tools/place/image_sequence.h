#pragma once
// The image sequences of dub4-place: a folder of PNG or JPEG files taken in name order, or a stereo
// log (docs/LOG_FORMAT.md) whose left images are taken one every `spacing` metres of the log's ground
// truth. Sequence index i is what the evaluation compares (query i should find reference i within
// +-N), so a log must be sampled by distance: two traverses of one route drive it at different
// speeds, and equal frame numbers are not equal places. The ground truth only chooses which frames
// form the sequence (as the positions of a dataset's images do); place recognition never sees it.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/image/image_view.h"
#include "hal/log/stereo_log.h"

namespace dub4::place {

// An owned 8-bit image (1 or 3 channels).
struct OwnedImage {
  int width = 0, height = 0, channels = 0;
  std::vector<std::uint8_t> pixels;
  void resize(int w, int h, int c);
  ImageU8 view() { return make_view(pixels.data(), width, height, channels); }
  ConstImageU8 view() const { return make_view(pixels.data(), width, height, channels); }
};

// Whether `dir` is a stereo log (it holds calib.yml) rather than an image folder.
bool is_log_dir(const std::string& dir);

class ImageSequence {
 public:
  // dir: an image folder or a log. Folder: every visible entry must be a regular *.png / *.jpg /
  // *.jpeg file (hidden entries, names starting with '.', are skipped); anything else, or an empty
  // folder, is an error. Order: file names compared byte by byte. Log: spacing_m > 0 takes frame 0
  // and then, for k = 1, 2, ..., the first frame whose ground-truth path length from frame 0
  // (the sum of the distances between consecutive ground-truth positions) reaches k * spacing_m;
  // the log must have ground truth. spacing_m = 0 takes every frame.
  static hal::Status open(const std::string& dir, double spacing_m, ImageSequence& out);

  int size() const { return int(names_.size()); }
  bool from_log() const { return log_ != nullptr; }
  const std::string& dir() const { return dir_; }
  // Image i's file path (folder) or "DIR/left frame N" (log).
  const std::string& name(int i) const { return names_[std::size_t(i)]; }
  // Log only: the log frame of sequence index i, and the ground-truth path length there (metres).
  int log_frame(int i) const { return frames_[std::size_t(i)]; }
  double log_distance_m(int i) const { return distances_[std::size_t(i)]; }

  // Image i as stored (gray or RGB; a log's left image). Errors name the file.
  hal::Status read(int i, OwnedImage& out) const;

 private:
  std::string dir_;
  std::vector<std::string> names_;  // folder: paths; log: labels
  std::vector<int> frames_;         // log: frame of each index
  std::vector<double> distances_;   // log: path length of each index
  std::shared_ptr<hal::StereoLogReader> log_;
  std::shared_ptr<OwnedImage> right_;  // log: the right image read_frame also fills
};

}  // namespace dub4::place
