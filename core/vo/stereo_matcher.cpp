#include "core/vo/stereo_matcher.h"

#include <algorithm>
#include <climits>
#include <cmath>

#include "core/vo/patch_sad.h"

namespace dub4 {
namespace {

constexpr int kHalfW = 7, kHalfH = 3;  // patch x in [-7, 7], y in [-3, 3]: centred on the corner

// SAD of the 15x7 patch at (xl, yl) in `a` against (xr, yr) in `b` (core/vo/patch_sad.h): the whole
// patch or one half. A symmetric patch matters: a half-pixel offset between the patch centre and the
// corner biases disparity wherever depth varies across the patch (walls seen obliquely).
inline unsigned masked_sad(ConstImageU8 a, int xl, int yl, ConstImageU8 b, int xr, int yr, int mask_index) {
  return sad_15x7(a.data, a.stride, xl, yl, b.data, b.stride, xr, yr, SadWindow(mask_index));
}

inline unsigned patch_sad(ConstImageU8 a, int xl, int yl, ConstImageU8 b, int xr, int yr) {
  return masked_sad(a, xl, yl, b, xr, yr, 0);
}

// Integer disparity in [d - 2, d + 2] that minimises one half's SAD (half 1 left, 2 right): a match
// whose halves want different disparities straddles a depth edge and belongs to neither surface.
int half_best(ConstImageU8 left, ConstImageU8 right, int x, int y, int yr, int d, int half, int dmin, int dmax) {
  unsigned best = UINT_MAX;
  int arg = d;
  for (int k = std::max(dmin, d - 2); k <= std::min(dmax, d + 2); ++k) {
    const unsigned c = masked_sad(left, x, y, right, x - k, yr, half);
    if (c < best) best = c, arg = k;
  }
  return arg;
}

struct Best {
  unsigned sad = UINT_MAX, second = UINT_MAX;
  int pos = -1, row = 0;
  unsigned left_sad = UINT_MAX, right_sad = UINT_MAX;  // neighbours of the best, for sub-pixel
};

// Scans candidate positions x = x0 - d (or x0 + d) for d in [dmin, dmax] on one row of `b`.
template <int Sign>
void scan_row(ConstImageU8 a, int xa, int ya, ConstImageU8 b, int yb, int dmin, int dmax, unsigned* costs,
              Best& best) {
  for (int d = dmin; d <= dmax; ++d) costs[d - dmin] = patch_sad(a, xa, ya, b, xa + Sign * d, yb);
  for (int d = dmin; d <= dmax; ++d) {
    const unsigned c = costs[d - dmin];
    if (c < best.sad) {
      // The old best becomes second only if it is not a neighbour of the new best (any row: the
      // same disparity one row off is the same match, not a rival).
      if (best.pos < 0 || std::abs(best.pos - d) > 1) best.second = std::min(best.second, best.sad);
      best.sad = c;
      best.pos = d;
      best.row = yb;
      best.left_sad = d > dmin ? costs[d - dmin - 1] : UINT_MAX;
      best.right_sad = d < dmax ? costs[d - dmin + 1] : UINT_MAX;
    } else if (std::abs(best.pos - d) > 1 && c < best.second) {
      best.second = c;
    }
  }
}

// Sub-pixel offset of the cost minimum. SAD is an L1 cost, so its minimum is a "V", not a parabola:
// the equiangular fit (two lines of equal, opposite slope through the three costs) is unbiased for
// it, where a parabola pulls disparities towards integers.
float subpixel_offset(unsigned l, unsigned c, unsigned r) {
  if (l == UINT_MAX || r == UINT_MAX) return 0.0f;
  const float fl = float(l), fc = float(c), fr = float(r);
  const float slope = std::max(fl, fr) - fc;
  if (slope <= 0) return 0.0f;
  return std::clamp(0.5f * (fl - fr) / slope, -0.5f, 0.5f);
}

}  // namespace

void match_stereo(ConstImageU8 left, ConstImageU8 right, const IVector<Keypoint>& kps, const StereoConfig& cfg,
                  IVector<StereoMatch>& out) {
  out.clear();
  const int W = left.width, H = left.height;
  const int max_range = std::max(1, cfg.max_disparity - cfg.min_disparity + 1);
  unsigned costs[512];
  const int range_cap = std::min(max_range, 512);
  for (std::size_t i = 0; i < kps.size(); ++i) {
    const int x = int(std::lround(kps[i].x)), y = int(std::lround(kps[i].y));
    if (y - kHalfH - cfg.row_search < 0 || y + kHalfH + cfg.row_search >= H || x + kHalfW + 1 >= W || x - kHalfW < 0)
      continue;
    // Right-image candidates x - d must keep the patch inside the image.
    const int dmin = cfg.min_disparity;
    const int dmax = std::min(cfg.min_disparity + range_cap - 1, x - kHalfW);
    if (dmax < dmin) continue;
    // The same row first; a neighbouring row wins only by a clear margin, because on a well
    // rectified pair off-row matches are mostly the patch sliding along an edge (biased disparity).
    Best best;
    scan_row<-1>(left, x, y, right, y, dmin, dmax, costs, best);
    for (int yr = y - cfg.row_search; yr <= y + cfg.row_search; ++yr) {
      if (yr == y) continue;
      Best other;
      scan_row<-1>(left, x, y, right, yr, dmin, dmax, costs, other);
      if (other.pos >= 0 && float(other.sad) < cfg.off_row_gain * float(best.sad)) best = other;
    }
    if (best.pos < 0 || best.sad > unsigned(cfg.max_mean_sad * 15 * 7)) continue;
    if (best.second != UINT_MAX && float(best.sad) >= cfg.uniqueness * float(best.second)) continue;
    // Left-right consistency: from the right match, the best left position along its row is x.
    const int xr = x - best.pos;
    Best back;
    const int bmax = std::min(cfg.min_disparity + range_cap - 1, W - kHalfW - 2 - xr);
    if (bmax < dmin) continue;
    scan_row<+1>(right, xr, best.row, left, y, dmin, bmax, costs, back);
    if (back.pos < 0 || std::abs(back.pos - best.pos) > cfg.lr_tolerance_px) continue;
    if (std::abs(half_best(left, right, x, y, best.row, best.pos, 1, dmin, dmax) -
                 half_best(left, right, x, y, best.row, best.pos, 2, dmin, dmax)) > cfg.max_half_disagreement)
      continue;
    const float d = float(best.pos) + subpixel_offset(best.left_sad, best.sad, best.right_sad);
    if (!(d > 0)) continue;
    if (!out.push_back({int(i), d, float(best.row)})) return;
  }
}

Eigen::Vector3d triangulate(const StereoGeometry& g, double u, double v, double d) {
  const double z = g.fx * g.baseline / d;
  return Eigen::Vector3d((u - g.cx) * z / g.fx, (v - g.cy) * z / g.fy, z);
}

Eigen::Matrix3d triangulation_covariance(const StereoGeometry& g, double u, double v, double d, double su, double sd) {
  // X = f(u, v, d); Sigma = J diag(su^2, su^2, sd^2) J^T.
  const double z = g.fx * g.baseline / d, dz_dd = -z / d;
  Eigen::Matrix3d J;
  J << z / g.fx, 0, (u - g.cx) / g.fx * dz_dd,  //
      0, z / g.fy, (v - g.cy) / g.fy * dz_dd,    //
      0, 0, dz_dd;
  const Eigen::Vector3d var(su * su, su * su, sd * sd);
  return J * var.asDiagonal() * J.transpose();
}

}  // namespace dub4
