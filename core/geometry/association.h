#pragma once
// A data association, feature-type agnostic: a 2-D observation (u, v) in the live left image of a
// landmark X = (x, y, z, w) held in a reference frame (vehicle axes: X forward, Y right, Z down);
// w = 0 is a point at infinity. Each feature type has its own loss (SolverConfig).
#include <Eigen/Core>
#include <cstdint>

namespace dub4 {

// The cues (thesis §7.2): BRIEF and SURF, each on the grayscale and on the illumination-invariant
// image, and place-dependent patches. The values are stored in maps: never renumber.
enum class FeatureType : std::uint8_t { BriefGray = 0, BriefInvariant = 1, SurfGray = 2, SurfInvariant = 3, Patch = 4 };
constexpr int kFeatureTypeCount = 5;
constexpr int kPointCueCount = 4;  // the point cues are FeatureType 0 .. 3

constexpr bool is_surf(FeatureType t) { return t == FeatureType::SurfGray || t == FeatureType::SurfInvariant; }
constexpr bool is_invariant(FeatureType t) {
  return t == FeatureType::BriefInvariant || t == FeatureType::SurfInvariant;
}
// "brief-gray", "brief-inv", "surf-gray", "surf-inv", "patch": the names of pod.yml and --cues.
const char* feature_type_name(FeatureType t);
// Parses one name above; false if it is none of them.
bool parse_feature_type(const char* name, FeatureType& out);

struct Association {
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();
  Eigen::Vector4d X = Eigen::Vector4d(0, 0, 0, 1);
  FeatureType type = FeatureType::BriefGray;
  std::uint8_t camera = 0;  // which camera of the rig observed it (0 left, 1 right)
};

}  // namespace dub4
