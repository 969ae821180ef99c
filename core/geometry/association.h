#pragma once
// A data association, feature-type agnostic: a 2-D observation (u, v) in the live left image of a
// landmark X = (x, y, z, w) held in a reference frame (vehicle axes: X forward, Y right, Z down);
// w = 0 is a point at infinity. Each feature type has its own loss (SolverConfig).
#include <Eigen/Core>
#include <cstdint>

namespace dub4 {

enum class FeatureType : std::uint8_t { Brief = 0, Surf = 1, Patch = 2 };
constexpr int kFeatureTypeCount = 3;

struct Association {
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();
  Eigen::Vector4d X = Eigen::Vector4d(0, 0, 0, 1);
  FeatureType type = FeatureType::Brief;
  std::uint8_t camera = 0;  // which camera of the rig observed it (0 left, 1 right)
};

}  // namespace dub4
