#include "tools/sim/road_network.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "tools/sim/random.h"

namespace dub4::sim {
namespace {

using Vec2 = Eigen::Vector2d;

Vec2 right_of(const Vec2& d) { return Vec2(-d.y(), d.x()); }
Vec2 rotate(const Vec2& d, double a) {
  return Vec2(std::cos(a) * d.x() - std::sin(a) * d.y(), std::sin(a) * d.x() + std::cos(a) * d.y());
}
double heading(const Vec2& d) { return std::atan2(d.y(), d.x()); }
// Angle from a to b in [0, 2 pi), clockwise seen from above (increasing atan2 with x north, y east).
double angle_to(const Vec2& a, const Vec2& b) {
  double d = heading(b) - heading(a);
  while (d < 0) d += 2 * M_PI;
  while (d >= 2 * M_PI) d -= 2 * M_PI;
  return d;
}

Vec2 hermite(const Vec2& p0, const Vec2& t0, const Vec2& p1, const Vec2& t1, double t) {
  const double t2 = t * t, t3 = t2 * t;
  return (2 * t3 - 3 * t2 + 1) * p0 + (t3 - 2 * t2 + t) * t0 + (-2 * t3 + 3 * t2) * p1 + (t3 - t2) * t1;
}

// An edge of the grid graph between two nodes, with its centreline from a to b.
struct Edge {
  int a = 0, b = 0;
  bool column = false;     // runs north-south (gives way at crossroads)
  Vec2 da, db;             // unit: direction out of a, and direction of travel arriving at b
  std::vector<Vec2> poly;  // a .. b, straight for kStraightEnd at both ends
  bool removed = false;
};

std::vector<Vec2> edge_polyline(const Vec2& A, const Vec2& dA, const Vec2& B, const Vec2& dB, double bend) {
  const Vec2 P0 = A + kStraightEnd * dA, P1 = B - kStraightEnd * dB;
  const Vec2 chord = P1 - P0;
  const Vec2 M = 0.5 * (P0 + P1) + bend * right_of(chord.normalized());
  const Vec2 tm = chord.normalized();
  const double c1 = (M - P0).norm(), c2 = (P1 - M).norm();
  std::vector<Vec2> poly = {A};
  for (int k = 0; k < 48; ++k) poly.push_back(hermite(P0, dA * c1, M, tm * c1, k / 48.0));
  for (int k = 0; k < 48; ++k) poly.push_back(hermite(M, tm * c2, P1, dB * c2, k / 48.0));
  poly.push_back(P1);
  poly.push_back(B);
  return poly;
}

}  // namespace

const char* layout_name(Layout l) { return l == Layout::Loop ? "loop" : "grid"; }

bool parse_layout(const std::string& text, Layout& out) {
  if (text == "loop") out = Layout::Loop;
  else if (text == "grid") out = Layout::Grid;
  else return false;
  return true;
}

void append_arc(std::vector<Vec2>& out, const Vec2& p, const Vec2& h, double turn, double radius, double step) {
  if (!(std::fabs(turn) > 1e-9) || !(radius > 0) || !std::isfinite(radius)) return;
  const int n = std::max(2, int(std::ceil(std::fabs(turn) * radius / step)));
  const double sign = turn > 0 ? 1.0 : -1.0;
  const Vec2 r = right_of(h);
  for (int k = 1; k <= n; ++k) {
    const double a = std::fabs(turn) * k / n;
    out.push_back(p + h * (radius * std::sin(a)) + r * (sign * radius * (1 - std::cos(a))));
  }
}

RoadNetwork RoadNetwork::loop(double length, std::uint64_t seed) {
  RoadNetwork net;
  net.layout_ = Layout::Loop;
  net.streets_.push_back(Street{Route(length, seed), {}, false});
  net.lo_ = net.streets_[0].centreline.bbox_min();
  net.hi_ = net.streets_[0].centreline.bbox_max();
  return net;
}

RoadNetwork RoadNetwork::grid(std::uint64_t seed) {
  Rng rng(hash_combine(seed, 0x47524944ull));
  // Row lines at x = X[i] (streets running east-west), column lines at y = Y[j] (north-south), blocks
  // of 80-150 m, added until the grid holds about 5 km of street.
  auto block = [&] { return rng.uniform(80, 150); };
  std::vector<double> X = {0}, Y = {0};
  for (int i = 0; i < 3; ++i) X.push_back(X.back() + block());
  for (int j = 0; j < 4; ++j) Y.push_back(Y.back() + block());
  auto estimate = [&] { return double(X.size()) * Y.back() + double(Y.size()) * X.back(); };
  while (estimate() < 5000) {
    if (X.back() < Y.back()) X.push_back(X.back() + block());
    else Y.push_back(Y.back() + block());
  }
  const int nr = int(X.size()), nc = int(Y.size());
  auto id = [&](int i, int j) { return i * nc + j; };
  std::vector<Vec2> P(std::size_t(nr) * nc);
  for (int i = 0; i < nr; ++i)
    for (int j = 0; j < nc; ++j) P[id(i, j)] = Vec2(X[i] + rng.uniform(-6, 6), Y[j] + rng.uniform(-6, 6));
  // The two lines through every node: the row's direction (towards +y) and the column's (+x), each a
  // little turned, crossing at 78-102 degrees.
  std::vector<Vec2> row_dir(P.size()), col_dir(P.size());
  const double deg = M_PI / 180;
  for (int i = 0; i < nr; ++i)
    for (int j = 0; j < nc; ++j) {
      const Vec2 r = (P[id(i, std::min(j + 1, nc - 1))] - P[id(i, std::max(j - 1, 0))]).normalized();
      const Vec2 c = (P[id(std::min(i + 1, nr - 1), j)] - P[id(std::max(i - 1, 0), j)]).normalized();
      row_dir[id(i, j)] = rotate(r, rng.uniform(-3, 3) * deg);
      Vec2 cd = rotate(c, rng.uniform(-3, 3) * deg);
      // Keep the crossing angle within 90 +- 12 degrees.
      const double psi = angle_to(cd, row_dir[id(i, j)]);  // from column to row, ~ +90 degrees
      const double clamped = std::clamp(psi, 78 * deg, 102 * deg);
      col_dir[id(i, j)] = rotate(row_dir[id(i, j)], -clamped);
    }
  std::vector<Edge> edges;
  std::vector<std::vector<int>> adj(P.size());
  auto add_edge = [&](int a, int b, bool column) {
    Edge e;
    e.a = a;
    e.b = b;
    e.column = column;
    e.da = column ? col_dir[a] : row_dir[a];
    e.db = column ? col_dir[b] : row_dir[b];
    const double len = (P[b] - P[a]).norm();
    // Half the streets bend a little sideways in the middle; all follow their ends' directions.
    const double bend = rng.chance(0.5) ? rng.uniform(-1, 1) * std::min(3.0, 0.03 * len) : 0.0;
    e.poly = edge_polyline(P[a], e.da, P[b], e.db, bend);
    adj[a].push_back(int(edges.size()));
    adj[b].push_back(int(edges.size()));
    edges.push_back(std::move(e));
  };
  for (int i = 0; i < nr; ++i)
    for (int j = 0; j + 1 < nc; ++j) add_edge(id(i, j), id(i, j + 1), false);
  for (int i = 0; i + 1 < nr; ++i)
    for (int j = 0; j < nc; ++j) add_edge(id(i, j), id(i + 1, j), true);
  // Thin some interior crossroads to T-junctions: drop edges between two interior crossroads (each
  // node loses at most one edge), keeping the graph connected.
  std::vector<int> degree(P.size(), 0);
  for (const auto& e : edges) ++degree[e.a], ++degree[e.b];
  auto interior = [&](int n) {
    const int i = n / nc, j = n % nc;
    return i > 0 && j > 0 && i + 1 < nr && j + 1 < nc;
  };
  std::vector<int> order(edges.size());
  std::iota(order.begin(), order.end(), 0);
  for (std::size_t k = order.size(); k > 1; --k) std::swap(order[k - 1], order[std::size_t(rng.next() % k)]);
  int removable = 0;
  for (const auto& e : edges) removable += interior(e.a) && interior(e.b);
  int to_remove = std::max(1, removable / 5);
  auto connected = [&] {
    std::vector<bool> seen(P.size(), false);
    std::vector<int> stack = {0};
    seen[0] = true;
    int count = 1;
    while (!stack.empty()) {
      const int n = stack.back();
      stack.pop_back();
      for (int ei : adj[n]) {
        if (edges[ei].removed) continue;
        const int m = edges[ei].a == n ? edges[ei].b : edges[ei].a;
        if (!seen[m]) seen[m] = true, ++count, stack.push_back(m);
      }
    }
    return count == int(P.size());
  };
  for (int ei : order) {
    if (to_remove == 0) break;
    Edge& e = edges[ei];
    if (!interior(e.a) || !interior(e.b) || degree[e.a] != 4 || degree[e.b] != 4) continue;
    e.removed = true;
    if (!connected()) {
      e.removed = false;
      continue;
    }
    --degree[e.a];
    --degree[e.b];
    --to_remove;
  }
  // Junctions are the nodes where three or four edges meet; the grid's outer corners (two edges) are
  // rounded bends inside a street.
  std::vector<int> junction_of(P.size(), -1);
  RoadNetwork net;
  net.layout_ = Layout::Grid;
  for (std::size_t n = 0; n < P.size(); ++n)
    if (degree[n] >= 3) {
      junction_of[n] = int(net.junctions_.size());
      Junction j;
      j.p = P[n];
      net.junctions_.push_back(j);
    }
  struct Oriented {
    std::vector<Vec2> poly;
    Vec2 d_out, d_in;  // out of the first node; travel direction into the last
    int from, to;
  };
  auto oriented = [&](int ei, int from) {
    const Edge& e = edges[ei];
    Oriented o;
    o.poly = e.poly;
    o.d_out = e.da;
    o.d_in = e.db;
    o.from = e.a;
    o.to = e.b;
    if (from != e.a) {
      std::reverse(o.poly.begin(), o.poly.end());
      o.d_out = -e.db;
      o.d_in = -e.da;
      std::swap(o.from, o.to);
    }
    return o;
  };
  std::vector<bool> used(edges.size(), false);
  struct Pending {
    Vec2 dir[2];  // out of the junction at each end
    bool give_way[2];
  };
  std::vector<Pending> pending;
  for (std::size_t n = 0; n < P.size(); ++n) {
    if (junction_of[n] < 0) continue;
    for (int e0 : adj[n]) {
      if (edges[e0].removed || used[e0]) continue;
      used[e0] = true;
      Oriented cur = oriented(e0, int(n));
      std::vector<Vec2> poly = cur.poly;
      const Vec2 start_dir = cur.d_out;
      const bool start_column = edges[e0].column;
      bool end_column = start_column;
      // Through the bends (degree-2 nodes) until the next junction.
      while (junction_of[cur.to] < 0) {
        const int m = cur.to;
        int next = -1;
        for (int ei : adj[m])
          if (!edges[ei].removed && !used[ei]) next = ei;
        used[next] = true;
        Oriented nx = oriented(next, m);
        const double turn = std::remainder(heading(nx.d_out) - heading(cur.d_in), 2 * M_PI);
        // A radius whose tangent length stays on the straight ends (the bend is at most 102 degrees).
        const double u = std::min(14 * std::tan(std::fabs(turn) / 2), kStraightEnd - 0.5);
        const double radius = u / std::tan(std::fabs(turn) / 2);
        poly.back() = P[m] - u * cur.d_in;
        append_arc(poly, poly.back(), cur.d_in, turn, radius, 0.5);
        poly.pop_back();  // the arc's last point is the next edge's first (trimmed) point
        nx.poly.front() = P[m] + u * nx.d_out;
        poly.insert(poly.end(), nx.poly.begin(), nx.poly.end());
        end_column = edges[next].column;
        cur = nx;
      }
      Street s{Route(poly), {}, start_column && end_column};
      s.end[0].junction = junction_of[n];
      s.end[1].junction = junction_of[cur.to];
      net.streets_.push_back(std::move(s));
      pending.push_back({{start_dir, -cur.d_in}, {start_column, end_column}});
    }
  }
  for (std::size_t si = 0; si < net.streets_.size(); ++si)
    for (int end = 0; end < 2; ++end) {
      JunctionArm a;
      a.street = int(si);
      a.end = end;
      a.dir = pending[si].dir[end];
      a.give_way = pending[si].give_way[end];  // columns give way at crossroads; T stems decided below
      net.junctions_[std::size_t(net.streets_[si].end[end].junction)].arms.push_back(a);
    }
  net.finish();
  return net;
}

void RoadNetwork::finish() {
  const double hw = kRoadHalfWidth, rc = kKerbRadius;
  for (Junction& j : junctions_) {
    std::stable_sort(j.arms.begin(), j.arms.end(),
                     [](const JunctionArm& a, const JunctionArm& b) { return heading(a.dir) < heading(b.dir); });
    const std::size_t n = j.arms.size();
    j.corners.assign(n, {});
    for (std::size_t i = 0; i < n; ++i) {
      const Vec2 da = j.arms[i].dir, db = j.arms[(i + 1) % n].dir;
      JunctionCorner& c = j.corners[i];
      c.angle = angle_to(da, db);
      if (std::fabs(c.angle - M_PI) < 0.02) {
        c.straight = true;
        c.angle = M_PI;
        continue;
      }
      const Vec2 bis = (da + db).normalized();
      c.centre = j.p + bis * ((hw + rc) / std::sin(c.angle / 2));
      c.tangent = (hw + rc) / std::tan(c.angle / 2);
    }
    bool through = false;
    for (const auto& c : j.corners) through = through || c.straight;
    for (std::size_t i = 0; i < n; ++i) {
      JunctionArm& a = j.arms[i];
      const double right = j.corners[i].tangent, left = j.corners[(i + n - 1) % n].tangent;
      a.cut = std::max(left, right);
      // At a T-junction the stem gives way and the through road does not.
      if (through) a.give_way = !j.corners[i].straight && !j.corners[(i + n - 1) % n].straight;
      StreetEnd& e = streets_[std::size_t(a.street)].end[a.end];
      e.cut = a.cut;
      // The arm's right is the street's right at its start and its left at its end.
      e.side_clear[a.end == 0 ? 1 : 0] = right;
      e.side_clear[a.end == 0 ? 0 : 1] = left;
    }
  }
  lo_ = hi_ = streets_[0].centreline.samples()[0];
  for (const auto& s : streets_)
    for (const auto& p : s.centreline.samples()) {
      lo_ = lo_.cwiseMin(p);
      hi_ = hi_.cwiseMax(p);
    }
  lo_ -= Vec2(60, 60);
  hi_ += Vec2(60, 60);
  gw_ = int((hi_.x() - lo_.x()) / cell_) + 1;
  gh_ = int((hi_.y() - lo_.y()) / cell_) + 1;
  grid_.assign(std::size_t(gw_) * gh_, {});
  for (std::size_t si = 0; si < streets_.size(); ++si) {
    const auto& pts = streets_[si].centreline.samples();
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const int gx = int((pts[i].x() - lo_.x()) / cell_), gy = int((pts[i].y() - lo_.y()) / cell_);
      grid_[std::size_t(gy) * gw_ + gx].push_back({int(si), int(i)});
    }
  }
}

double RoadNetwork::total_length() const {
  double total = 0;
  for (const auto& s : streets_) total += s.centreline.length();
  return total;
}

double RoadNetwork::distance_to_road(const Vec2& q) const {
  if (layout_ == Layout::Loop) return streets_[0].centreline.distance_to_centreline(q);
  const int gx = int(std::floor((q.x() - lo_.x()) / cell_)), gy = int(std::floor((q.y() - lo_.y()) / cell_));
  double best = 1e9;
  for (int r = 0; r <= 6 && best > (r - 1) * cell_; ++r)
    for (int y = gy - r; y <= gy + r; ++y)
      for (int x = gx - r; x <= gx + r; ++x) {
        if (std::max(std::abs(x - gx), std::abs(y - gy)) != r) continue;
        if (x < 0 || y < 0 || x >= gw_ || y >= gh_) continue;
        for (const auto& [si, i] : grid_[std::size_t(y) * gw_ + x])
          best = std::min(best, (streets_[std::size_t(si)].centreline.samples()[std::size_t(i)] - q).norm());
      }
  return best;
}

int RoadNetwork::arm_of(int junction, int street, int end) const {
  if (junction < 0 || junction >= int(junctions_.size())) return -1;
  const auto& arms = junctions_[std::size_t(junction)].arms;
  for (std::size_t i = 0; i < arms.size(); ++i)
    if (arms[i].street == street && arms[i].end == end) return int(i);
  return -1;
}

}  // namespace dub4::sim
