#pragma once
// Oriented rectangles on the ground and whether two overlap (separating axes): the grid's lots, and
// the traffic's cars against each other and the rig's car.
#include <Eigen/Core>
#include <cmath>

namespace dub4::sim {

struct Footprint {
  Eigen::Vector2d c = Eigen::Vector2d::Zero();         // centre
  Eigen::Vector2d along = Eigen::Vector2d::UnitX();    // unit
  double half_along = 0, half_across = 0;
  double radius() const { return std::hypot(half_along, half_across); }
};

// True when the two rectangles, each grown by margin / 2, overlap.
inline bool footprints_overlap(const Footprint& a, const Footprint& b, double margin) {
  if ((a.c - b.c).norm() > a.radius() + b.radius() + margin) return false;
  const Eigen::Vector2d au(-a.along.y(), a.along.x()), bu(-b.along.y(), b.along.x());
  const Eigen::Vector2d axes[4] = {a.along, au, b.along, bu};
  const Eigen::Vector2d d = b.c - a.c;
  for (const Eigen::Vector2d& ax : axes) {
    const double ra = a.half_along * std::fabs(a.along.dot(ax)) + a.half_across * std::fabs(au.dot(ax));
    const double rb = b.half_along * std::fabs(b.along.dot(ax)) + b.half_across * std::fabs(bu.dot(ax));
    if (std::fabs(d.dot(ax)) > ra + rb + margin) return false;
  }
  return true;
}

}  // namespace dub4::sim
