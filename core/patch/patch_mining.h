#pragma once
// Unsupervised mining of a place's patch landmarks (thesis §6.2.2, fig. 6.3), from one traverse, with
// no GPS and no ground truth: only the frames around the place and VO's motion between them.
//   1. Seeds: distinctive windows of the place's left image (most normalised-gradient energy, little
//      overlap), 64x64 and 32x128 pixels. Each gets a linear SVM: positives are the window in the image
//      and in darker, lighter, blurred and shifted copies of it; negatives are random windows of the
//      same image and of frames elsewhere in the traverse.
//   2. Consistency: the seed is found in the right image along the row, and its disparity refined to a
//      fraction of a pixel by block matching the window's pixels (ACF cells are 4 pixels: too coarse
//      for depth); that stereo point is its 3-D position. Then it searches every frame within near_m,
//      in both cameras, with no score threshold. A detector that does not fire where that one point
//      projects through VO's motion (high RMS, an outlier, behind the camera) is dropped.
//   3. Retraining with every observation as a positive and the windows beside each one as hard
//      negatives; the position is solved again and checked again.
//   4. Aliasing: in each frame within alias_m the detector searches a window as large as the pod's
//      largest; firing above alias_threshold away from where its point projects drops it.
//   The survivors, best detected first, up to max_detectors, are the place's bank. Host side (allocates).
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "core/camera/stereo_calib.h"
#include "core/geometry/camera.h"
#include "core/patch/acf.h"
#include "core/patch/patch_detector.h"

namespace dub4 {

struct PatchSize {
  int cells_w, cells_h, candidates;  // window in cells; how many seeds of this size
};

struct MiningConfig {
  PatchSize sizes[2] = {{16, 16, 130}, {8, 32, 70}};
  int candidate_stride = 2;        // cells between candidate windows
  float max_overlap = 0.25f;       // seeds of one size overlap less than this (intersection over union)
  int negatives = 160;             // random windows per size: half from the place's image, half elsewhere
  int seed_negatives = 64;         // of which the seed detectors train on this many (the retraining on all)
  float darker = 0.35f, lighter = 1.7f;  // synthetic variants: intensity scale
  int blur_radius = 2;             // box blur of the blurred variant
  int shift_px = 2;                // the shifted variant moves the image this far right and down
  SvmConfig svm;
  double near_m = 1.0, alias_m = 5.0;  // I1 and I2 of §6.2.2
  int stereo_search_cells = 24;    // disparity searched in the right image (cells)
  int block_search_px = 6;         // block matching around the ACF disparity, pixels either way
  float block_distinct = 0.9f;     // best SAD below this times the next best away from it
  int track_cells = 4;             // search radius around the projection in the frames within near_m
  int alias_cells = 8;             // ... in the frames within alias_m (at least the pod's window)
  float alias_threshold = 0.0f;    // a score above this away from the projection is an alias
  int alias_tolerance_cells = 2;   // how far from the projection a detection still counts as right
  int hard_negative_offset = 3;    // cells: the windows beside each observation, as hard negatives
  double max_rms_px = 2.5, max_residual_px = 5.0;  // the consistency test's
  double min_range_m = 2, max_range_m = 40;        // of the solved point from the place
  int min_observations = 4;        // observations of the point in the consistency solve
  int max_detectors = 100;         // the bank's size
  int border_cells = 1;            // seeds keep this far from the image edge
};

// One frame of the traverse near the place: its ACF images and VO's pose of its vehicle frame in the
// place's vehicle frame.
struct MiningFrame {
  AcfView left, right;
  Eigen::Isometry3d T_place_vehicle = Eigen::Isometry3d::Identity();
};

struct MiningStats {
  int seeds = 0, stereo = 0, consistent = 0, retrained = 0, unaliased = 0, kept = 0;
  MiningStats& operator+=(const MiningStats& o);
};

class PatchMiner {
 public:
  PatchMiner(const StereoCalib& calib, const MiningConfig& cfg);
  const MiningConfig& config() const { return cfg_; }

  // place_left, place_right: the place's stereo pair (the synthetic variants are made from the left,
  // the disparities are block-matched on both); frames[place] is the place itself (identity pose);
  // elsewhere: ACF images of frames away from the place (negatives). seed: the random windows'
  // stream. Returns the bank, X in the place's vehicle frame.
  std::vector<PatchLandmark> mine(ConstImageU8 place_left, ConstImageU8 place_right, bool rgb_order,
                                  const MiningFrame* frames, int n_frames, int place, const AcfView* elsewhere,
                                  int n_elsewhere, std::uint64_t seed, MiningStats* stats = nullptr);
  // Where point X (place frame) projects in frame f's camera; false behind the camera.
  bool project(const MiningFrame& f, int camera, const Eigen::Vector3d& X, double& u, double& v) const;

 private:
  StereoCalib calib_;
  MiningConfig cfg_;
  MonoCamera cam_;
  AcfExtractor acf_;
};

}  // namespace dub4
