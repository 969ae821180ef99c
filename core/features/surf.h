#pragma once
// SURF-style blobs (Bay, Ess, Tuytelaars and Van Gool, CVIU 2008), the second point cue of Dub4
// (thesis §7.3.2: BRIEF finds corners, SURF blobs; both run on the grayscale and the
// illumination-invariant image). Upright only: the camera does not roll.
//
// Detector: Fast-Hessian. The determinant of the Hessian, from box-filter approximations of Dxx,
// Dyy and Dxy on the integral image (core/image/integral_image.h),
//   det = Dxx Dyy - (0.9 Dxy)^2,  each D normalised by the filter's area L^2 and by 255,
// over `octaves` x `scales` filter sizes: octave o has L = 3 (2^(o+1) (k + 1) + 1), k = 0 .. scales-1
// (9 15 21 27 / 15 27 39 51 / 27 51 75 99 for 3 x 4), sampled every init_sample 2^o pixels. The
// default init_sample = 2 is Bay's faster variant: octave 0 is sampled at every second pixel. A
// filter size shared by two octaves (15, 27, 51) is computed once, at the finer octave's rows.
// Keypoints are 3x3x3 maxima of det (ties: a sample must beat the neighbours before it in
// (layer, row, column) order and equal-or-beat those after, so plateaus give one keypoint), refined
// by a quadratic fit in x, y and scale (Brown and Lowe 2002) and rejected when the fitted peak lies
// more than half a sample from the maximum in any of the three. Scale s = 1.2 L / 9 (Bay's sigma
// for the 9x9 filter), with L interpolated between the octave's filter sizes. Note that det of these
// box filters peaks on a Gaussian blob of sigma b at s = 0.72 - 0.78 b (continuous box sums: 0.78 at
// b = 2.5, 0.68 for large b), so s is proportional to, not equal to, a blob's sigma.
//
// Thresholds that survive low contrast: det scales with the square of contrast, so a fixed
// threshold tuned for daylight starves in fog, dusk or night. Instead the extractor keeps the
// `max_keypoints` strongest maxima above a small absolute floor (`min_response` 1e-6 is 1/400 of
// the usual SURF threshold 4e-4 in these units, so a blob at that threshold still passes at 1/20 of
// its contrast; the floor only rejects flat image), spread over a grid_cols x grid_rows
// grid: each cell keeps its per_cell strongest, and the output takes every cell's best, then every
// cell's second best, and so on (the rule of core/features/grid_bucketing.h), the strongest first
// within the last rank that fits. Scaling an image's contrast leaves the order of det unchanged (up
// to 8-bit rounding), so a low-contrast image yields the same number of keypoints, mostly the same
// ones. Strength order (total): raw det, then the discrete maximum's smaller y, x, filter size, octave.
//
// Descriptor: upright SURF-64. A 20 s window around the keypoint is sampled on a 20 x 20 grid of
// spacing s' = max(1, round(s)) pixels; at each sample Haar wavelets of side 2 s' give dx, dy,
// weighted by a Gaussian of sigma 3.3 samples centred on the keypoint; each of the 4 x 4 subregions
// of 5 x 5 samples sums dx, dy, |dx|, |dy|. The 64 values are L2-normalised and quantised to int8
// as round(127 v) (|v| <= 1, so nothing clips); surf_distance2 / 127^2 approximates the squared L2
// distance of the unit vectors. Boxes are clipped to the image (outside contributes zero). It is
// invariant to brightness offset (Haar responses are differences) and gain (normalisation).
//
// Speed: the Hessian rows and the non-maximum test are plain loops the compiler vectorises (each of
// the 32 integral-image taps is a contiguous stream, thanks to the column-split integral image); on
// x86-64 GCC adds an AVX2 clone of both, chosen at load time. Integer sums are exact and the float
// steps are the same IEEE operations in either clone (no FMA), so both give the same bits. The
// descriptor and surf_distance2 use OpenCV's 128-bit universal intrinsics (SSE2 / NEON).
// docs/BENCHMARKS.md "Issue #8 (issue 11): SURF-style blobs" has the figures.
//
// Fixed memory: the constructor allocates every buffer for its image size; extract() allocates
// nothing and is deterministic (same image, same output, bit for bit). Not thread-safe: one
// extractor per thread (each cue of the localiser owns one).
#include <cstdint>
#include <memory>
#include <vector>

#include "core/features/keypoint.h"
#include "core/image/image_view.h"
#include "core/image/integral_image.h"

namespace dub4 {

struct SurfConfig {
  int octaves = 3;             // 1 .. 4
  int scales = 4;              // filters per octave, 3 .. 6 (maxima are taken on the inner ones)
  int init_sample = 2;         // sampling step of octave 0 in pixels: 1 or 2
  float min_response = 1e-6f;  // absolute floor on det (image in [0, 1]); see the header comment
  int max_keypoints = 400;     // capacity: at most this many keypoints per image
  int grid_cols = 8;           // selection grid, 1 .. 64 each way
  int grid_rows = 6;
  int per_cell = 16;           // at most this many keypoints per cell, >= 1
  int border = 8;              // no keypoint centre within this many pixels of an edge, >= 0
};

// Null if cfg is usable, else a message naming the first bad field.
const char* surf_config_error(const SurfConfig& cfg);

struct SurfKeypoint {
  float x = 0, y = 0;           // sub-pixel position, pixel centres at integers
  float scale = 0;              // s = 1.2 L / 9, in pixels
  float response = 0;           // det of the Hessian at the discrete maximum (normalised)
  std::int8_t laplacian = 0;    // sign of Dxx + Dyy: -1 bright blob on dark, +1 dark on bright
};

// Sum of squared differences of the 64 int8 values (exact, int32). SIMD through OpenCV's universal
// intrinsics; equal to the scalar sum for every input.
int surf_distance2(const SurfDescriptor& a, const SurfDescriptor& b);

class SurfExtractor {
 public:
  // Allocates everything extract() needs for width x height images. An invalid config or size makes
  // an extractor whose extract() returns -1 (error() says why).
  SurfExtractor(int width, int height, const SurfConfig& cfg);
  ~SurfExtractor();
  SurfExtractor(const SurfExtractor&) = delete;
  SurfExtractor& operator=(const SurfExtractor&) = delete;

  // Detects and describes on a one-channel 8-bit image of the constructor's size; writes at most
  // min(capacity, cfg.max_keypoints) keypoints and their descriptors, in the grid's rank order
  // (see above), and returns how many. -1 if the image or the extractor is invalid, or a pointer is
  // null while capacity > 0.
  int extract(ConstImageU8 img, SurfKeypoint* kps, SurfDescriptor* desc, int capacity);

  // Describes given keypoints on the image of the last extract() (e.g. another image's keypoints,
  // to compare descriptors at the same place). False if no image was extracted yet.
  bool describe(const SurfKeypoint* kps, int n, SurfDescriptor* desc) const;

  // What the constructor allocates for this size and configuration (the pod's memory budget); 0 when
  // the configuration or size is refused. Must follow the constructor.
  static std::size_t buffer_bytes(int width, int height, const SurfConfig& cfg);

  const SurfConfig& config() const { return cfg_; }
  const char* error() const { return error_; }
  int width() const { return width_; }
  int height() const { return height_; }
  // Maxima above the floor in the last extract(), before the grid's selection.
  int last_candidates() const { return last_candidates_; }

 private:
  struct Layer;
  struct Octave;
  struct Candidate;

  void compute_layer(Layer& layer);
  void find_maxima(const Octave& oct, int k);
  void offer(const Octave& oct, int k, int i, int j, float v);
  int select(SurfKeypoint* kps, int capacity);
  void describe_one(const SurfKeypoint& kp, SurfDescriptor& out) const;

  SurfConfig cfg_;
  const char* error_ = nullptr;
  int width_ = 0, height_ = 0;
  bool have_image_ = false;
  int last_candidates_ = 0;
  // Integral image by column phase: one table (init_sample 1) or the even/odd split (2).
  // Both phases live in one buffer with one stride, so a lookup is one offset.
  std::vector<std::uint32_t> ii_storage_;
  ImageU32 ii_[2];
  std::ptrdiff_t phase_offset_ = 0;  // elements from phase 0 to phase 1
  std::vector<Layer> layers_;
  std::vector<Octave> octaves_;
  std::vector<float> nms_rows_;         // 3 layers x 3 rows of a decimated octave, for find_maxima
  std::vector<std::uint8_t> nms_mask_;  // one row of find_maxima's candidates
  std::size_t nms_row_len_ = 0;
  std::vector<int> describe_order_;     // max_keypoints
  std::vector<int> cell_count_;         // grid_cols * grid_rows
  std::vector<Candidate> cell_best_;    // per_cell slots per cell, strongest first
  std::vector<Candidate> rank_scratch_;  // one rank of every cell
  float gauss_[20] = {};
};

}  // namespace dub4
