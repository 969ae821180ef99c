#pragma once
// Cast shadows from the sun: tiled orthographic shadow maps in sun space, built on demand for the
// places the cameras see and kept while they are in use. Lookups are read-only and thread-safe once
// prepare() has run for a frame.
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <unordered_map>
#include <vector>

#include "tools/sim/world.h"

namespace dub4::sim {

class SunShadows {
 public:
  SunShadows(const World& world, const Eigen::Vector3d& to_sun, std::uint8_t hidden_flags);

  // Makes sure tiles exist for the given world points (plus filter margin); evicts long-unused tiles.
  void prepare(const std::vector<Eigen::Vector3f>& points);

  // Fraction of the sun visible from P on a surface with normal n (1 lit, 0 in shadow), filtered over
  // about one texel. Points outside prepared tiles count as lit.
  struct Cursor {
    std::int64_t key = INT64_MIN;
    const float* tile = nullptr;
  };
  float visibility(const Eigen::Vector3f& P, const Eigen::Vector3f& n, Cursor& cursor) const;

  float max_distance() const { return 150.0f; }
  std::size_t tiles_resident() const { return tiles_.size(); }

 private:
  static constexpr int kTexels = 600;       // per tile side
  static constexpr float kTexel = 0.04f;    // metres
  struct Tile {
    std::vector<float> height;  // largest height towards the sun per texel
    std::uint64_t last_used = 0;
  };
  static std::int64_t key_of(std::int64_t ta, std::int64_t tb) { return ta * (std::int64_t(1) << 32) + tb; }
  void build_tile(std::int64_t ta, std::int64_t tb, Tile& tile) const;
  const float* fetch_tile(std::int64_t ta, std::int64_t tb, Cursor& c) const;

  const World& world_;
  Eigen::Vector3f s_, e1_, e2_;
  std::unordered_map<std::int64_t, std::vector<std::uint32_t>> casters_;  // tile key -> triangles
  std::unordered_map<std::int64_t, Tile> tiles_;
  std::uint64_t frame_ = 0;
};

}  // namespace dub4::sim
