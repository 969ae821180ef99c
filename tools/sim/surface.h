#pragma once
// What a surface point looks like: spectral reflectance, emission and mirror-like reflection, from its
// material, texture, facade layout and the condition (snow, autumn, wet, night windows).
#include <Eigen/Core>
#include <cstdint>

#include "tools/sim/conditions.h"
#include "tools/sim/textures.h"
#include "tools/sim/world.h"

namespace dub4::sim {

struct SurfaceContext {
  const World& world;
  const Condition& cond;
  const TextureSet& tex;
  std::uint64_t seed;
  const std::vector<ObjectInfo>* moving_objects = nullptr;  // ids from world.objects.size() on (traffic)
};

struct SurfaceSample {
  Eigen::Vector3f albedo = Eigen::Vector3f::Zero();    // reflectance per channel
  Eigen::Vector3f emission = Eigen::Vector3f::Zero();  // radiance emitted
  float specular = 0;                                  // 0..1 strength of sky reflection
};

// P is the world point on `tri`; footprint is the pixel's size on the surface (metres) for filtering.
SurfaceSample sample_surface(const SurfaceContext& c, const Triangle& tri, const Eigen::Vector3f& P, float footprint);

}  // namespace dub4::sim
