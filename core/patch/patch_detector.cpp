#include "core/patch/patch_detector.h"

#include <opencv2/core/hal/intrin.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>

namespace dub4 {
namespace {

bool valid_shape(int cells_w, int cells_h) {
  return cells_w > 0 && cells_h > 0 && cells_w * cells_h <= kPatchMaxCells;
}

bool window_inside(const AcfView& acf, int cx, int cy, int cells_w, int cells_h) {
  return !acf.empty() && cx >= 0 && cy >= 0 && cx + cells_w <= acf.cells_w && cy + cells_h <= acf.cells_h;
}

// sum_j w[j] * a[j] over one detector row: int8 weights against uint8 channel bytes. Each product
// fits int16 (127 * 255 < 2^15); pairs of them are summed into int32 lanes (v_dotprod, PMADDWD on x86,
// VMULL/VPADAL on NEON), so the sum is exact.
inline std::int32_t row_dot(const std::int8_t* w, const std::uint8_t* a, int n) {
  int j = 0;
  std::int32_t s = 0;
#if CV_SIMD128
  cv::v_int32x4 acc0 = cv::v_setzero_s32(), acc1 = cv::v_setzero_s32();
  for (; j + 16 <= n; j += 16) {
    cv::v_uint16x8 a0, a1;
    cv::v_expand(cv::v_load(a + j), a0, a1);
    cv::v_int16x8 w0, w1;
    cv::v_expand(cv::v_load(w + j), w0, w1);
    acc0 += cv::v_dotprod(cv::v_reinterpret_as_s16(a0), w0);
    acc1 += cv::v_dotprod(cv::v_reinterpret_as_s16(a1), w1);
  }
  s = cv::v_reduce_sum(acc0 + acc1);
#endif
  for (; j < n; ++j) s += std::int32_t(w[j]) * std::int32_t(a[j]);
  return s;
}

constexpr int kMaxStoredPositions = 4096;  // responses kept on the stack for `second` (16 KB)

// detect_patch's search. The weights are widened to int16 once per search, each row padded with zeros
// to a multiple of 8; the ACF cells under a tile of positions are widened to int16 once per tile (a
// few percent of the work). Four horizontally adjacent positions are then scored together, so each
// weight vector is loaded once for four products (two loads per PMADDWD instead of the expansion of
// the bytes for every position). The sums are the same integers as detector_response's.
constexpr int kRegionElems = 8192;  // int16 ACF elements of a tile (16 KB on the stack: stays in L1)
constexpr int kW16Elems = kPatchMaxWeights + 7 * kPatchMaxCells;  // rows padded to multiples of 8

struct Widened {
  int dw, dh, npad;  // window cells, padded row length
  alignas(16) std::int16_t w[kW16Elems];
};

void widen_weights(const PatchDetector& d, Widened& out) {
  out.dw = d.cells_w;
  out.dh = d.cells_h;
  const int n = out.dw * kAcfChannels;
  out.npad = (n + 7) & ~7;
  for (int r = 0; r < out.dh; ++r) {
    std::int16_t* o = out.w + std::ptrdiff_t(r) * out.npad;
    const std::int8_t* in = d.w.data() + std::ptrdiff_t(r) * n;
    for (int j = 0; j < n; ++j) o[j] = in[j];
    for (int j = n; j < out.npad; ++j) o[j] = 0;
  }
}

// Responses of positions px = 0..count-1 (count <= 4) whose windows start at a, a + 10, ...; a: the
// widened tile (row stride rs elements).
inline void dot_block4(const Widened& W, const std::int16_t* a, std::ptrdiff_t rs, std::int32_t* out) {
#if CV_SIMD128
  cv::v_int32x4 s0 = cv::v_setzero_s32(), s1 = s0, s2 = s0, s3 = s0;
  for (int r = 0; r < W.dh; ++r) {
    const std::int16_t* wr = W.w + std::ptrdiff_t(r) * W.npad;
    const std::int16_t* ar = a + std::ptrdiff_t(r) * rs;
    for (int j = 0; j < W.npad; j += 8) {
      const cv::v_int16x8 wv = cv::v_load_aligned(wr + j);
      s0 += cv::v_dotprod(cv::v_load(ar + j), wv);
      s1 += cv::v_dotprod(cv::v_load(ar + kAcfChannels + j), wv);
      s2 += cv::v_dotprod(cv::v_load(ar + 2 * kAcfChannels + j), wv);
      s3 += cv::v_dotprod(cv::v_load(ar + 3 * kAcfChannels + j), wv);
    }
  }
  out[0] = cv::v_reduce_sum(s0);
  out[1] = cv::v_reduce_sum(s1);
  out[2] = cv::v_reduce_sum(s2);
  out[3] = cv::v_reduce_sum(s3);
#else
  for (int q = 0; q < 4; ++q) {
    std::int32_t s = 0;
    for (int r = 0; r < W.dh; ++r)
      for (int j = 0; j < W.npad; ++j)
        s += std::int32_t(W.w[std::ptrdiff_t(r) * W.npad + j]) * a[std::ptrdiff_t(r) * rs + q * kAcfChannels + j];
    out[q] = s;
  }
#endif
}

inline std::int32_t dot_one(const Widened& W, const std::int16_t* a, std::ptrdiff_t rs) {
#if CV_SIMD128
  cv::v_int32x4 s0 = cv::v_setzero_s32();
  for (int r = 0; r < W.dh; ++r) {
    const std::int16_t* wr = W.w + std::ptrdiff_t(r) * W.npad;
    const std::int16_t* ar = a + std::ptrdiff_t(r) * rs;
    for (int j = 0; j < W.npad; j += 8) s0 += cv::v_dotprod(cv::v_load(ar + j), cv::v_load_aligned(wr + j));
  }
  return cv::v_reduce_sum(s0);
#else
  std::int32_t s = 0;
  for (int r = 0; r < W.dh; ++r)
    for (int j = 0; j < W.npad; ++j) s += std::int32_t(W.w[std::ptrdiff_t(r) * W.npad + j]) * a[std::ptrdiff_t(r) * rs + j];
  return s;
#endif
}

// Calls f(x, y, response) for every position of [x0, x1] x [y0, y1] (clipped already), row by row
// within tiles.
template <typename F>
void for_each_response(const AcfView& acf, const PatchDetector& d, const Widened& W, int x0, int y0, int x1, int y1,
                       F&& f) {
  const int nx = x1 - x0 + 1, ny = y1 - y0 + 1, dw = W.dw, dh = W.dh;
  auto stride_for = [&](int tw) { return std::ptrdiff_t(tw + dw - 1) * kAcfChannels + 8; };
  int tw = std::min(nx, 32);
  int th = std::min<std::ptrdiff_t>(ny, kRegionElems / stride_for(tw) - (dh - 1));
  if (th < 1) {
    tw = std::min(nx, 4);
    th = std::min<std::ptrdiff_t>(ny, kRegionElems / stride_for(tw) - (dh - 1));
  }
  if (th < 1) {  // a window too tall for the tile buffer: score from the bytes
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) f(x, y, detector_response(acf, d, x, y));
    return;
  }
  alignas(16) std::int16_t region[kRegionElems];
  for (int ty = y0; ty <= y1; ty += th) {
    const int ty1 = std::min(y1, ty + th - 1);
    for (int tx = x0; tx <= x1; tx += tw) {
      const int tx1 = std::min(x1, tx + tw - 1);
      // Widen the cells [tx, tx1 + dw) x [ty, ty1 + dh), zero padding on the right.
      const std::ptrdiff_t rs = stride_for(tx1 - tx + 1);
      const int row_elems = (tx1 - tx + dw) * kAcfChannels;
      for (int r = 0; r < ty1 - ty + dh; ++r) {
        const std::uint8_t* src = acf.cell(tx, ty + r);
        std::int16_t* dst = region + r * rs;
        for (int j = 0; j < row_elems; ++j) dst[j] = src[j];
        for (int j = row_elems; j < rs; ++j) dst[j] = 0;
      }
      for (int y = ty; y <= ty1; ++y) {
        const std::int16_t* row = region + (y - ty) * rs;
        int x = tx;
        for (; x + 3 <= tx1; x += 4) {
          std::int32_t s[4];
          dot_block4(W, row + (x - tx) * kAcfChannels, rs, s);
          for (int q = 0; q < 4; ++q) f(x + q, y, s[q]);
        }
        for (; x <= tx1; ++x) f(x, y, dot_one(W, row + (x - tx) * kAcfChannels, rs));
      }
    }
  }
}

// Offset of the vertex of the parabola through (-1, sm), (0, s0), (1, sp), in [-0.5, 0.5]; 0 when
// the three do not make a maximum at the middle.
float parabola_offset(float sm, float s0, float sp) {
  const float den = sm - 2.0f * s0 + sp;
  if (!(den < 0.0f)) return 0.0f;
  return std::clamp(0.5f * (sm - sp) / den, -0.5f, 0.5f);
}


}  // namespace

PatchDetector quantise_detector(const LinearSvm& svm, int cells_w, int cells_h) {
  PatchDetector d;
  if (!valid_shape(cells_w, cells_h) || cells_w > 255 || cells_h > 255) return d;
  d.cells_w = std::uint8_t(cells_w);
  d.cells_h = std::uint8_t(cells_h);
  d.bias = svm.bias;
  const int n = d.weight_count();
  if (int(svm.w.size()) != n) {  // not an SVM over this window: a detector that scores nothing
    d.bias = 0;
    return d;
  }
  float wmax = 0;
  for (int i = 0; i < n; ++i) wmax = std::max(wmax, std::fabs(svm.w[std::size_t(i)]));
  if (!(wmax > 0) || !std::isfinite(wmax)) return d;  // all weights zero (or not finite): scale 0
  const float step = wmax / 127.0f;  // weight units per int8 step
  for (int i = 0; i < n; ++i)
    d.w[std::size_t(i)] = std::int8_t(std::clamp(std::lround(svm.w[std::size_t(i)] / step), -127l, 127l));
  d.scale = step / 255.0f;  // the SVM saw a_i / 255
  return d;
}

void acf_patch_features(const AcfView& acf, int cx, int cy, int cells_w, int cells_h, float* out) {
  if (out == nullptr || !window_inside(acf, cx, cy, cells_w, cells_h)) return;
  const int n = cells_w * kAcfChannels;
  for (int r = 0; r < cells_h; ++r) {
    const std::uint8_t* a = acf.cell(cx, cy + r);
    for (int j = 0; j < n; ++j) out[r * n + j] = float(a[j]) * (1.0f / 255.0f);
  }
}

std::int32_t detector_response(const AcfView& acf, const PatchDetector& d, int cx, int cy) {
  if (!valid_shape(d.cells_w, d.cells_h) || !window_inside(acf, cx, cy, d.cells_w, d.cells_h)) return 0;
  const int n = int(d.cells_w) * kAcfChannels;
  const std::ptrdiff_t stride = std::ptrdiff_t(acf.cells_w) * kAcfChannels;
  const std::uint8_t* a = acf.cell(cx, cy);
  const std::int8_t* w = d.w.data();
  std::int32_t s = 0;
  for (int r = 0; r < d.cells_h; ++r, a += stride, w += n) s += row_dot(w, a, n);
  return s;
}

PatchHit detect_patch(const AcfView& acf, const PatchDetector& d, int cx0, int cy0, int cx1, int cy1,
                      int exclusion) {
  PatchHit hit;
  const int dw = d.cells_w, dh = d.cells_h;
  if (acf.empty() || !valid_shape(dw, dh)) return hit;
  // Clip so the window stays inside the view.
  cx0 = std::max(cx0, 0);
  cy0 = std::max(cy0, 0);
  cx1 = std::min(cx1, acf.cells_w - dw);
  cy1 = std::min(cy1, acf.cells_h - dh);
  if (cx0 > cx1 || cy0 > cy1) return hit;

  Widened W;
  widen_weights(d, W);
  const int nx = cx1 - cx0 + 1, ny = cy1 - cy0 + 1;
  const bool store = exclusion > 0 && std::int64_t(nx) * ny <= kMaxStoredPositions;
  std::int32_t stored[kMaxStoredPositions];
  std::int32_t best = 0, low = 0;
  int bx = cx0, by = cy0;
  bool any = false;
  for_each_response(acf, d, W, cx0, cy0, cx1, cy1, [&](int x, int y, std::int32_t s) {
    if (store) stored[(y - cy0) * nx + (x - cx0)] = s;
    low = any ? std::min(low, s) : s;
    // Row-major order within tiles: ties go to the first position in (y, x) order either way.
    if (!any || s > best || (s == best && (y < by || (y == by && x < bx)))) best = s, bx = x, by = y, any = true;
  });
  auto resp = [&](int x, int y) { return detector_response(acf, d, x, y); };

  auto score_of = [&d](std::int32_t s) { return d.scale * float(s) + d.bias; };
  hit.found = true;
  hit.score = score_of(best);
  hit.lowest = score_of(low);
  hit.cx = bx;
  hit.cy = by;

  // Sub-cell refinement from the neighbours whose window lies inside the view (they may be outside
  // the search range).
  float dx = 0, dy = 0;
  if (bx - 1 >= 0 && bx + 1 + dw <= acf.cells_w)
    dx = parabola_offset(float(resp(bx - 1, by)), float(best), float(resp(bx + 1, by)));
  if (by - 1 >= 0 && by + 1 + dh <= acf.cells_h)
    dy = parabola_offset(float(resp(bx, by - 1)), float(best), float(resp(bx, by + 1)));
  hit.u = 4.0f * (float(bx) + dx) + 0.5f * float(d.width_px()) - 0.5f;
  hit.v = 4.0f * (float(by) + dy) + 0.5f * float(d.height_px()) - 0.5f;

  if (exclusion > 0) {
    bool any2 = false;
    std::int32_t second = 0;
    auto take = [&](int x, int y, std::int32_t s) {
      if (std::abs(y - by) < exclusion && std::abs(x - bx) < exclusion) return;
      if (!any2 || s > second) second = s, any2 = true;
    };
    if (store) {
      for (int y = cy0; y <= cy1; ++y)
        for (int x = cx0; x <= cx1; ++x) take(x, y, stored[(y - cy0) * nx + (x - cx0)]);
    } else {
      for_each_response(acf, d, W, cx0, cy0, cx1, cy1, take);
    }
    if (any2) hit.second = score_of(second);
  }
  return hit;
}

}  // namespace dub4
