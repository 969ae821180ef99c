#include "core/patch/acf.h"

#include <opencv2/core/hal/intrin.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>

namespace dub4 {
namespace {

// Colour: sRGB (IEC 61966-2-1) -> linear -> CIE XYZ (D65, the sRGB matrix) -> CIE L*u*v* with the
// white point of the same matrix (so R = G = B has u* = v* = 0). Each channel is mapped linearly to
// 0..255 over a fixed range that covers the sRGB gamut (its extremes: u* -83.1..175.0, v* -134.1..107.4):
//   L  = L* * 255 / 100          (L* in 0..100)
//   U  = (u* + 84) * 255 / 260   (u* in -84..176)
//   V  = (v* + 135) * 255 / 243  (v* in -135..108)
constexpr float kUMin = -84.0f, kURange = 260.0f;
constexpr float kVMin = -135.0f, kVRange = 243.0f;
constexpr float kLByte = 255.0f / 100.0f;  // L* -> byte scale

// sRGB matrix rows (linear RGB -> X, Y, Z).
constexpr double kM[3][3] = {{0.4124564, 0.3575761, 0.1804375},
                             {0.2126729, 0.7151522, 0.0721750},
                             {0.0193339, 0.1191920, 0.9503041}};

// L* of Y is interpolated linearly in a table over Y in [0, 1] in steps of 1 / kYSteps: exact on the
// linear part (L* = 903.3 Y), within 5e-4 L* on the cube root. (Orientation bins are sensitive to it:
// the gradient of a textured patch is a few L bytes, so the lookup must be far finer than a byte.)
constexpr int kYSteps = 4096;
constexpr int kYTable = kYSteps + 2;  // Y is clamped to 1 (white is 1 up to rounding)

double srgb_to_linear(int v) {
  const double c = v / 255.0;
  return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
}
double lstar_of_y(double y) {  // Yn = 1
  constexpr double kEps = 216.0 / 24389.0, kKappa = 24389.0 / 27.0;
  return y > kEps ? 116.0 * std::cbrt(y) - 16.0 : kKappa * y;
}

struct ColourTables {
  float lin[256];          // sRGB byte -> linear
  float l_gray[256];       // gray byte -> L byte scale (exact, for 1-channel input)
  float l_of_y[kYTable][2];  // at Y = i / kYSteps: L byte scale, and its step to i + 1
  // Linear-RGB coefficients of Y, of 4X - un' d and 9Y - vn' d, and of d = X + 15 Y + 3 Z; then
  // u* - 0 = 13 L* (4X - un' d) / d (same for v*), folded into the byte scale below.
  float cy[3], cu[3], cv[3], cd[3];
  float u_gain, v_gain;    // U byte = u_gain * L byte * (4X - un' d) / d + u_off
  float u_off, v_off;
  ColourTables() {
    for (int i = 0; i < 256; ++i) {
      const double l = srgb_to_linear(i);
      lin[i] = float(l);
      l_gray[i] = float(lstar_of_y(l) * kLByte);
    }
    for (int i = 0; i < kYTable; ++i) {
      const double l0 = lstar_of_y(std::min(1.0, double(i) / kYSteps)) * kLByte;
      const double l1 = lstar_of_y(std::min(1.0, double(i + 1) / kYSteps)) * kLByte;
      l_of_y[i][0] = float(l0);
      l_of_y[i][1] = float(l1 - l0);
    }
    const double xn = kM[0][0] + kM[0][1] + kM[0][2], yn = kM[1][0] + kM[1][1] + kM[1][2],
                 zn = kM[2][0] + kM[2][1] + kM[2][2];
    const double dn = xn + 15 * yn + 3 * zn, un = 4 * xn / dn, vn = 9 * yn / dn;
    for (int c = 0; c < 3; ++c) {
      const double d = kM[0][c] + 15 * kM[1][c] + 3 * kM[2][c];
      cy[c] = float(kM[1][c]);
      cd[c] = float(d);
      cu[c] = float(4 * kM[0][c] - un * d);
      cv[c] = float(9 * kM[1][c] - vn * d);
    }
    // u* = 13 L* nu / d, L* = Lbyte / kLByte; U byte = (u* - kUMin) * 255 / kURange.
    u_gain = float(13.0 / kLByte * 255.0 / kURange);
    v_gain = float(13.0 / kLByte * 255.0 / kVRange);
    u_off = float(-kUMin * 255.0 / kURange);
    v_off = float(-kVMin * 255.0 / kVRange);
  }
};

const ColourTables& colour_tables() {
  static const ColourTables t;  // no heap: a static object, built on first use (the constructor)
  return t;
}

// Rounded to nearest (ties to even, as v_round) and clamped to 0..255.
inline std::uint8_t to_byte(float v) { return std::uint8_t(std::lrint(std::min(std::max(v, 0.0f), 255.0f))); }

// One channel of a cell row: the means of the column sums a[4 cx .. 4 cx + 3] (each a sum over the
// cell's four rows) as bytes, written to o[cx * kAcfChannels].
void cell_means_row(const float* __restrict a, std::uint8_t* __restrict o, int cw) {
  int cx = 0;
#if CV_SIMD128
  const cv::v_float32x4 k = cv::v_setall_f32(1.0f / 16.0f), lo = cv::v_setzero_f32(), hi = cv::v_setall_f32(255.0f);
  for (; cx + 4 <= cw; cx += 4) {
    cv::v_float32x4 p0, p1, p2, p3;
    cv::v_load_deinterleave(a + cx * kAcfCell, p0, p1, p2, p3);
    const cv::v_float32x4 m = cv::v_min(cv::v_max(((p0 + p1) + (p2 + p3)) * k, lo), hi);
    alignas(16) std::int32_t q[4];
    cv::v_store_aligned(q, cv::v_round(m));
    for (int j = 0; j < 4; ++j) o[(cx + j) * kAcfChannels] = std::uint8_t(q[j]);
  }
#endif
  for (; cx < cw; ++cx) {
    const float* p = a + cx * kAcfCell;
    o[cx * kAcfChannels] = to_byte(((p[0] + p[1]) + (p[2] + p[3])) * (1.0f / 16.0f));
  }
}

// Row helpers: restrict-qualified so that GCC vectorises them without alias checks.
void add_row(float* __restrict a, const float* __restrict b, int n) {
  for (int x = 0; x < n; ++x) a[x] += b[x];
}
void sub_row(float* __restrict a, const float* __restrict b, int n) {
  for (int x = 0; x < n; ++x) a[x] -= b[x];
}
// L* table position of each pixel: Y = cy . (r, g, b) in table steps.
void y_index_row(const float* __restrict r, const float* __restrict g, const float* __restrict b,
                 float* __restrict yi, const float* cy, int n) {
  const float c0 = cy[0], c1 = cy[1], c2 = cy[2];
  for (int x = 0; x < n; ++x)
    yi[x] = std::min((c0 * r[x] + c1 * g[x] + c2 * b[x]) * float(kYSteps), float(kYSteps));
}

void uv_row(const float* __restrict r, const float* __restrict g, const float* __restrict b,
            const float* __restrict L, float* __restrict U, float* __restrict V, const ColourTables& T, int n) {
  const float cu0 = T.cu[0], cu1 = T.cu[1], cu2 = T.cu[2];
  const float cv0 = T.cv[0], cv1 = T.cv[1], cv2 = T.cv[2];
  const float cd0 = T.cd[0], cd1 = T.cd[1], cd2 = T.cd[2];
  const float ug = T.u_gain, vg = T.v_gain, uo = T.u_off, vo = T.v_off;
  for (int x = 0; x < n; ++x) {
    const float rr = r[x], gg = g[x], bb = b[x];
    const float l = L[x] / (cd0 * rr + cd1 * gg + cd2 * bb + 1e-30f);  // black: L = 0
    U[x] = ug * l * (cu0 * rr + cu1 * gg + cu2 * bb) + uo;
    V[x] = vg * l * (cv0 * rr + cv1 * gg + cv2 * bb) + vo;
  }
}

// Gradient of L in units of [0, 1] intensity: central differences, one-sided at the borders.
constexpr float kC = 0.5f / 255.0f, kE = 1.0f / 255.0f;

// The magnitude of row L (up, dn: the rows above and below, sy: their difference's factor).
void magnitude_row(const float* __restrict L, const float* __restrict up, const float* __restrict dn, float sy,
                   float* __restrict M, int w) {
  int x = 1;
#if CV_SIMD128
  // std::sqrt keeps GCC from vectorising (errno); v_sqrt is the plain instruction.
  const cv::v_float32x4 vc = cv::v_setall_f32(kC), vs = cv::v_setall_f32(sy);
  for (; x + 4 <= w - 1; x += 4) {
    const cv::v_float32x4 gx = (cv::v_load(L + x + 1) - cv::v_load(L + x - 1)) * vc;
    const cv::v_float32x4 gy = (cv::v_load(dn + x) - cv::v_load(up + x)) * vs;
    cv::v_store(M + x, cv::v_sqrt(gx * gx + gy * gy));
  }
#endif
  for (; x < w - 1; ++x) {
    const float gx = (L[x + 1] - L[x - 1]) * kC, gy = (dn[x] - up[x]) * sy;
    M[x] = std::sqrt(gx * gx + gy * gy);
  }
  const float gx0 = (L[1] - L[0]) * kE, gy0 = (dn[0] - up[0]) * sy;
  M[0] = std::sqrt(gx0 * gx0 + gy0 * gy0);
  const float gx1 = (L[w - 1] - L[w - 2]) * kE, gy1 = (dn[w - 1] - up[w - 1]) * sy;
  M[w - 1] = std::sqrt(gx1 * gx1 + gy1 * gy1);
}

// Orientation bins are centred on k * 30 degrees (k = 0..5; bin 0 takes [165, 180) and [0, 15)), so
// axis-aligned gradients sit in the middle of a bin. With ax = |gx|, ay = |gy|, the angle from the
// nearer x half-axis passes 15, 45, 75 degrees when ay >= tan15 ax, ay >= ax, ay >= tan75 ax (m1, m2,
// m3); gx gy >= 0 says the gradient lies in [0, 90] degrees (folded into [0, 180)), else in [90, 180):
//   bin 0: !m1   bin 1: m1 !m2 (first quadrant)   bin 2: m2 !m3 (first)   bin 3: m3
//   bin 4: m2 !m3 (second quadrant)   bin 5: m1 !m2 (second).
// (The quadrant only matters when gx and gy are both non-zero, where the sign of gx gy is exact.)
constexpr float kTan15 = 0.267949192f, kTan75 = 3.732050808f;

// Adds row y's normalised magnitude N to the cell row's column sums: a3 (channel 3) and a4..a9
// (channels 4..9, by bin), for x in [x0, x1). gx = (L[x + dxr] - L[x - dxl]) * sx.
inline void grad_channels(const float* __restrict L, const float* __restrict up, const float* __restrict dn,
                          float sy, const float* __restrict N, float* __restrict a3, float* __restrict a4,
                          float* __restrict a5, float* __restrict a6, float* __restrict a7,
                          float* __restrict a8, float* __restrict a9, int x0, int x1, float sx, int dxl, int dxr) {
  int x = x0;
#if CV_SIMD128
  // GCC does not if-convert the ordered comparisons (-ftrapping-math), so this loop is explicit.
  const cv::v_float32x4 vsx = cv::v_setall_f32(sx), vsy = cv::v_setall_f32(sy), zero = cv::v_setzero_f32();
  const cv::v_float32x4 t15 = cv::v_setall_f32(kTan15), t75 = cv::v_setall_f32(kTan75);
  for (; x + 4 <= x1; x += 4) {
    const cv::v_float32x4 gx = (cv::v_load(L + x + dxr) - cv::v_load(L + x - dxl)) * vsx;
    const cv::v_float32x4 gy = (cv::v_load(dn + x) - cv::v_load(up + x)) * vsy;
    const cv::v_float32x4 ax = cv::v_abs(gx), ay = cv::v_abs(gy);
    const cv::v_float32x4 m1 = ay >= t15 * ax, m2 = ay >= ax, m3 = ay >= t75 * ax;
    const cv::v_float32x4 first = gx * gy >= zero;
    const cv::v_float32x4 s1 = m1 & ~m2, s2 = m2 & ~m3;
    const cv::v_float32x4 n = cv::v_load(N + x);
    cv::v_store(a3 + x, cv::v_load(a3 + x) + n);
    cv::v_store(a4 + x, cv::v_load(a4 + x) + (n & ~m1));
    cv::v_store(a5 + x, cv::v_load(a5 + x) + (n & (s1 & first)));
    cv::v_store(a6 + x, cv::v_load(a6 + x) + (n & (s2 & first)));
    cv::v_store(a7 + x, cv::v_load(a7 + x) + (n & m3));
    cv::v_store(a8 + x, cv::v_load(a8 + x) + (n & (s2 & ~first)));
    cv::v_store(a9 + x, cv::v_load(a9 + x) + (n & (s1 & ~first)));
  }
#endif
  for (; x < x1; ++x) {
    const float gx = (L[x + dxr] - L[x - dxl]) * sx, gy = (dn[x] - up[x]) * sy;
    const float ax = std::fabs(gx), ay = std::fabs(gy);
    const bool m1 = ay >= kTan15 * ax, m2 = ay >= ax, m3 = ay >= kTan75 * ax, first = gx * gy >= 0;
    const float n = N[x];
    a3[x] += n;
    a4[x] += !m1 ? n : 0.0f;
    a5[x] += m1 && !m2 && first ? n : 0.0f;
    a6[x] += m2 && !m3 && first ? n : 0.0f;
    a7[x] += m3 ? n : 0.0f;
    a8[x] += m2 && !m3 && !first ? n : 0.0f;
    a9[x] += m1 && !m2 && !first ? n : 0.0f;
  }
}

// In place: hs holds the box sums and becomes N.
void normalise_row(const float* __restrict M, float* __restrict hs, const float* __restrict invcx,
                   float invcy, float gain, float eps, int n) {
  for (int x = 0; x < n; ++x) hs[x] = gain * M[x] / (hs[x] * invcx[x] * invcy + eps);
}

// Buffers (all allocated by the constructor): L_ and mag_ are full-resolution planes of L (byte
// scale) and of the gradient magnitude M; U_, V_ one row of U and V; ori_ the vertical running sums
// of M (the orientation bins go straight into the column sums); smooth_ one row of S(M), then of the
// normalised magnitude. tmp_ holds kTmpRows rows of the width:
constexpr int kRowInvCount = 0;   // 1 / (columns in the clipped horizontal box) per x
constexpr int kRowAcc = 1;        // 10 rows: the current cell row's per-column sums, channel k at 1 + k
constexpr int kRowScratch = 11;   // 4 rows: linear R, G, B and the L* table index of a pixel row
constexpr int kTmpRows = 15;

// Sum of c over [x - r, x + r] clipped to [0, w), for x in [0, n): running sums along four
// quarters of [0, n) at once (n is a multiple of 4) so that the four dependency chains overlap.
void box_sum_row(const float* __restrict c, float* __restrict out, int r, int n, int w) {
  const int q = n / 4;
  float s[4];
  for (int k = 0; k < 4; ++k) {
    const int x0 = k * q;
    float t = 0;
    for (int i = std::max(0, x0 - r); i <= std::min(w - 1, x0 + r); ++i) t += c[i];
    s[k] = t;
  }
  for (int j = 0; j < q; ++j) {
    for (int k = 0; k < 4; ++k) {
      const int x = k * q + j;
      out[x] = s[k];
      const float in = x + r + 1 < w ? c[x + r + 1] : 0.0f;
      const float old = x - r >= 0 ? c[x - r] : 0.0f;
      s[k] += in - old;
    }
  }
}

}  // namespace

AcfExtractor::AcfExtractor(int width, int height, const AcfConfig& cfg)
    : cfg_(cfg), w_(width), h_(height), cw_(0), ch_(0) {
  (void)colour_tables();
  if (width < kAcfCell || height < kAcfCell) {
    w_ = h_ = 0;
    return;
  }
  cfg_.smooth_radius = std::max(0, cfg_.smooth_radius);
  cfg_.norm_eps = std::max(cfg_.norm_eps, 1e-12f);
  cw_ = width / kAcfCell;
  ch_ = height / kAcfCell;
  const std::size_t n = std::size_t(width) * std::size_t(height), w = std::size_t(width);
  L_.assign(n, 0.0f);
  mag_.assign(n, 0.0f);
  U_.assign(w, 0.0f);
  V_.assign(w, 0.0f);
  ori_.assign(w, 0.0f);
  smooth_.assign(w, 0.0f);
  tmp_.assign(w * kTmpRows, 0.0f);
}

std::uint64_t AcfExtractor::buffer_bytes(int width, int height) {
  if (width < kAcfCell || height < kAcfCell) return 0;
  const std::uint64_t n = std::uint64_t(width) * std::uint64_t(height), w = std::uint64_t(width);
  return (2 * n + 4 * w + kTmpRows * w) * sizeof(float);
}

AcfView AcfExtractor::compute(ConstImageU8 image, bool rgb_order, std::uint8_t* out) {
  if (out == nullptr || cw_ <= 0 || image.empty() || image.width != w_ || image.height != h_ ||
      (image.channels != 3 && image.channels != 1) || image.stride < std::ptrdiff_t(w_) * image.channels)
    return {};
  const ColourTables& T = colour_tables();
  const int w = w_, h = h_, cw = cw_, wc = cw * kAcfCell, hc = ch_ * kAcfCell;
  float* tmp = tmp_.data();
  float* acc = tmp + std::size_t(kRowAcc) * w;
  auto acc_row = [&](int k) { return acc + std::size_t(k) * w; };

  // Writes the cell means of channels [k0, k0 + nk) of cell row cy from the column sums in acc.
  auto flush_cells = [&](int cy, int k0, int nk) {
    std::uint8_t* o = out + std::size_t(cy) * cw * kAcfChannels;
    for (int k = k0; k < k0 + nk; ++k) cell_means_row(acc_row(k), o + k, cw);
  };

  // --- Pass A: L (full resolution, byte scale) and the L, U, V cell means. ----------------------
  const bool colour = image.channels == 3;
  const int ri = rgb_order ? 0 : 2, bi = rgb_order ? 2 : 0;
  float* lr = tmp + std::size_t(kRowScratch) * w;
  float* lg = lr + w;
  float* lb = lg + w;
  float* yi = lb + w;
  float* U = U_.data();
  float* V = V_.data();
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* src = image.row(y);
    float* L = L_.data() + std::size_t(y) * w;
    if (!colour) {
      for (int x = 0; x < w; ++x) L[x] = T.l_gray[src[x]];
    } else {
      for (int x = 0; x < w; ++x) {  // gathers
        lr[x] = T.lin[src[3 * x + ri]];
        lg[x] = T.lin[src[3 * x + 1]];
        lb[x] = T.lin[src[3 * x + bi]];
      }
      y_index_row(lr, lg, lb, yi, T.cy, w);
      for (int x = 0; x < w; ++x) {  // gather
        const int i = int(yi[x]);
        L[x] = T.l_of_y[i][0] + (yi[x] - float(i)) * T.l_of_y[i][1];
      }
      if (y < hc) uv_row(lr, lg, lb, L, U, V, T, wc);
    }
    if (y >= hc) continue;
    if ((y & 3) == 0) std::memset(acc, 0, sizeof(float) * 3 * w);
    add_row(acc_row(0), L, wc);
    if (colour) {
      add_row(acc_row(1), U, wc);
      add_row(acc_row(2), V, wc);
    }
    if ((y & 3) == 3) {
      if (colour) {
        flush_cells(y >> 2, 0, 3);
      } else {
        flush_cells(y >> 2, 0, 1);
        const std::uint8_t u0 = to_byte(T.u_off), v0 = to_byte(T.v_off);
        std::uint8_t* o = out + std::size_t(y >> 2) * cw * kAcfChannels;
        for (int cx = 0; cx < cw; ++cx) {
          o[cx * kAcfChannels + 1] = u0;
          o[cx * kAcfChannels + 2] = v0;
        }
      }
    }
  }

  // Rows above and below row y for its vertical difference, and that difference's factor.
  auto grad_rows = [&](int y, const float*& up, const float*& dn, float& sy) {
    const float* L0 = L_.data();
    if (y == 0) {
      up = L0, dn = L0 + w, sy = kE;
    } else if (y == h - 1) {
      up = L0 + std::size_t(h - 2) * w, dn = L0 + std::size_t(h - 1) * w, sy = kE;
    } else {
      up = L0 + std::size_t(y - 1) * w, dn = L0 + std::size_t(y + 1) * w, sy = kC;
    }
  };

  // --- Pass B: gradient magnitude M. ----------------------------------------------------------
  for (int y = 0; y < h; ++y) {
    const float *up, *dn;
    float sy;
    grad_rows(y, up, dn, sy);
    magnitude_row(L_.data() + std::size_t(y) * w, up, dn, sy, mag_.data() + std::size_t(y) * w, w);
  }

  // --- Pass C: S(M), a box mean by running sums (vertical sums carried down the rows, then along
  // each row), the normalised magnitude N = M / (S + eps), its orientation bins, and the cell means
  // of channels 3..9. -------------------------------------------------------------------------
  const int r = cfg_.smooth_radius;
  const float gain = cfg_.magnitude_gain * 255.0f, eps = cfg_.norm_eps;
  float* colsum = ori_.data();
  float* invcx = tmp + std::size_t(kRowInvCount) * w;
  for (int x = 0; x < w; ++x) invcx[x] = 1.0f / float(std::min(x + r, w - 1) - std::max(x - r, 0) + 1);
  std::memset(colsum, 0, sizeof(float) * w);
  for (int yy = 0; yy <= std::min(r, h - 1); ++yy) add_row(colsum, mag_.data() + std::size_t(yy) * w, w);
  float* S = smooth_.data();
  for (int y = 0; y < hc; ++y) {
    if (y > 0) {
      if (y + r < h) add_row(colsum, mag_.data() + std::size_t(y + r) * w, w);
      if (y - r - 1 >= 0) sub_row(colsum, mag_.data() + std::size_t(y - r - 1) * w, w);
    }
    const float invcy = 1.0f / float(std::min(y + r, h - 1) - std::max(y - r, 0) + 1);
    box_sum_row(colsum, S, r, wc, w);
    normalise_row(mag_.data() + std::size_t(y) * w, S, invcx, invcy, gain, eps, wc);  // S := N

    const float* Lr = L_.data() + std::size_t(y) * w;
    const float *up, *dn;
    float sy;
    grad_rows(y, up, dn, sy);
    if ((y & 3) == 0) std::memset(acc_row(3), 0, sizeof(float) * 7 * w);
    float* a[7];
    for (int k = 0; k < 7; ++k) a[k] = acc_row(3 + k);
    // Column 0 (and w - 1 if it is in a cell) by one-sided differences, the others central.
    grad_channels(Lr, up, dn, sy, S, a[0], a[1], a[2], a[3], a[4], a[5], a[6], 0, 1, kE, 0, 1);
    const int xe = std::min(wc, w - 1);
    grad_channels(Lr, up, dn, sy, S, a[0], a[1], a[2], a[3], a[4], a[5], a[6], 1, xe, kC, 1, 1);
    if (xe < wc) grad_channels(Lr, up, dn, sy, S, a[0], a[1], a[2], a[3], a[4], a[5], a[6], xe, wc, kE, 1, 0);
    if ((y & 3) == 3) flush_cells(y >> 2, 3, 7);
  }
  return AcfView{out, cw, ch_};
}

}  // namespace dub4
