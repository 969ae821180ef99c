#include "tools/sim/mesh_builder.h"

#include <Eigen/Dense>
#include <cmath>

#include "tools/sim/random.h"

namespace dub4::sim {

using Vec2f = Eigen::Vector2f;
using Vec3f = Eigen::Vector3f;

std::uint32_t MeshBuilder::add_object(ObjectKind kind, const Eigen::Vector3d& centre, const Vec3f& colour) {
  objs_.push_back({kind, colour, centre});
  obj_ = std::uint32_t(objs_.size() - 1);
  return obj_;
}

void MeshBuilder::tri(const Vec3f& a, const Vec3f& b, const Vec3f& c, const Vec2f& ta, const Vec2f& tb,
                      const Vec2f& tc) {
  const Vec3f e1 = b - a, e2 = c - a;
  Vec3f n = e1.cross(e2);
  const float len = n.norm();
  if (!(len > 1e-9f)) return;  // degenerate
  n /= len;
  Triangle t;
  t.v = {a, b, c};
  t.normal = n;
  // uv_A maps the triangle's plane onto uv and ignores the normal direction.
  Eigen::Matrix3f E;
  E.col(0) = e1;
  E.col(1) = e2;
  E.col(2) = n;
  Eigen::Matrix<float, 2, 3> UV;
  UV.col(0) = tb - ta;
  UV.col(1) = tc - ta;
  UV.col(2).setZero();
  t.uv_A = UV * E.inverse();
  t.uv0 = ta;
  t.material = mat_;
  t.flags = flags_;
  t.layout = layout_;
  t.object = obj_;
  tris_.push_back(t);
}

void MeshBuilder::quad(const Vec3f& a, const Vec3f& b, const Vec3f& c, const Vec3f& d, const Vec2f& ta,
                       const Vec2f& tb, const Vec2f& tc, const Vec2f& td) {
  tri(a, b, c, ta, tb, tc);
  tri(a, c, d, ta, tc, td);
}

void MeshBuilder::wall(const Vec2f& p0, const Vec2f& p1, float zb, float zt, float u0) {
  const float len = (p1 - p0).norm(), h = zb - zt;
  quad(Vec3f(p0.x(), p0.y(), zb), Vec3f(p1.x(), p1.y(), zb), Vec3f(p1.x(), p1.y(), zt), Vec3f(p0.x(), p0.y(), zt),
       Vec2f(u0, 0), Vec2f(u0 + len, 0), Vec2f(u0 + len, h), Vec2f(u0, h));
}

void MeshBuilder::box(const Vec2f& c, const Vec2f& along, float ha, float hc, float zb, float zt, Material top,
                      std::uint8_t top_flags) {
  const Vec2f across(-along.y(), along.x());
  const Vec2f p[4] = {c - ha * along - hc * across, c + ha * along - hc * across, c + ha * along + hc * across,
                      c - ha * along + hc * across};
  float u = 0;
  for (int i = 0; i < 4; ++i) {
    wall(p[i], p[(i + 1) % 4], zb, zt, u);
    u += (p[(i + 1) % 4] - p[i]).norm();
  }
  const Material saved = mat_;
  const std::uint8_t saved_flags = flags_;
  material(top).flags(std::uint8_t(saved_flags | top_flags));
  auto v3 = [&](const Vec2f& q) { return Vec3f(q.x(), q.y(), zt); };
  quad(v3(p[0]), v3(p[1]), v3(p[2]), v3(p[3]), p[0], p[1], p[2], p[3]);
  material(saved).flags(saved_flags);
}

void MeshBuilder::prism(const Vec2f& c, float r, int sides, float zb, float zt) {
  float u = 0;
  const float edge = 2 * r * std::sin(float(M_PI) / sides);
  for (int i = 0; i < sides; ++i) {
    const float a0 = 2 * float(M_PI) * i / sides, a1 = 2 * float(M_PI) * (i + 1) / sides;
    const Vec2f p0 = c + r * Vec2f(std::cos(a0), std::sin(a0)), p1 = c + r * Vec2f(std::cos(a1), std::sin(a1));
    wall(p0, p1, zb, zt, u);
    u += edge;
    tri(Vec3f(c.x(), c.y(), zt), Vec3f(p0.x(), p0.y(), zt), Vec3f(p1.x(), p1.y(), zt), c, p0, p1);
  }
}

void MeshBuilder::blob(const Vec3f& centre, const Vec3f& radii, std::uint64_t seed) {
  // Icosahedron subdivided once (80 faces), each vertex pushed in or out a little.
  const float t = (1.0f + std::sqrt(5.0f)) / 2.0f;
  std::vector<Vec3f> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                          {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  const int f[20][3] = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                        {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
                        {3, 8, 9},  {4, 9, 5},  {2, 4, 11},  {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (auto& p : v) p.normalize();
  std::vector<std::array<int, 3>> faces;
  auto midpoint = [&](int a, int b) {
    v.push_back((v[a] + v[b]).normalized());
    return int(v.size() - 1);
  };
  for (auto& fc : f) {
    // Midpoints are not shared between faces; the jitter below is keyed by position so seams close.
    const int a = midpoint(fc[0], fc[1]), b = midpoint(fc[1], fc[2]), c = midpoint(fc[2], fc[0]);
    faces.push_back({fc[0], a, c});
    faces.push_back({fc[1], b, a});
    faces.push_back({fc[2], c, b});
    faces.push_back({a, b, c});
  }
  auto place = [&](const Vec3f& unit) {
    const std::uint64_t key = hash_combine(seed, std::uint64_t(std::lround(unit.x() * 1000) + 5000) * 1000003ull +
                                                     std::uint64_t(std::lround(unit.y() * 1000) + 5000) * 1009ull +
                                                     std::uint64_t(std::lround(unit.z() * 1000) + 5000));
    const float k = 0.85f + 0.3f * hash_unit(key);
    return Vec3f(centre + k * unit.cwiseProduct(radii));
  };
  for (auto& fc : faces) {
    const Vec3f a = place(v[fc[0]]), b = place(v[fc[1]]), c = place(v[fc[2]]);
    // Foliage texture in world metres projected on the dominant plane of each face.
    const Vec3f n = (b - a).cross(c - a).cwiseAbs();
    auto uv = [&](const Vec3f& p) {
      if (n.z() >= n.x() && n.z() >= n.y()) return Vec2f(p.x(), p.y());
      if (n.x() >= n.y()) return Vec2f(p.y(), p.z());
      return Vec2f(p.x(), p.z());
    };
    tri(a, b, c, uv(a), uv(b), uv(c));
  }
}

}  // namespace dub4::sim
