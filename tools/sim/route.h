#pragma once
// A road centreline sampled by arc length: the town's closed loop (layout loop), or an open polyline
// (a street of the network, or the path a drive takes through it, tools/sim/road_network.h). World
// frame is x north, y east, z down (as the vehicle frame's Z), so heights above the road are negative z.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace dub4::sim {

struct RoutePoint {
  Eigen::Vector2d p;        // centreline position
  Eigen::Vector2d tangent;  // unit, direction of travel
  Eigen::Vector2d right;    // unit, to the right of travel: (-t.y, t.x)
  double curvature = 0;     // 1/m, + turning right
};

class Route {
 public:
  // A loop of `length` metres, shape drawn from `seed`.
  Route(double length, std::uint64_t seed);
  // An open centreline through the points of `polyline` (at least two, densely sampled: it is
  // followed as straight pieces), resampled about every 0.25 m with the last sample at its end.
  explicit Route(const std::vector<Eigen::Vector2d>& polyline);
  double length() const { return length_; }
  bool closed() const { return closed_; }
  // Closed: s wraps modulo the loop length. Open: beyond either end the line goes on straight along
  // the end's tangent (curvature 0).
  RoutePoint at(double s) const;
  // Minimum distance from a point to the centreline (metres; beyond ~60 m it may be an overestimate),
  // by a coarse grid lookup.
  double distance_to_centreline(const Eigen::Vector2d& q) const;
  // The samples, at s = i * step().
  const std::vector<Eigen::Vector2d>& samples() const { return pts_; }
  double step() const { return step_; }
  Eigen::Vector2d bbox_min() const { return lo_; }
  Eigen::Vector2d bbox_max() const { return hi_; }

 private:
  RoutePoint at_open(double s) const;
  void build_grid();

  bool closed_ = true;
  double length_ = 0, step_ = 0.25;
  std::vector<Eigen::Vector2d> pts_;  // at s = i * step_
  Eigen::Vector2d lo_, hi_;
  // Uniform grid of sample indices for distance queries.
  double cell_ = 10;
  int gw_ = 0, gh_ = 0;
  std::vector<std::vector<int>> grid_;
};

}  // namespace dub4::sim
