#include "core/vo/subpixel_alignment.h"

#include <algorithm>
#include <cmath>

namespace dub4 {
namespace {

constexpr int kMaxHalf = 7;
constexpr int kMaxSide = 2 * kMaxHalf + 1;

inline float bilinear(ConstImageU8 img, float x, float y) {
  const int x0 = int(std::floor(x)), y0 = int(std::floor(y));
  const float fx = x - float(x0), fy = y - float(y0);
  const std::uint8_t* r0 = img.row(y0) + x0;
  const std::uint8_t* r1 = img.row(y0 + 1) + x0;
  const float top = float(r0[0]) + fx * (float(r0[1]) - float(r0[0]));
  const float bottom = float(r1[0]) + fx * (float(r1[1]) - float(r1[0]));
  return top + fy * (bottom - top);
}

bool inside(ConstImageU8 img, float x, float y, int margin) {
  return x - float(margin) >= 0 && y - float(margin) >= 0 && x + float(margin) + 1 < float(img.width) &&
         y + float(margin) + 1 < float(img.height);
}

// Template values and gradients; returns false if it does not fit.
bool load_template(ConstImageU8 t, int tx, int ty, int h, float* T, float* gx, float* gy) {
  if (!inside(t, float(tx), float(ty), h + 1)) return false;
  int k = 0;
  for (int j = -h; j <= h; ++j) {
    const std::uint8_t* r = t.row(ty + j);
    const std::uint8_t* up = t.row(ty + j - 1);
    const std::uint8_t* down = t.row(ty + j + 1);
    for (int i = -h; i <= h; ++i, ++k) {
      T[k] = float(r[tx + i]);
      gx[k] = 0.5f * (float(r[tx + i + 1]) - float(r[tx + i - 1]));
      gy[k] = 0.5f * (float(down[tx + i]) - float(up[tx + i]));
    }
  }
  return true;
}

// Mean and standard deviation of a patch.
void moments(const float* v, int n, float& mean, float& sd) {
  double s = 0, s2 = 0;
  for (int k = 0; k < n; ++k) s += v[k], s2 += double(v[k]) * v[k];
  mean = float(s / n);
  sd = float(std::sqrt(std::max(1e-6, s2 / n - (s / n) * (s / n))));
}

// In place: sampled patch -> residual against the template after matching mean and contrast. A gain
// change (auto-exposure) would otherwise push the patch along its gradients: a sub-pixel bias.
void photometric_residual(float* r, const float* T, float t_mean, float t_sd, int n) {
  float m, sd;
  moments(r, n, m, sd);
  const float g = t_sd / sd;
  for (int k = 0; k < n; ++k) r[k] = (r[k] - m) * g - (T[k] - t_mean);
}

}  // namespace

bool align_patch_2d(ConstImageU8 tmpl, int tx, int ty, ConstImageU8 img, float& x, float& y, const AlignConfig& cfg) {
  const int h = cfg.half < kMaxHalf ? cfg.half : kMaxHalf, n = (2 * h + 1) * (2 * h + 1);
  float T[kMaxSide * kMaxSide], gx[kMaxSide * kMaxSide], gy[kMaxSide * kMaxSide];
  if (!load_template(tmpl, tx, ty, h, T, gx, gy)) return false;
  float t_mean, t_std;
  moments(T, n, t_mean, t_std);
  // Hessian of the offset-compensated problem: gradients with their means removed.
  float mgx = 0, mgy = 0;
  for (int k = 0; k < n; ++k) mgx += gx[k], mgy += gy[k];
  mgx /= float(n);
  mgy /= float(n);
  double hxx = 0, hxy = 0, hyy = 0;
  for (int k = 0; k < n; ++k) {
    const double ax = gx[k] - mgx, ay = gy[k] - mgy;
    hxx += ax * ax;
    hxy += ax * ay;
    hyy += ay * ay;
  }
  const double det = hxx * hyy - hxy * hxy, tr = hxx + hyy;
  const double min_eig = 0.5 * (tr - std::sqrt(std::max(0.0, tr * tr - 4 * det)));
  if (!(min_eig > double(cfg.min_gradient) * n)) return false;
  const float x0 = x, y0 = y;
  float px = x, py = y;
  for (int it = 0; it < cfg.iterations; ++it) {
    if (!inside(img, px, py, h + 1)) return false;
    double bx = 0, by = 0;
    float r[kMaxSide * kMaxSide];
    int k = 0;
    for (int j = -h; j <= h; ++j)
      for (int i = -h; i <= h; ++i, ++k) r[k] = bilinear(img, px + float(i), py + float(j));
    photometric_residual(r, T, t_mean, t_std, n);
    for (k = 0; k < n; ++k) {
      bx += (gx[k] - mgx) * r[k];
      by += (gy[k] - mgy) * r[k];
    }
    const double dx = (hyy * bx - hxy * by) / det, dy = (hxx * by - hxy * bx) / det;
    px -= float(dx);
    py -= float(dy);
    if (std::fabs(px - x0) > cfg.max_shift_px || std::fabs(py - y0) > cfg.max_shift_px) return false;
    if (dx * dx + dy * dy < 1e-4) break;
  }
  x = px;
  y = py;
  return true;
}

bool align_patch_1d(ConstImageU8 tmpl, int tx, int ty, ConstImageU8 img, float& x, int y, const AlignConfig& cfg) {
  const int h = cfg.half < kMaxHalf ? cfg.half : kMaxHalf, n = (2 * h + 1) * (2 * h + 1);
  float T[kMaxSide * kMaxSide], gx[kMaxSide * kMaxSide], gy[kMaxSide * kMaxSide];
  if (!load_template(tmpl, tx, ty, h, T, gx, gy)) return false;
  float t_mean, t_std;
  moments(T, n, t_mean, t_std);
  float mgx = 0;
  for (int k = 0; k < n; ++k) mgx += gx[k];
  mgx /= float(n);
  double hxx = 0;
  for (int k = 0; k < n; ++k) hxx += double(gx[k] - mgx) * double(gx[k] - mgx);
  if (!(hxx > double(cfg.min_gradient) * n)) return false;
  const float x0 = x;
  float px = x;
  for (int it = 0; it < cfg.iterations; ++it) {
    if (!inside(img, px, float(y), h + 1)) return false;
    double bx = 0;
    float r[kMaxSide * kMaxSide];
    int k = 0;
    for (int j = -h; j <= h; ++j)
      for (int i = -h; i <= h; ++i, ++k) r[k] = bilinear(img, px + float(i), float(y + j));
    photometric_residual(r, T, t_mean, t_std, n);
    for (k = 0; k < n; ++k) bx += (gx[k] - mgx) * r[k];
    const double dx = bx / hxx;
    px -= float(dx);
    if (std::fabs(px - x0) > cfg.max_shift_px) return false;
    if (dx * dx < 1e-4) break;
  }
  x = px;
  return true;
}

}  // namespace dub4
