#pragma once
// A place-dependent patch detector (thesis §6.2): a linear SVM over the ACF cells of a 64x64 or
// 32x128 pixel window (16x16 or 8x32 cells of 10 channels), with int8 weights, and its landmark
// l = {d, X}: X = (x, y, z, w) in its place's vehicle frame. The pod scores it by correlating the
// weights with the live ACF image inside a window predicted from the prior and takes the best position
// (each landmark is locally unique): one association (u, v) <-> X. Allocation-free.
#include <Eigen/Core>
#include <array>
#include <cmath>
#include <cstdint>

#include "core/patch/acf.h"
#include "core/patch/linear_svm.h"

namespace dub4 {

constexpr int kPatchMaxCells = 256;  // 16 x 16 = 8 x 32
constexpr int kPatchMaxWeights = kPatchMaxCells * kAcfChannels;

struct PatchDetector {
  std::uint8_t cells_w = 16, cells_h = 16;
  float scale = 0;  // score = scale * sum(w_i * a_i) + bias, with a_i the ACF bytes (0..255)
  float bias = 0;
  // Row-major over cells (row r, cell c, channel k): w[(r * cells_w + c) * kAcfChannels + k].
  std::array<std::int8_t, kPatchMaxWeights> w{};
  int weight_count() const { return int(cells_w) * int(cells_h) * kAcfChannels; }
  int width_px() const { return int(cells_w) * kAcfCell; }
  int height_px() const { return int(cells_h) * kAcfCell; }
};

struct PatchLandmark {
  Eigen::Vector4f X = Eigen::Vector4f(0, 0, 0, 1);  // in its place's vehicle frame; w = 0: at infinity
  PatchDetector detector;
};

// The SVM's weights over features a_i / 255 (what mining trains on: acf_patch_features), quantised to
// int8 with one scale, so that detector_score() reproduces svm.score() to within the quantisation.
PatchDetector quantise_detector(const LinearSvm& svm, int cells_w, int cells_h);

// Features of the window whose top-left cell is (cx, cy): weight_count() floats a_i / 255 in the
// detector's order (the SVM's training rows). The window must lie inside the view.
void acf_patch_features(const AcfView& acf, int cx, int cy, int cells_w, int cells_h, float* out);

// The integer correlation sum(w_i * a_i) at top-left cell (cx, cy); the window must lie inside.
std::int32_t detector_response(const AcfView& acf, const PatchDetector& d, int cx, int cy);
inline float detector_score(const AcfView& acf, const PatchDetector& d, int cx, int cy) {
  return d.scale * float(detector_response(acf, d, cx, cy)) + d.bias;
}

// The top-left cell of a window of `cells` whose centre is at pixel `px` (one axis): the inverse of
// PatchHit's u = 4 * cx + width_px / 2 - 0.5, rounded to the nearest cell.
inline int patch_cell_for_centre(double px, int cells) {
  return int(std::lround((px + 0.5) / kAcfCell - cells / 2.0));
}

struct PatchHit {
  bool found = false;  // some position of the search range fitted in the image
  float score = 0;     // the best score
  int cx = 0, cy = 0;  // its top-left cell
  // The window's centre in pixels, refined to a fraction of a cell by a parabola through the scores
  // of the best position's neighbours: u = 4 * (cx + dx) + width_px / 2 - 0.5 (same for v).
  float u = 0, v = 0;
  float second = -1e30f;  // best score at least `exclusion` cells from the best (aliasing; -1e30: none)
  float lowest = 0;       // the lowest score of the range: best - lowest is how much of a peak the best is
};

// Searches top-left cells cx in [cx0, cx1], cy in [cy0, cy1] (clipped so the window stays in the
// view). exclusion: cells around the best position ignored when finding `second` (0: not computed).
PatchHit detect_patch(const AcfView& acf, const PatchDetector& d, int cx0, int cy0, int cx1, int cy1,
                      int exclusion = 0);

}  // namespace dub4
