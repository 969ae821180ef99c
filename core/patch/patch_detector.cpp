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

// The same with the weights already widened to int16 (detect_patch widens them once per search).
inline std::int32_t row_dot16(const std::int16_t* w, const std::uint8_t* a, int n) {
  int j = 0;
  std::int32_t s = 0;
#if CV_SIMD128
  cv::v_int32x4 acc0 = cv::v_setzero_s32(), acc1 = cv::v_setzero_s32();
  for (; j + 16 <= n; j += 16) {
    cv::v_uint16x8 a0, a1;
    cv::v_expand(cv::v_load(a + j), a0, a1);
    acc0 += cv::v_dotprod(cv::v_reinterpret_as_s16(a0), cv::v_load(w + j));
    acc1 += cv::v_dotprod(cv::v_reinterpret_as_s16(a1), cv::v_load(w + j + 8));
  }
  s = cv::v_reduce_sum(acc0 + acc1);
#endif
  for (; j < n; ++j) s += std::int32_t(w[j]) * std::int32_t(a[j]);
  return s;
}

std::int32_t response16(const AcfView& acf, const std::int16_t* w, int cells_w, int cells_h, int cx, int cy) {
  const int n = cells_w * kAcfChannels;
  const std::ptrdiff_t stride = std::ptrdiff_t(acf.cells_w) * kAcfChannels;
  const std::uint8_t* a = acf.cell(cx, cy);
  std::int32_t s = 0;
  for (int r = 0; r < cells_h; ++r, a += stride, w += n) s += row_dot16(w, a, n);
  return s;
}

// Offset of the vertex of the parabola through (-1, sm), (0, s0), (1, sp), in [-0.5, 0.5]; 0 when
// the three do not make a maximum at the middle.
float parabola_offset(float sm, float s0, float sp) {
  const float den = sm - 2.0f * s0 + sp;
  if (!(den < 0.0f)) return 0.0f;
  return std::clamp(0.5f * (sm - sp) / den, -0.5f, 0.5f);
}

constexpr int kMaxStoredPositions = 4096;  // responses kept on the stack for `second` (16 KB)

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

  alignas(16) std::int16_t w16[kPatchMaxWeights];
  const int nw = d.weight_count();
  for (int i = 0; i < nw; ++i) w16[i] = d.w[std::size_t(i)];
  auto resp = [&](int x, int y) { return response16(acf, w16, dw, dh, x, y); };

  const int nx = cx1 - cx0 + 1, ny = cy1 - cy0 + 1;
  const bool store = exclusion > 0 && std::int64_t(nx) * ny <= kMaxStoredPositions;
  std::int32_t stored[kMaxStoredPositions];
  std::int32_t best = 0;
  int bx = cx0, by = cy0;
  bool any = false;
  for (int y = cy0; y <= cy1; ++y)
    for (int x = cx0; x <= cx1; ++x) {
      const std::int32_t s = resp(x, y);
      if (store) stored[(y - cy0) * nx + (x - cx0)] = s;
      if (!any || s > best) best = s, bx = x, by = y, any = true;
    }

  auto score_of = [&d](std::int32_t s) { return d.scale * float(s) + d.bias; };
  hit.found = true;
  hit.score = score_of(best);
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
    for (int y = cy0; y <= cy1; ++y) {
      const bool y_near = std::abs(y - by) < exclusion;
      for (int x = cx0; x <= cx1; ++x) {
        if (y_near && std::abs(x - bx) < exclusion) continue;
        const std::int32_t s = store ? stored[(y - cy0) * nx + (x - cx0)] : resp(x, y);
        if (!any2 || s > second) second = s, any2 = true;
      }
    }
    if (any2) hit.second = score_of(second);
  }
  return hit;
}

}  // namespace dub4
