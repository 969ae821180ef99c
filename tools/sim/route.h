#pragma once
// The road centreline: a closed, smooth loop sampled by arc length. World frame is x north, y east,
// z down (as the vehicle frame's Z), so heights above the road are negative z.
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
  double length() const { return length_; }
  // s wraps modulo the loop length.
  RoutePoint at(double s) const;
  // Minimum distance from a point to the centreline (metres), by a coarse grid lookup.
  double distance_to_centreline(const Eigen::Vector2d& q) const;
  Eigen::Vector2d bbox_min() const { return lo_; }
  Eigen::Vector2d bbox_max() const { return hi_; }

 private:
  double length_ = 0, step_ = 0.25;
  std::vector<Eigen::Vector2d> pts_;  // at s = i * step_
  Eigen::Vector2d lo_, hi_;
  // Uniform grid of sample indices for distance queries.
  double cell_ = 10;
  int gw_ = 0, gh_ = 0;
  std::vector<std::vector<int>> grid_;
};

}  // namespace dub4::sim
