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
// the differences). One expression for the scalar and the SIMD paths.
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

  const int cells = cfg.grid_cols * cfg.grid_rows;
  cell_count_.assign(std::size_t(cells), 0);
  cell_best_.resize(std::size_t(cells) * std::size_t(cfg.per_cell));
  rank_scratch_.resize(std::size_t(cells));
  for (int k = 0; k < 20; ++k) {
    const double d = k - 9.5, sigma = 3.3;
    gauss_[k] = float(std::exp(-d * d / (2 * sigma * sigma)));
  }
}

// One layer's det over its valid region. Each tap of consecutive samples is contiguous in one
// phase of the integral image: 32 vector loads per lane group, two groups per step.
void SurfExtractor::compute_layer(Layer& layer) {
  const std::ptrdiff_t stride = ii_[0].stride;
  const float scale = 1.f / (255.f * float(layer.L) * float(layer.L));
  const std::int32_t* base = reinterpret_cast<const std::int32_t*>(ii_storage_.data());
  const std::ptrdiff_t* off = layer.off;
  for (int r = layer.r0; r < layer.r1; ++r) {
    const std::int32_t* row = base + std::ptrdiff_t(r) * layer.yres * stride;
    float* out = layer.det.data() + std::ptrdiff_t(r) * layer.cols;
    int c = layer.c0;
#if CV_SIMD
    constexpr int kLanes = cv::v_int32::nlanes;
    const cv::v_float32 vscale = cv::vx_setall_f32(scale), vw = cv::vx_setall_f32(kDxyWeight2);
    auto det_vec = [&](const cv::v_int32& ixx, const cv::v_int32& iyy, const cv::v_int32& ixy) {
      const cv::v_float32 fxx = cv::v_cvt_f32(ixx) * vscale, fyy = cv::v_cvt_f32(iyy) * vscale;
      const cv::v_float32 fxy = cv::v_cvt_f32(ixy) * vscale;
      const cv::v_float32 a = fxx * fyy, b = fxy * fxy;
      return a - vw * b;
    };
    for (; c + 2 * kLanes <= layer.c1; c += 2 * kLanes) {
      const std::int32_t* p = row + c;
      cv::v_int32 xx0, yy0, xy0, xx1, yy1, xy1;
      hessian_from_taps([p, off](int t) { return cv::vx_load(p + off[t]); }, xx0, yy0, xy0);
      hessian_from_taps([p, off](int t) { return cv::vx_load(p + off[t] + kLanes); }, xx1, yy1, xy1);
      cv::v_store(out + c, det_vec(xx0, yy0, xy0));
      cv::v_store(out + c + kLanes, det_vec(xx1, yy1, xy1));
    }
    for (; c + kLanes <= layer.c1; c += kLanes) {
      const std::int32_t* p = row + c;
      cv::v_int32 xx, yy, xy;
      hessian_from_taps([p, off](int t) { return cv::vx_load(p + off[t]); }, xx, yy, xy);
      cv::v_store(out + c, det_vec(xx, yy, xy));
    }
#endif
    for (; c < layer.c1; ++c) {
      const std::int32_t* p = row + c;
      std::uint32_t ixx, iyy, ixy;  // unsigned: wrap-around is defined
      hessian_from_taps([p, off](int t) { return std::uint32_t(p[off[t]]); }, ixx, iyy, ixy);
      out[c] = det_from(float(std::int32_t(ixx)) * scale, float(std::int32_t(iyy)) * scale, float(std::int32_t(ixy)) * scale);
    }
  }
}

// 3x3x3 maxima of the octave's layer k (0 < k < scales - 1), offered to the grid.
void SurfExtractor::find_maxima(const Octave& oct, int k) {
  const Layer& lo = layers_[std::size_t(oct.layer[k - 1])];
  const Layer& mid = layers_[std::size_t(oct.layer[k])];
  const Layer& hi = layers_[std::size_t(oct.layer[k + 1])];
  // Every neighbour must be inside the largest filter's computed region, and x, y outside the border.
  const int ys = oct.ys[k + 1], xs = oct.xs[k + 1];
  int i0 = ceil_div(hi.r0, ys) + 1, i1 = (hi.r1 - 1) / ys - 1;  // inclusive
  int j0 = ceil_div(hi.c0, xs) + 1, j1 = (hi.c1 - 1) / xs - 1;
  const int b = cfg_.border, S = oct.step;
  i0 = std::max(i0, ceil_div(b, S));
  j0 = std::max(j0, ceil_div(b, S));
  if (height_ - 1 - b < 0 || width_ - 1 - b < 0) return;
  i1 = std::min(i1, (height_ - 1 - b) / S);
  j1 = std::min(j1, (width_ - 1 - b) / S);
  if (hi.r1 <= hi.r0 || hi.c1 <= hi.c0) return;

  const float floor_v = cfg_.min_response;
  const std::ptrdiff_t mrow = std::ptrdiff_t(oct.ys[k]) * mid.cols, mcol = oct.xs[k];
  const std::ptrdiff_t lrow = std::ptrdiff_t(oct.ys[k - 1]) * lo.cols, lcol = oct.xs[k - 1];
  const std::ptrdiff_t hrow = std::ptrdiff_t(oct.ys[k + 1]) * hi.cols, hcol = oct.xs[k + 1];
  for (int i = i0; i <= i1; ++i) {
    const float* m = mid.det.data() + i * mrow;
    const float* l = lo.det.data() + i * lrow;
    const float* h = hi.det.data() + i * hrow;
    int j = j0;
#if CV_SIMD
    // Lanes that beat their 8 neighbours in the layer (and the floor) go on to the scalar test.
    if (mcol == 1) {
      constexpr int kLanes = cv::v_float32::nlanes;
      const cv::v_float32 vfloor = cv::vx_setall_f32(floor_v);
      for (; j + kLanes - 1 <= j1; j += kLanes) {
        const float* c = m + j;
        const cv::v_float32 v = cv::vx_load(c);
        cv::v_float32 ok = v > vfloor;
        ok &= (v > cv::vx_load(c - mrow - 1)) & (v > cv::vx_load(c - mrow)) & (v > cv::vx_load(c - mrow + 1));
        ok &= (v > cv::vx_load(c - 1)) & (v >= cv::vx_load(c + 1));
        ok &= (v >= cv::vx_load(c + mrow - 1)) & (v >= cv::vx_load(c + mrow)) & (v >= cv::vx_load(c + mrow + 1));
        int mask = cv::v_signmask(ok);
        while (mask != 0) {
          const int lane = __builtin_ctz(unsigned(mask));
          mask &= mask - 1;
          const int jj = j + lane;
          const float vv = m[jj];
          bool keep = true;
          for (int di = -1; di <= 1 && keep; ++di)
            for (int dj = -1; dj <= 1 && keep; ++dj) {
              keep = vv > l[di * lrow + (jj + dj) * lcol];
              keep = keep && vv >= h[di * hrow + (jj + dj) * hcol];
            }
          if (keep) offer(oct, k, i, jj, vv);
        }
      }
    }
#endif
    for (; j <= j1; ++j) {
      const float* c = m + j * mcol;
      const float v = *c;
      if (!(v > floor_v)) continue;
      if (!(v > c[-mrow - mcol] && v > c[-mrow] && v > c[-mrow + mcol] && v > c[-mcol] && v >= c[mcol] &&
            v >= c[mrow - mcol] && v >= c[mrow] && v >= c[mrow + mcol]))
        continue;
      bool keep = true;
      for (int di = -1; di <= 1 && keep; ++di)
        for (int dj = -1; dj <= 1 && keep; ++dj) {
          keep = v > l[di * lrow + (j + dj) * lcol];
          keep = keep && v >= h[di * hrow + (j + dj) * hcol];
        }
      if (keep) offer(oct, k, i, j, v);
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
  std::uint32_t A[22][22];
  for (int m = 0; m < 22; ++m)
    for (int n = 0; n < 22; ++n) A[m][n] = ii[row_off[m] + col_off[n]];
  // Horizontal spans of every lattice row: Hs[m][k] = A[m][k + 2] - A[m][k].
  std::int32_t Hs[22][20];
  for (int m = 0; m < 22; ++m)
    for (int k = 0; k < 20; ++k) Hs[m][k] = std::int32_t(A[m][k + 2] - A[m][k]);

  float sum[64] = {};
  for (int j = 0; j < 20; ++j) {
    std::int32_t V[22];  // vertical spans of sample row j: A[j + 2][n] - A[j][n]
    for (int n = 0; n < 22; ++n) V[n] = std::int32_t(A[j + 2][n] - A[j][n]);
    float fdx[20], fdy[20];
    for (int k = 0; k < 20; ++k) {
      const std::int32_t dx = V[k + 2] - 2 * V[k + 1] + V[k];
      const std::int32_t dy = Hs[j + 2][k] - 2 * Hs[j + 1][k] + Hs[j][k];
      fdx[k] = float(dx) * gauss_[k];
      fdy[k] = float(dy) * gauss_[k];
    }
    const float wj = gauss_[j];
    float* s = sum + 16 * (j / 5);
    for (int q = 0; q < 4; ++q) {
      float sx = 0, sy = 0, ax = 0, ay = 0;
      for (int k = 5 * q; k < 5 * q + 5; ++k) {
        sx += fdx[k];
        sy += fdy[k];
        ax += std::fabs(fdx[k]);
        ay += std::fabs(fdy[k]);
      }
      s[4 * q + 0] += wj * sx;
      s[4 * q + 1] += wj * sy;
      s[4 * q + 2] += wj * ax;
      s[4 * q + 3] += wj * ay;
    }
  }
  double norm2 = 0;
  for (float v : sum) norm2 += double(v) * double(v);
  const double inv = norm2 > 0 ? 127.0 / std::sqrt(norm2) : 0.0;
  for (int i = 0; i < 64; ++i)
    out.v[std::size_t(i)] = std::int8_t(std::clamp(std::lrint(double(sum[i]) * inv), -127L, 127L));  // |v| <= 127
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
  for (int i = 0; i < n; ++i) describe_one(kps[i], desc[i]);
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
  const std::size_t cells = std::size_t(cfg.grid_cols) * std::size_t(cfg.grid_rows);
  bytes += cells * sizeof(int) + cells * std::size_t(cfg.per_cell) * sizeof(Candidate) + cells * sizeof(Candidate);
  return bytes;
}

}  // namespace dub4
