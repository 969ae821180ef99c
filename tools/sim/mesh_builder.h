#pragma once
// Appends textured triangles and simple solids (boxes, prisms, blobs) to a World.
#include "tools/sim/world.h"

namespace dub4::sim {

class MeshBuilder {
 public:
  explicit MeshBuilder(World& w) : tris_(w.triangles), objs_(w.objects) {}
  // Into other buffers (the traffic's per-frame meshes): object ids index `objects`.
  MeshBuilder(std::vector<Triangle>& triangles, std::vector<ObjectInfo>& objects) : tris_(triangles), objs_(objects) {}

  std::uint32_t add_object(ObjectKind kind, const Eigen::Vector3d& centre,
                           const Eigen::Vector3f& colour = Eigen::Vector3f(0.5f, 0.5f, 0.5f));

  // Triangle with explicit per-vertex uv (metres); the map is affine over the triangle.
  void tri(const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c,
           const Eigen::Vector2f& ta, const Eigen::Vector2f& tb, const Eigen::Vector2f& tc);
  void quad(const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c, const Eigen::Vector3f& d,
            const Eigen::Vector2f& ta, const Eigen::Vector2f& tb, const Eigen::Vector2f& tc,
            const Eigen::Vector2f& td);
  // Vertical wall from (p0, p1) on the ground, z_bottom..z_top (z down: z_top < z_bottom).
  // uv: u along the wall from p0, v height above z_bottom.
  void wall(const Eigen::Vector2f& p0, const Eigen::Vector2f& p1, float z_bottom, float z_top, float u0 = 0);
  // Upright box: centre, unit axis `along`, half extents, z range; walls use the current material.
  void box(const Eigen::Vector2f& centre, const Eigen::Vector2f& along, float half_along, float half_across,
           float z_bottom, float z_top, Material top_material, std::uint8_t top_flags = 0);
  // Upright n-sided prism (posts, trunks, post boxes) with a top cap.
  void prism(const Eigen::Vector2f& centre, float radius, int sides, float z_bottom, float z_top);
  // Lumpy ellipsoid (tree crowns), jittered by `seed`.
  void blob(const Eigen::Vector3f& centre, const Eigen::Vector3f& radii, std::uint64_t seed);

  // State applied to the triangles that follow.
  MeshBuilder& material(Material m) { mat_ = m; return *this; }
  MeshBuilder& object(std::uint32_t id) { obj_ = id; return *this; }
  MeshBuilder& flags(std::uint8_t f) { flags_ = f; return *this; }
  MeshBuilder& layout(std::uint16_t l) { layout_ = l; return *this; }

 private:
  std::vector<Triangle>& tris_;
  std::vector<ObjectInfo>& objs_;
  Material mat_ = Material::Concrete;
  std::uint32_t obj_ = 0;
  std::uint8_t flags_ = 0;
  std::uint16_t layout_ = 0;
};

// A car standing at `centre` (on the road) facing `along`: a painted body (object `body`), a glass
// cabin and four tyres (their own new object of `kind`). Parked cars and the traffic share it.
void car_mesh(MeshBuilder& mb, std::uint32_t body, ObjectKind kind, const Eigen::Vector2d& centre,
              const Eigen::Vector2f& along, float length);

}  // namespace dub4::sim
