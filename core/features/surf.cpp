#include "core/features/surf.h"

#include <opencv2/core/hal/intrin.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>

namespace dub4 {
namespace {

constexpr int kMaxOctaves = 4;
constexpr int kMaxScales = 6;
constexpr float kDxyWeight2 = 0.81f;  // Bay's relative weight 0.9 of the box Dxy, squared

int filter_size(int octave, int k) { return 3 * ((2 << octave) * (k + 1) + 1); }

int ceil_div(int a, int b) { return (a + b - 1) / b; }  // a >= 0, b > 0

// The 32 integral-image taps of one Hessian sample, as offsets (dx, dy) from its centre (x, y):
//   0-3   Dxx, whole box: columns [x-h, x+h], rows [y-l+1, y+l-1]  (corners x0y0 x1y0 x0y1 x1y1)
//   4-7   Dxx, middle lobe: columns [x-m, x+m], same rows
//   8-11  Dyy, whole box: columns [x-l+1, x+l-1], rows [y-h, y+h]
//   12-15 Dyy, middle lobe: same columns, rows [y-m, y+m]
//   16-31 Dxy, a 4 x 4 grid: rows y-l, y, y+1, y+l+1 by columns x-l, x, x+1, x+l+1 (tap 16 + 4 r + c)
// with L = 3 l the filter size, h = (L - 1) / 2 and m = (l - 1) / 2. Dxx = whole - 3 middle gives the
// lobes +1 -2 +1 of width l; Dxy's four l x l quadrants are separated by a one-pixel cross.
struct TapOffsets {
  int dx[32], dy[32];
};

TapOffsets tap_offsets(int L) {
  const int l = L / 3, h = (L - 1) / 2, m = (l - 1) / 2;
  TapOffsets t{};
  auto box = [&t](int i, int x0, int y0, int x1, int y1) {  // pixel box [x0, x1) x [y0, y1)
    t.dx[i] = x0, t.dy[i] = y0;
    t.dx[i + 1] = x1, t.dy[i + 1] = y0;
    t.dx[i + 2] = x0, t.dy[i + 2] = y1;
    t.dx[i + 3] = x1, t.dy[i + 3] = y1;
  };
  box(0, -h, -l + 1, h + 1, l);
  box(4, -m, -l + 1, m + 1, l);
  box(8, -l + 1, -h, l, h + 1);
  box(12, -l + 1, -m, l, m + 1);
  const int grid[4] = {-l, 0, 1, l + 1};
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) t.dx[16 + 4 * r + c] = grid[c], t.dy[16 + 4 * r + c] = grid[r];
  return t;
}

// Integer Dxx, Dyy, Dxy from the 32 tap values, ld(t) giving tap t (uint32 wrap-around cancels in
// the differences). One expression for the row kernel and for the trace at a keypoint.
template <typename T, typename Load>
inline void hessian_from_taps(Load ld, T& dxx, T& dyy, T& dxy) {
  const T wxx = ld(3) - ld(2) - ld(1) + ld(0), mxx = ld(7) - ld(6) - ld(5) + ld(4);
  const T wyy = ld(11) - ld(10) - ld(9) + ld(8), myy = ld(15) - ld(14) - ld(13) + ld(12);
  dxx = wxx - (mxx + mxx + mxx);
  dyy = wyy - (myy + myy + myy);
  // Dxy = TL + BR - TR - BL over the 4 x 4 grid g(r, c) = ld(16 + 4 r + c).
  const T tl = ld(21) - ld(20) - ld(17) + ld(16);
  const T tr = ld(23) - ld(22) - ld(19) + ld(18);
  const T bl = ld(29) - ld(28) - ld(25) + ld(24);
  const T br = ld(31) - ld(30) - ld(27) + ld(26);
  dxy = tl + br - tr - bl;
}

inline float det_from(float dxx, float dyy, float dxy) {
  const float a = dxx * dyy, b = dxy * dxy;
  return a - kDxyWeight2 * b;
}

}  // namespace

struct SurfExtractor::Layer {
  int L = 0;
  int yres = 0;             // pixels between buffer rows (columns are init_sample apart)
  int rows = 0, cols = 0;   // buffer size
  int r0 = 0, r1 = 0;       // rows computed: [r0, r1), where the whole filter is inside the image
  int c0 = 0, c1 = 0;       // columns computed; outside, det stays 0
  std::ptrdiff_t off[32] = {};  // tap t of the sample at buffer column c, row y: ii + y stride + c + off[t]
  std::vector<float> det;   // rows x cols
};

struct SurfExtractor::Octave {
  int index = 0;
  int step = 0;            // pixels between samples
  int rows = 0, cols = 0;  // sample grid
  int layer[kMaxScales] = {};
  int xs[kMaxScales] = {}, ys[kMaxScales] = {};  // sample (i, j) is buffer (i ys, j xs)
};

struct SurfExtractor::Candidate {
  SurfKeypoint kp;
  int x = 0, y = 0, L = 0, octave = 0;  // the discrete maximum, for the total order
};

namespace {

// Strength order: raw det, then smaller y, x, filter size, octave (all of the discrete maximum).
template <typename C>
bool stronger(const C& a, const C& b) {
  if (a.kp.response != b.kp.response) return a.kp.response > b.kp.response;
  if (a.y != b.y) return a.y < b.y;
  if (a.x != b.x) return a.x < b.x;
  if (a.L != b.L) return a.L < b.L;
  return a.octave < b.octave;
}

}  // namespace

const char* surf_config_error(const SurfConfig& cfg) {
  if (cfg.octaves < 1 || cfg.octaves > kMaxOctaves) return "surf: octaves must be 1 .. 4";
  if (cfg.scales < 3 || cfg.scales > kMaxScales) return "surf: scales must be 3 .. 6";
  if (cfg.init_sample != 1 && cfg.init_sample != 2) return "surf: init_sample must be 1 or 2";
  if (!(cfg.min_response >= 0) || !std::isfinite(cfg.min_response)) return "surf: min_response must be >= 0";
  if (cfg.max_keypoints < 1) return "surf: max_keypoints must be >= 1";
  if (cfg.grid_cols < 1 || cfg.grid_cols > 64 || cfg.grid_rows < 1 || cfg.grid_rows > 64)
    return "surf: grid_cols and grid_rows must be 1 .. 64";
  if (cfg.per_cell < 1) return "surf: per_cell must be >= 1";
  if (cfg.border < 0) return "surf: border must be >= 0";
  return nullptr;
}

int surf_distance2(const SurfDescriptor& a, const SurfDescriptor& b) {
#if CV_SIMD128
  cv::v_int32x4 acc = cv::v_setzero_s32();
  for (int i = 0; i < 64; i += 16) {
    const cv::v_int8x16 va = cv::v_load_aligned(a.v.data() + i), vb = cv::v_load_aligned(b.v.data() + i);
    cv::v_int16x8 a0, a1, b0, b1;
    cv::v_expand(va, a0, a1);
    cv::v_expand(vb, b0, b1);
    const cv::v_int16x8 d0 = a0 - b0, d1 = a1 - b1;
    acc += cv::v_dotprod(d0, d0) + cv::v_dotprod(d1, d1);
  }
  return cv::v_reduce_sum(acc);
#else
  int sum = 0;
  for (int i = 0; i < 64; ++i) {
    const int d = int(a.v[i]) - int(b.v[i]);
    sum += d * d;
  }
  return sum;
#endif
}

SurfExtractor::~SurfExtractor() = default;

SurfExtractor::SurfExtractor(int width, int height, const SurfConfig& cfg) : cfg_(cfg), width_(width), height_(height) {
  error_ = surf_config_error(cfg);
  if (error_ == nullptr && (width < 1 || height < 1)) error_ = "surf: image size must be positive";
  if (error_ != nullptr) return;

  const int P = cfg.init_sample;
  const std::ptrdiff_t stride = width / P + 1;
  ii_storage_.assign(std::size_t(P) * std::size_t(stride) * std::size_t(height + 1), 0u);
  phase_offset_ = stride * (height + 1);
  ii_[0] = {ii_storage_.data(), int(width / P + 1), height + 1, 1, stride};
  if (P == 2) ii_[1] = {ii_storage_.data() + phase_offset_, (width + 1) / 2, height + 1, 1, stride};

  layers_.reserve(std::size_t(cfg.octaves * cfg.scales));
  octaves_.resize(std::size_t(cfg.octaves));
  for (int o = 0; o < cfg.octaves; ++o) {
    Octave& oct = octaves_[std::size_t(o)];
    oct.index = o;
    oct.step = P << o;
    oct.rows = (height - 1) / oct.step + 1;
    oct.cols = (width - 1) / oct.step + 1;
    for (int k = 0; k < cfg.scales; ++k) {
      const int L = filter_size(o, k);
      int found = -1;
      for (std::size_t n = 0; n < layers_.size(); ++n)
        if (layers_[n].L == L) found = int(n);
      if (found < 0) {
        Layer layer;
        layer.L = L;
        layer.yres = oct.step;
        layer.rows = (height - 1) / layer.yres + 1;
        layer.cols = (width - 1) / P + 1;
        const int h = (L - 1) / 2;
        layer.r0 = ceil_div(h, layer.yres);
        layer.r1 = std::max(layer.r0, height - 1 - h >= 0 ? (height - 1 - h) / layer.yres + 1 : 0);
        layer.c0 = ceil_div(h, P);
        layer.c1 = std::max(layer.c0, width - 1 - h >= 0 ? (width - 1 - h) / P + 1 : 0);
        const TapOffsets taps = tap_offsets(L);
        for (int t = 0; t < 32; ++t) {
          const int phase = ((taps.dx[t] % P) + P) % P, q = (taps.dx[t] - phase) / P;  // P c + dx = P (c + q) + phase
          layer.off[t] = phase * phase_offset_ + std::ptrdiff_t(taps.dy[t]) * stride + q;
        }
        layer.det.assign(std::size_t(layer.rows) * std::size_t(layer.cols), 0.f);
        found = int(layers_.size());
        layers_.push_back(std::move(layer));
      }
      oct.layer[k] = found;
      oct.xs[k] = oct.step / P;
      oct.ys[k] = oct.step / layers_[std::size_t(found)].yres;
    }
  }

  nms_row_len_ = std::size_t((width - 1) / P + 1);  // octave 0's columns, the most of any octave
  nms_rows_.assign(9 * nms_row_len_, 0.f);
  nms_mask_.assign(nms_row_len_, 0);
  describe_order_.assign(std::size_t(cfg.max_keypoints), 0);
  const int cells = cfg.grid_cols * cfg.grid_rows;
  cell_count_.assign(std::size_t(cells), 0);
  cell_best_.resize(std::size_t(cells) * std::size_t(cfg.per_cell));
  rank_scratch_.resize(std::size_t(cells));
  for (int k = 0; k < 20; ++k) {
    const double d = k - 9.5, sigma = 3.3;
    gauss_[k] = float(std::exp(-d * d / (2 * sigma * sigma)));
  }
}

namespace {

// det of one layer's row: out[c] for c in [c0, c1), sample c's tap t at row[c + off[t]]. Plain code
// that the compiler vectorises (each tap is a contiguous stream over c); on x86-64 GCC also builds an
// AVX2 clone, picked at load time when the CPU has it. Integer sums are exact and the float steps are
// the same IEEE operations in every clone, so all clones give the same bits.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(DUB4_SURF_NO_AVX2_CLONE)
__attribute__((target_clones("avx2", "default")))
#endif
void hessian_row(const std::int32_t* __restrict row, const std::ptrdiff_t* __restrict off, int c0, int c1,
                 float scale, float* __restrict out) {
  std::ptrdiff_t o[32];
  for (int t = 0; t < 32; ++t) o[t] = off[t];
  const std::uint32_t* p = reinterpret_cast<const std::uint32_t*>(row);
  for (int c = c0; c < c1; ++c) {
    std::uint32_t ixx, iyy, ixy;  // unsigned: wrap-around is defined
    hessian_from_taps([p, c, &o](int t) { return p[c + o[t]]; }, ixx, iyy, ixy);
    out[c] = det_from(float(std::int32_t(ixx)) * scale, float(std::int32_t(iyy)) * scale,
                      float(std::int32_t(ixy)) * scale);
  }
}

}  // namespace

// One layer's det over its valid region. Each tap of consecutive samples is contiguous in one
// phase of the integral image, so a row is 32 streams of loads.
void SurfExtractor::compute_layer(Layer& layer) {
  const std::ptrdiff_t stride = ii_[0].stride;
  const float scale = 1.f / (255.f * float(layer.L) * float(layer.L));
  const std::int32_t* base = reinterpret_cast<const std::int32_t*>(ii_storage_.data());
  for (int r = layer.r0; r < layer.r1; ++r)
    hessian_row(base + std::ptrdiff_t(r) * layer.yres * stride, layer.off, layer.c0, layer.c1, scale,
                layer.det.data() + std::ptrdiff_t(r) * layer.cols);
}

namespace {

// The exact test of a sample that is >= its 26 neighbours: it must beat the neighbours before it in
// (layer, row, column) order and equal-or-beat those after. r[3 a + d] is row i + d - 1 of layer
// k + a - 1, contiguous over the octave's columns.
inline bool exact_maximum(const float* const* r, int j, float v) {
  for (int d = 0; d < 3; ++d)
    for (int dj = -1; dj <= 1; ++dj) {
      if (!(v > r[d][j + dj])) return false;       // the layer below
      if (!(v >= r[6 + d][j + dj])) return false;  // the layer above
    }
  const float* up = r[3];
  const float* mid = r[4];
  const float* down = r[5];
  return v > up[j - 1] && v > up[j] && v > up[j + 1] && v > mid[j - 1] && v >= mid[j + 1] && v >= down[j - 1] &&
         v >= down[j] && v >= down[j + 1];
}

// mask[j] = 1 where row r[4]'s sample j is above the floor and >= the max of its 3x3x3 block (the
// exact test follows), for j in [j0, j1]. Plain code the compiler vectorises, with an AVX2 clone as
// in hessian_row (comparisons and maxima are exact, so every clone gives the same mask).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(DUB4_SURF_NO_AVX2_CLONE)
__attribute__((target_clones("avx2", "default")))
#endif
void candidate_row(const float* const* r, int j0, int j1, float floor_v, std::uint8_t* __restrict mask) {
  const float* __restrict a0 = r[0];
  const float* __restrict a1 = r[1];
  const float* __restrict a2 = r[2];
  const float* __restrict b0 = r[3];
  const float* __restrict b1 = r[4];
  const float* __restrict b2 = r[5];
  const float* __restrict c0 = r[6];
  const float* __restrict c1 = r[7];
  const float* __restrict c2 = r[8];
  auto mx = [](float x, float y) { return x > y ? x : y; };
  auto max3 = [&mx](const float* __restrict q, int j) { return mx(mx(q[j - 1], q[j]), q[j + 1]); };
  for (int j = j0; j <= j1; ++j) {
    const float m = mx(mx(mx(max3(a0, j), max3(a1, j)), mx(max3(a2, j), max3(b0, j))),
                       mx(mx(max3(b1, j), max3(b2, j)), mx(mx(max3(c0, j), max3(c1, j)), max3(c2, j))));
    const float v = b1[j];
    mask[j] = std::uint8_t((v >= m) & (v > floor_v));
  }
}

}  // namespace

// 3x3x3 maxima of the octave's layer k (0 < k < scales - 1), offered to the grid. The rows of the
// three layers at the octave's sampling are contiguous (a layer shared with a finer octave is
// decimated into nms_rows_, three rows per layer, reused as i advances).
void SurfExtractor::find_maxima(const Octave& oct, int k) {
  const Layer& hi = layers_[std::size_t(oct.layer[k + 1])];
  if (hi.r1 <= hi.r0 || hi.c1 <= hi.c0) return;
  // Every neighbour must be inside the largest filter's computed region, and x, y outside the border.
  const int b = cfg_.border, S = oct.step;
  if (height_ - 1 - b < 0 || width_ - 1 - b < 0) return;
  const int ysh = oct.ys[k + 1], xsh = oct.xs[k + 1];
  const int i0 = std::max(ceil_div(hi.r0, ysh) + 1, ceil_div(b, S));
  const int i1 = std::min((hi.r1 - 1) / ysh - 1, (height_ - 1 - b) / S);  // inclusive
  const int j0 = std::max(ceil_div(hi.c0, xsh) + 1, ceil_div(b, S));
  const int j1 = std::min((hi.c1 - 1) / xsh - 1, (width_ - 1 - b) / S);
  if (i1 < i0 || j1 < j0) return;

  const std::size_t row_len = nms_row_len_;
  int cached[3][3];  // octave row held by each scratch slot, per layer
  for (auto& c : cached) c[0] = c[1] = c[2] = -1;
  auto row = [&](int a, int i) -> const float* {  // row i of layer k + a - 1 at the octave's sampling
    const int kk = k + a - 1;
    const Layer& layer = layers_[std::size_t(oct.layer[kk])];
    const float* src = layer.det.data() + std::ptrdiff_t(i) * oct.ys[kk] * layer.cols;
    const int xs = oct.xs[kk];
    if (xs == 1) return src;
    float* dst = nms_rows_.data() + (std::size_t(a) * 3 + std::size_t(i % 3)) * row_len;
    if (cached[a][i % 3] != i) {
      for (int j = 0; j < oct.cols; ++j) dst[j] = src[std::ptrdiff_t(j) * xs];
      cached[a][i % 3] = i;
    }
    return dst;
  };

  const float floor_v = cfg_.min_response;
  for (int i = i0; i <= i1; ++i) {
    const float* r[9];
    for (int a = 0; a < 3; ++a)
      for (int d = 0; d < 3; ++d) r[3 * a + d] = row(a, i + d - 1);
    std::uint8_t* mask = nms_mask_.data();
    candidate_row(r, j0, j1, floor_v, mask);
    for (int j = j0; j <= j1; ++j) {
      if (j + 8 <= j1 + 1) {  // candidates are rare: skip 8 empty samples per load
        std::uint64_t word;
        std::memcpy(&word, mask + j, 8);
        if (word == 0) {
          j += 7;
          continue;
        }
      }
      if (mask[j] == 0) continue;
      const float v = r[4][j];
      if (exact_maximum(r, j, v)) offer(oct, k, i, j, v);
    }
  }
}

// A maximum of det at octave sample (i, j), layer k: into its cell's best per_cell if it is strong
// enough, after the quadratic fit (which may reject it).
void SurfExtractor::offer(const Octave& oct, int k, int i, int j, float v) {
  ++last_candidates_;
  const int S = oct.step, x = j * S, y = i * S;
  Candidate cand;
  cand.kp.response = v;
  cand.x = x, cand.y = y, cand.L = layers_[std::size_t(oct.layer[k])].L, cand.octave = oct.index;
  const int cx = std::min(x * cfg_.grid_cols / width_, cfg_.grid_cols - 1);
  const int cy = std::min(y * cfg_.grid_rows / height_, cfg_.grid_rows - 1);
  const int cell = cy * cfg_.grid_cols + cx;
  Candidate* best = cell_best_.data() + std::ptrdiff_t(cell) * cfg_.per_cell;
  int& n = cell_count_[std::size_t(cell)];
  if (n == cfg_.per_cell && !stronger(cand, best[n - 1])) return;

  // Quadratic fit of det around the maximum, in sample units (x, y) and layer units (s).
  auto at = [&](int kk, int di, int dj) {
    const Layer& layer = layers_[std::size_t(oct.layer[kk])];
    return double(layer.det[std::size_t((i + di) * oct.ys[kk]) * std::size_t(layer.cols) +
                            std::size_t((j + dj) * oct.xs[kk])]);
  };
  const double c0 = v;
  const double gx = (at(k, 0, 1) - at(k, 0, -1)) / 2, gy = (at(k, 1, 0) - at(k, -1, 0)) / 2;
  const double gs = (at(k + 1, 0, 0) - at(k - 1, 0, 0)) / 2;
  const double hxx = at(k, 0, 1) + at(k, 0, -1) - 2 * c0, hyy = at(k, 1, 0) + at(k, -1, 0) - 2 * c0;
  const double hss = at(k + 1, 0, 0) + at(k - 1, 0, 0) - 2 * c0;
  const double hxy = (at(k, 1, 1) - at(k, 1, -1) - at(k, -1, 1) + at(k, -1, -1)) / 4;
  const double hxs = (at(k + 1, 0, 1) - at(k + 1, 0, -1) - at(k - 1, 0, 1) + at(k - 1, 0, -1)) / 4;
  const double hys = (at(k + 1, 1, 0) - at(k + 1, -1, 0) - at(k - 1, 1, 0) + at(k - 1, -1, 0)) / 4;
  // offset = -H^-1 g by the adjugate.
  const double a00 = hyy * hss - hys * hys, a01 = hxs * hys - hxy * hss, a02 = hxy * hys - hxs * hyy;
  const double a11 = hxx * hss - hxs * hxs, a12 = hxy * hxs - hxx * hys, a22 = hxx * hyy - hxy * hxy;
  const double det = hxx * a00 + hxy * a01 + hxs * a02;
  if (!(std::fabs(det) > 0)) return;
  const double ox = -(a00 * gx + a01 * gy + a02 * gs) / det;
  const double oy = -(a01 * gx + a11 * gy + a12 * gs) / det;
  const double os = -(a02 * gx + a12 * gy + a22 * gs) / det;
  if (!(std::fabs(ox) <= 0.5 && std::fabs(oy) <= 0.5 && std::fabs(os) <= 0.5)) return;

  const double dL = filter_size(oct.index, 1) - filter_size(oct.index, 0);
  cand.kp.x = float((j + ox) * S);
  cand.kp.y = float((i + oy) * S);
  cand.kp.scale = float(1.2 / 9 * (cand.L + os * dL));
  // The trace's sign at the discrete maximum (the same 32 taps, one sample).
  const Layer& layer = layers_[std::size_t(oct.layer[k])];
  const std::uint32_t* p = ii_storage_.data() + std::ptrdiff_t(y) * ii_[0].stride + x / cfg_.init_sample;
  std::uint32_t ixx, iyy, ixy;
  hessian_from_taps([p, &layer](int t) { return p[layer.off[t]]; }, ixx, iyy, ixy);
  cand.kp.laplacian = std::int32_t(ixx) + std::int32_t(iyy) >= 0 ? 1 : -1;

  int pos = std::min(n, cfg_.per_cell - 1);  // slot to fill; the weakest falls off when full
  while (pos > 0 && stronger(cand, best[pos - 1])) {
    best[pos] = best[pos - 1];
    --pos;
  }
  best[pos] = cand;
  if (n < cfg_.per_cell) ++n;
}

// Every cell's best, then every cell's second best, ...; the strongest of a rank that does not fit.
int SurfExtractor::select(SurfKeypoint* kps, int capacity) {
  const int cells = cfg_.grid_cols * cfg_.grid_rows;
  int written = 0;
  for (int rank = 0; rank < cfg_.per_cell && written < capacity; ++rank) {
    int candidates = 0;
    for (int c = 0; c < cells; ++c)
      if (cell_count_[std::size_t(c)] > rank)
        rank_scratch_[std::size_t(candidates++)] = cell_best_[std::size_t(c) * std::size_t(cfg_.per_cell) + std::size_t(rank)];
    if (candidates == 0) break;
    const int room = capacity - written;
    if (candidates > room)
      std::partial_sort(rank_scratch_.begin(), rank_scratch_.begin() + room, rank_scratch_.begin() + candidates,
                        stronger<Candidate>);
    const int take = std::min(candidates, room);
    for (int n = 0; n < take; ++n) kps[written++] = rank_scratch_[std::size_t(n)].kp;
  }
  return written;
}

void SurfExtractor::describe_one(const SurfKeypoint& kp, SurfDescriptor& out) const {
  const int si = std::max(1, int(std::lround(kp.scale)));
  // Lattice of Haar box corners: sample centres are kp + (k - 9.5) si, boxes reach si either side;
  // the boundary at continuous coordinate e is integral-image index e + 1/2.
  const int bx = int(std::floor(double(kp.x) + 1 - 10.5 * si));
  const int by = int(std::floor(double(kp.y) + 1 - 10.5 * si));
  const int P = cfg_.init_sample;
  std::ptrdiff_t col_off[22], row_off[22];
  for (int n = 0; n < 22; ++n) {
    const int x = std::clamp(bx + n * si, 0, width_);
    const int y = std::clamp(by + n * si, 0, height_);
    col_off[n] = (x % P) * phase_offset_ + x / P;
    row_off[n] = std::ptrdiff_t(y) * ii_[0].stride;
  }
  const std::uint32_t* ii = ii_storage_.data();
  // The 22 x 22 lattice, as int32 (differences wrap like the uint32 sums); columns padded to 24.
  alignas(16) std::int32_t A[22][24];
  for (int m = 0; m < 22; ++m) {
    for (int n = 0; n < 22; ++n) A[m][n] = std::int32_t(ii[row_off[m] + col_off[n]]);
    A[m][22] = A[m][23] = 0;
  }
  // Haar responses of the 20 x 20 samples, each row weighted by the Gaussian and summed into the
  // columns of its band of 5 rows; then each band's 4 subregions sum 5 columns.
  //   dx(j, k) = V(k + 2) - 2 V(k + 1) + V(k),  V(n) = A(j + 2, n) - A(j, n)
  //   dy(j, k) = Hs(j + 2, k) - 2 Hs(j + 1, k) + Hs(j, k),  Hs(m, k) = A(m, k + 2) - A(m, k)
  alignas(16) std::int32_t Hs[22][20];
  alignas(16) std::int32_t V[24];
  alignas(16) float band[4][20];  // sum over the band's rows of w_j g_k dx, dy, |dx|, |dy|
  float sum[64];
#if CV_SIMD128
  using cv::v_float32x4;
  using cv::v_int32x4;
  for (int m = 0; m < 22; ++m)
    for (int k = 0; k < 20; k += 4)
      cv::v_store_aligned(Hs[m] + k, cv::v_load(A[m] + k + 2) - cv::v_load_aligned(A[m] + k));
  for (int j = 0; j < 20; ++j) {
    for (int n = 0; n < 24; n += 4) cv::v_store_aligned(V + n, cv::v_load_aligned(A[j + 2] + n) - cv::v_load_aligned(A[j] + n));
    const v_float32x4 wj = cv::v_setall_f32(gauss_[j]);
    for (int k = 0; k < 20; k += 4) {
      const v_int32x4 v1 = cv::v_load(V + k + 1);
      const v_int32x4 dx = cv::v_load(V + k + 2) - (v1 + v1) + cv::v_load_aligned(V + k);
      const v_int32x4 h1 = cv::v_load_aligned(Hs[j + 1] + k);
      const v_int32x4 dy = cv::v_load_aligned(Hs[j + 2] + k) - (h1 + h1) + cv::v_load_aligned(Hs[j] + k);
      const v_float32x4 g = cv::v_load(gauss_ + k) * wj;
      const v_float32x4 fx = cv::v_cvt_f32(dx) * g, fy = cv::v_cvt_f32(dy) * g;
      if (j % 5 == 0) {
        cv::v_store_aligned(band[0] + k, fx);
        cv::v_store_aligned(band[1] + k, fy);
        cv::v_store_aligned(band[2] + k, cv::v_abs(fx));
        cv::v_store_aligned(band[3] + k, cv::v_abs(fy));
      } else {
        cv::v_store_aligned(band[0] + k, cv::v_load_aligned(band[0] + k) + fx);
        cv::v_store_aligned(band[1] + k, cv::v_load_aligned(band[1] + k) + fy);
        cv::v_store_aligned(band[2] + k, cv::v_load_aligned(band[2] + k) + cv::v_abs(fx));
        cv::v_store_aligned(band[3] + k, cv::v_load_aligned(band[3] + k) + cv::v_abs(fy));
      }
    }
#else
  for (int m = 0; m < 22; ++m)
    for (int k = 0; k < 20; ++k) Hs[m][k] = std::int32_t(std::uint32_t(A[m][k + 2]) - std::uint32_t(A[m][k]));
  for (int j = 0; j < 20; ++j) {
    for (int n = 0; n < 24; ++n) V[n] = std::int32_t(std::uint32_t(A[j + 2][n]) - std::uint32_t(A[j][n]));
    for (int k = 0; k < 20; ++k) {
      const std::int32_t dx = V[k + 2] - (V[k + 1] + V[k + 1]) + V[k];
      const std::int32_t dy = Hs[j + 2][k] - (Hs[j + 1][k] + Hs[j + 1][k]) + Hs[j][k];
      const float g = gauss_[k] * gauss_[j];
      const float fx = float(dx) * g, fy = float(dy) * g;
      const float add[4] = {fx, fy, std::fabs(fx), std::fabs(fy)};
      for (int c = 0; c < 4; ++c) band[c][k] = j % 5 == 0 ? add[c] : band[c][k] + add[c];
    }
#endif
    if (j % 5 == 4) {
      float* s = sum + 16 * (j / 5);
      for (int q = 0; q < 4; ++q)
        for (int c = 0; c < 4; ++c) {
          const float* b = band[c] + 5 * q;
          s[4 * q + c] = (b[0] + b[1]) + (b[2] + b[3]) + b[4];
        }
    }
  }
  double norm2 = 0;
  for (float v : sum) norm2 += double(v) * double(v);
  const double inv = norm2 > 0 ? 127.0 / std::sqrt(norm2) : 0.0;
  for (int i = 0; i < 64; ++i) out.v[std::size_t(i)] = std::int8_t(cvRound(double(sum[i]) * inv));  // |v| <= 127
}

bool SurfExtractor::describe(const SurfKeypoint* kps, int n, SurfDescriptor* desc) const {
  if (!have_image_ || error_ != nullptr || (n > 0 && (kps == nullptr || desc == nullptr))) return false;
  for (int i = 0; i < n; ++i) describe_one(kps[i], desc[i]);
  return true;
}

int SurfExtractor::extract(ConstImageU8 img, SurfKeypoint* kps, SurfDescriptor* desc, int capacity) {
  if (error_ != nullptr || img.empty() || img.channels != 1 || img.width != width_ || img.height != height_ ||
      capacity < 0 || (capacity > 0 && (kps == nullptr || desc == nullptr)))
    return -1;
  const bool ok = cfg_.init_sample == 1 ? integral_image(img, ii_[0]) : integral_image_deinterleaved(img, ii_[0], ii_[1]);
  if (!ok) return -1;
  have_image_ = true;
  for (Layer& layer : layers_) compute_layer(layer);
  last_candidates_ = 0;
  std::fill(cell_count_.begin(), cell_count_.end(), 0);
  for (const Octave& oct : octaves_)
    for (int k = 1; k + 1 < cfg_.scales; ++k) find_maxima(oct, k);
  const int n = select(kps, std::min(capacity, cfg_.max_keypoints));
  // Described top to bottom, so that neighbouring windows share integral-image rows in the cache.
  int* order = describe_order_.data();
  for (int i = 0; i < n; ++i) order[i] = i;
  std::sort(order, order + n, [kps](int a, int b) { return kps[a].y != kps[b].y ? kps[a].y < kps[b].y : a < b; });
  for (int i = 0; i < n; ++i) describe_one(kps[order[i]], desc[order[i]]);
  return n;
}

std::size_t SurfExtractor::buffer_bytes(int width, int height, const SurfConfig& cfg) {
  if (surf_config_error(cfg) != nullptr || width < 1 || height < 1) return 0;
  const int P = cfg.init_sample;
  std::size_t bytes = std::size_t(P) * std::size_t(width / P + 1) * std::size_t(height + 1) * sizeof(std::uint32_t);
  int sizes[kMaxOctaves * kMaxScales], n = 0;
  for (int o = 0; o < cfg.octaves; ++o)
    for (int k = 0; k < cfg.scales; ++k) {
      const int L = filter_size(o, k);
      if (std::find(sizes, sizes + n, L) != sizes + n) continue;  // shared with a finer octave
      sizes[n++] = L;
      const int yres = P << o;
      bytes += std::size_t((height - 1) / yres + 1) * std::size_t((width - 1) / P + 1) * sizeof(float);
    }
  bytes += std::size_t(cfg.octaves * cfg.scales) * sizeof(Layer) + std::size_t(cfg.octaves) * sizeof(Octave);
  bytes += 9 * std::size_t((width - 1) / P + 1) * sizeof(float) + std::size_t((width - 1) / P + 1);  // nms_rows_, nms_mask_
  bytes += std::size_t(cfg.max_keypoints) * sizeof(int);  // describe_order_
  const std::size_t cells = std::size_t(cfg.grid_cols) * std::size_t(cfg.grid_rows);
  bytes += cells * sizeof(int) + cells * std::size_t(cfg.per_cell) * sizeof(Candidate) + cells * sizeof(Candidate);
  return bytes;
}

}  // namespace dub4
