#include "tools/sim/route.h"

#include <algorithm>
#include <cmath>

#include "tools/sim/random.h"

namespace dub4::sim {
namespace {

using Vec2 = Eigen::Vector2d;

// Control points around a rectangle of the right perimeter, jittered sideways so straights bend
// gently, with the corners kept so the loop has real bends.
std::vector<Vec2> control_points(double length, std::uint64_t seed) {
  Rng rng(hash_combine(seed, 0x524F555445ull));
  const double aspect = rng.uniform(1.2, 1.8);
  const double h = length / (2.0 * (1.0 + aspect)), w = aspect * h;
  const Vec2 corners[4] = {{0, 0}, {w, 0}, {w, h}, {0, h}};
  std::vector<Vec2> cps;
  for (int side = 0; side < 4; ++side) {
    const Vec2 a = corners[side], b = corners[(side + 1) % 4];
    const double side_len = (b - a).norm();
    const int n = std::max(2, int(std::round(side_len / 45.0)));
    const Vec2 dir = (b - a) / side_len, nrm(-dir.y(), dir.x());
    for (int i = 0; i < n; ++i) {
      Vec2 p = a + dir * (side_len * i / n);
      if (i > 0) p += nrm * rng.uniform(-0.06, 0.06) * std::min(side_len, 120.0);
      cps.push_back(p);
    }
  }
  return cps;
}

Vec2 catmull_rom(const Vec2& p0, const Vec2& p1, const Vec2& p2, const Vec2& p3, double t) {
  const double t2 = t * t, t3 = t2 * t;
  return 0.5 * ((2.0 * p1) + (-p0 + p2) * t + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * t2 +
                (-p0 + 3.0 * p1 - 3.0 * p2 + p3) * t3);
}

std::vector<Vec2> dense_loop(const std::vector<Vec2>& cps) {
  std::vector<Vec2> dense;
  const int n = int(cps.size());
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < 64; ++k)
      dense.push_back(catmull_rom(cps[(i + n - 1) % n], cps[i], cps[(i + 1) % n], cps[(i + 2) % n], k / 64.0));
  return dense;
}

double loop_length(const std::vector<Vec2>& pts) {
  double len = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) len += (pts[(i + 1) % pts.size()] - pts[i]).norm();
  return len;
}

}  // namespace

Route::Route(double length, std::uint64_t seed) : length_(length) {
  auto cps = control_points(length, seed);
  auto dense = dense_loop(cps);
  // The spline is a little shorter than the polygon: rescale until its length is exact.
  for (int it = 0; it < 3; ++it) {
    const double scale = length / loop_length(dense);
    for (auto& c : cps) c *= scale;
    dense = dense_loop(cps);
  }
  const double total = loop_length(dense);
  // Resample by arc length, stretching the last residual over the whole loop.
  const int n = int(std::round(length_ / step_));
  pts_.resize(n);
  double acc = 0;
  std::size_t j = 0;
  for (int i = 0; i < n; ++i) {
    const double target = i * step_ * total / length_;
    while (true) {
      const double seg = (dense[(j + 1) % dense.size()] - dense[j % dense.size()]).norm();
      if (acc + seg >= target || j + 1 >= dense.size() * 2) {
        const double t = seg > 0 ? (target - acc) / seg : 0;
        pts_[i] = dense[j % dense.size()] + t * (dense[(j + 1) % dense.size()] - dense[j % dense.size()]);
        break;
      }
      acc += seg;
      ++j;
    }
  }
  build_grid();
}

void Route::build_grid() {
  const int n = int(pts_.size());
  lo_ = hi_ = pts_[0];
  for (auto& p : pts_) {
    lo_ = lo_.cwiseMin(p);
    hi_ = hi_.cwiseMax(p);
  }
  lo_ -= Vec2(60, 60);
  hi_ += Vec2(60, 60);
  gw_ = int((hi_.x() - lo_.x()) / cell_) + 1;
  gh_ = int((hi_.y() - lo_.y()) / cell_) + 1;
  grid_.assign(std::size_t(gw_) * gh_, {});
  for (int i = 0; i < n; ++i) {
    const int gx = int((pts_[i].x() - lo_.x()) / cell_), gy = int((pts_[i].y() - lo_.y()) / cell_);
    grid_[std::size_t(gy) * gw_ + gx].push_back(i);
  }
}

Route::Route(const std::vector<Vec2>& polyline) : closed_(false) {
  std::vector<double> acc(polyline.size(), 0.0);
  for (std::size_t i = 1; i < polyline.size(); ++i) acc[i] = acc[i - 1] + (polyline[i] - polyline[i - 1]).norm();
  const double total = polyline.empty() ? 0 : acc.back();
  // Samples about every 0.25 m, the last exactly at the end, so s = length() is the polyline's end.
  const int n = std::max(2, int(std::lround(total / step_)) + 1);
  step_ = total > 0 ? total / (n - 1) : step_;
  length_ = total;
  pts_.resize(n, polyline.empty() ? Vec2(0, 0) : polyline[0]);
  std::size_t j = 0;
  for (int i = 0; i < n && polyline.size() >= 2; ++i) {
    const double target = i * step_;
    while (j + 2 < polyline.size() && acc[j + 1] < target) ++j;
    const double seg = acc[j + 1] - acc[j];
    const double t = seg > 0 ? std::clamp((target - acc[j]) / seg, 0.0, 1.0) : 0.0;
    pts_[i] = polyline[j] + t * (polyline[j + 1] - polyline[j]);
  }
  build_grid();
}

RoutePoint Route::at(double s) const {
  if (!closed_) return at_open(s);
  const int n = int(pts_.size());
  double u = std::fmod(s, length_);
  if (u < 0) u += length_;
  const double f = u / step_;
  const int i = int(f) % n;
  const double t = f - std::floor(f);
  const Vec2& a = pts_[i];
  const Vec2& b = pts_[(i + 1) % n];
  RoutePoint rp;
  rp.p = a + t * (b - a);
  // Tangent and curvature from neighbouring samples 2 m apart: smooth, and exact enough for poses.
  const int k = 8;
  const Vec2 pm = pts_[(i - k + n) % n] + t * (pts_[(i - k + 1 + n) % n] - pts_[(i - k + n) % n]);
  const Vec2 pp = pts_[(i + k) % n] + t * (pts_[(i + k + 1) % n] - pts_[(i + k) % n]);
  rp.tangent = (pp - pm).normalized();
  rp.right = Vec2(-rp.tangent.y(), rp.tangent.x());
  const Vec2 d2 = (pp - 2.0 * rp.p + pm) / std::pow(k * step_, 2);
  rp.curvature = d2.dot(rp.right);
  return rp;
}

RoutePoint Route::at_open(double s) const {
  const int n = int(pts_.size());
  RoutePoint rp;
  // Beyond an end: straight on along the end's tangent.
  if (s <= 0 || s >= length_) {
    const bool start = s <= 0;
    const Vec2 a = start ? pts_[0] : pts_[n - 1];
    const Vec2 b = start ? pts_[std::min(n - 1, 8)] : pts_[std::max(0, n - 9)];
    rp.tangent = start ? (b - a).normalized() : (a - b).normalized();
    rp.p = a + rp.tangent * (start ? s : s - length_);
    rp.right = Vec2(-rp.tangent.y(), rp.tangent.x());
    rp.curvature = 0;
    return rp;
  }
  const double f = s / step_;
  const int i = std::min(int(f), n - 2);
  const double t = f - i;
  rp.p = pts_[i] + t * (pts_[i + 1] - pts_[i]);
  // As for the loop: neighbours 2 m either side, clamped to the ends (where streets run straight).
  const int k = 8;
  auto sample = [&](int idx) {
    const int a = std::clamp(idx, 0, n - 1), b = std::clamp(idx + 1, 0, n - 1);
    return Vec2(pts_[a] + t * (pts_[b] - pts_[a]));
  };
  const Vec2 pm = sample(i - k), pp = sample(i + k);
  rp.tangent = (pp - pm).normalized();
  rp.right = Vec2(-rp.tangent.y(), rp.tangent.x());
  if (i - k >= 0 && i + k + 1 <= n - 1) {
    const Vec2 d2 = (pp - 2.0 * rp.p + pm) / std::pow(k * step_, 2);
    rp.curvature = d2.dot(rp.right);
  } else {  // one-sided near an end: the second difference of the nearest full window
    const int c = std::clamp(i, k, n - 2 - k);
    if (c - k >= 0 && c + k + 1 <= n - 1) {
      const Vec2 qm = pts_[c - k], qp = pts_[c + k], q = pts_[c];
      rp.curvature = ((qp - 2.0 * q + qm) / std::pow(k * step_, 2)).dot(rp.right);
    }
  }
  return rp;
}

double Route::distance_to_centreline(const Vec2& q) const {
  const int gx = int(std::floor((q.x() - lo_.x()) / cell_)), gy = int(std::floor((q.y() - lo_.y()) / cell_));
  double best = 1e9;
  for (int r = 0; r <= 6 && best > (r - 1) * cell_; ++r)
    for (int y = gy - r; y <= gy + r; ++y)
      for (int x = gx - r; x <= gx + r; ++x) {
        if (std::max(std::abs(x - gx), std::abs(y - gy)) != r) continue;
        if (x < 0 || y < 0 || x >= gw_ || y >= gh_) continue;
        for (int i : grid_[std::size_t(y) * gw_ + x]) best = std::min(best, (pts_[i] - q).norm());
      }
  return best;
}

}  // namespace dub4::sim
