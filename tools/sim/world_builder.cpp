#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "tools/sim/mesh_builder.h"
#include "tools/sim/random.h"
#include "tools/sim/world.h"

namespace dub4::sim {

const char* object_kind_name(ObjectKind k) {
  static const char* names[] = {"ground", "building", "tree", "hedge", "lamp-post", "sign-post", "post-box",
                                "bus-shelter", "bollard", "parked-car", "railing", "road-works", "skyline"};
  return names[int(k)];
}

namespace {

using Vec2f = Eigen::Vector2f;
using Vec3f = Eigen::Vector3f;
using Vec2d = Eigen::Vector2d;

constexpr float kKerbH = 0.12f;       // pavement is this far above the road
constexpr float kPavementOuter = 8.5f;

struct Junction {
  double s;
  int side;  // +1 right, -1 left
};

Vec2f f2(const Vec2d& v) { return v.cast<float>(); }
Vec2f world_at(const Route& r, double s, double d) {
  const RoutePoint rp = r.at(s);
  return f2(rp.p + d * rp.right);
}

bool in_junction(const std::vector<Junction>& js, double s, int side, double margin, double L) {
  for (const auto& j : js) {
    double ds = std::fabs(s - j.s);
    ds = std::min(ds, L - ds);
    if (j.side == side && ds < 4.5 + margin) return true;
  }
  return false;
}

// Road, kerbs, pavements and verges as strips along the loop, with gaps where side roads join.
void build_ground(World& w, MeshBuilder& mb, const std::vector<Junction>& js) {
  const Route& r = *w.route;
  const double L = r.length(), step = 2.0;
  const int n = int(std::round(L / step));
  const float hw = float(w.road_half_width);
  mb.object(0).flags(0);
  for (int i = 0; i < n; ++i) {
    const double s0 = i * step, s1 = (i + 1) * step;
    auto P = [&](double s, double d, float z) {
      const Vec2f p = world_at(r, s, d);
      return Vec3f(p.x(), p.y(), z);
    };
    const Vec2f a(float(s0), 0), b(float(s1), 0);
    mb.material(Material::Road);
    mb.quad(P(s0, -hw, 0), P(s1, -hw, 0), P(s1, hw, 0), P(s0, hw, 0), Vec2f(float(s0), -hw), Vec2f(float(s1), -hw),
            Vec2f(float(s1), hw), Vec2f(float(s0), hw));
    for (int side = -1; side <= 1; side += 2) {
      if (in_junction(js, 0.5 * (s0 + s1), side, 0.0, L)) continue;
      const float d0 = side * hw, d1 = side * kPavementOuter;
      mb.material(Material::Kerb);
      mb.quad(P(s0, d0, 0), P(s1, d0, 0), P(s1, d0, -kKerbH), P(s0, d0, -kKerbH), a, b, Vec2f(b.x(), kKerbH),
              Vec2f(a.x(), kKerbH));
      mb.material(Material::Pavement);
      mb.quad(P(s0, d0, -kKerbH), P(s1, d0, -kKerbH), P(s1, d1, -kKerbH), P(s0, d1, -kKerbH),
              f2(r.at(s0).p + d0 * r.at(s0).right), f2(r.at(s1).p + d0 * r.at(s1).right),
              f2(r.at(s1).p + d1 * r.at(s1).right), f2(r.at(s0).p + d1 * r.at(s0).right));
      // Verge out to where this stretch stops being the nearest road (inside bends).
      auto reach = [&](double s) {
        double d = 30;
        while (d > 9 && r.distance_to_centreline(r.at(s).p + side * d * r.at(s).right) < d - 0.5) d -= 1;
        return d;
      };
      const double e0 = reach(s0), e1 = reach(s1);
      mb.material(Material::Grass);
      mb.quad(P(s0, d1, -kKerbH), P(s1, d1, -kKerbH), P(s1, side * e1, -kKerbH), P(s0, side * e0, -kKerbH),
              f2(r.at(s0).p + d1 * r.at(s0).right), f2(r.at(s1).p + d1 * r.at(s1).right),
              f2(r.at(s1).p + side * e1 * r.at(s1).right), f2(r.at(s0).p + side * e0 * r.at(s0).right));
    }
  }
  // Side roads: asphalt leading away, pavements either side.
  for (const auto& j : js) {
    const RoutePoint rp = r.at(j.s);
    const Vec2d out = j.side * rp.right, along = rp.tangent;
    double len = 40;
    while (len > 12 && r.distance_to_centreline(rp.p + out * (len + 10)) < len) len -= 2;
    auto P = [&](double u, double v, float z) {
      const Vec2d p = rp.p + out * u + along * v;
      return Vec3f(float(p.x()), float(p.y()), z);
    };
    mb.material(Material::Road).flags(4);  // side-road markings
    const float u0 = hw, u1 = float(len);
    mb.quad(P(u0, -4.5, 0), P(u1, -4.5, 0), P(u1, 4.5, 0), P(u0, 4.5, 0), Vec2f(0, -4.5f), Vec2f(u1 - u0, -4.5f),
            Vec2f(u1 - u0, 4.5f), Vec2f(0, 4.5f));
    mb.flags(0);
    for (int e = -1; e <= 1; e += 2) {
      mb.material(Material::Kerb);
      mb.quad(P(u0, e * 4.5, 0), P(u1, e * 4.5, 0), P(u1, e * 4.5, -kKerbH), P(u0, e * 4.5, -kKerbH), Vec2f(0, 0),
              Vec2f(u1 - u0, 0), Vec2f(u1 - u0, kKerbH), Vec2f(0, kKerbH));
      mb.material(Material::Pavement);
      mb.quad(P(kPavementOuter, e * 4.5, -kKerbH), P(u1, e * 4.5, -kKerbH), P(u1, e * 7.5, -kKerbH),
              P(kPavementOuter, e * 7.5, -kKerbH), Vec2f(0, 0), Vec2f(u1 - kPavementOuter, 0),
              Vec2f(u1 - kPavementOuter, 3), Vec2f(0, 3));
    }
  }
  // Open ground under everything, out to the horizon.
  const Vec2d lo = r.bbox_min() - Vec2d(3000, 3000), hi = r.bbox_max() + Vec2d(3000, 3000);
  const std::uint32_t id = mb.add_object(ObjectKind::Ground, Eigen::Vector3d(0, 0, 0));
  mb.material(Material::Earth).object(id);
  const std::size_t first = w.triangles.size();
  const float z = 0.03f;
  mb.quad(Vec3f(float(lo.x()), float(lo.y()), z), Vec3f(float(hi.x()), float(lo.y()), z),
          Vec3f(float(hi.x()), float(hi.y()), z), Vec3f(float(lo.x()), float(hi.y()), z), f2(lo),
          Vec2f(float(hi.x()), float(lo.y())), f2(hi), Vec2f(float(lo.x()), float(hi.y())));
  for (std::size_t t = first; t < w.triangles.size(); ++t) w.always.push_back(std::uint32_t(t));
}

Vec3f random_paint(Rng& rng) {
  static const Vec3f palette[] = {{0.55f, 0.05f, 0.05f}, {0.05f, 0.10f, 0.35f}, {0.70f, 0.70f, 0.68f},
                                  {0.04f, 0.04f, 0.05f}, {0.30f, 0.30f, 0.32f}, {0.08f, 0.25f, 0.10f},
                                  {0.60f, 0.45f, 0.10f}, {0.45f, 0.42f, 0.40f}};
  return palette[rng.integer(0, 7)] * float(rng.uniform(0.85, 1.1));
}

FacadeLayout random_layout(Rng& rng, bool terrace) {
  FacadeLayout f;
  const double k = rng.uniform();
  f.wall = terrace ? TextureKind::Brick
                   : (k < 0.45 ? TextureKind::Brick : k < 0.8 ? TextureKind::Render : TextureKind::Stone);
  f.curtain_glass = !terrace && rng.chance(0.1);
  f.ground_floor = terrace ? 2 : (rng.chance(0.45) ? 1 : 0);
  f.floor_h = float(rng.uniform(2.9, 3.6));
  f.window_w = float(rng.uniform(0.9, 1.6));
  f.window_h = float(rng.uniform(1.2, 1.8));
  f.spacing = float(f.window_w + rng.uniform(0.8, 1.8));
  f.sill = float(rng.uniform(0.7, 1.0));
  f.door_colour = terrace ? Vec3f(0.05f, 0.06f, 0.25f) : random_paint(rng);  // terraces share one door
  f.sign_colour = random_paint(rng);
  f.sign_seed = std::uint32_t(rng.next());
  return f;
}

// Is the footprint clear of the road, and of the other roads of the loop?
bool footprint_clear(const Route& r, const Vec2f& c, const Vec2f& along, float ha, float hc, double min_d) {
  const Vec2f across(-along.y(), along.x());
  for (int i = -1; i <= 1; ++i)
    for (int j = -1; j <= 1; ++j) {
      const Vec2f p = c + float(i) * ha * along + float(j) * hc * across;
      if (r.distance_to_centreline(p.cast<double>()) < min_d) return false;
    }
  return true;
}

void add_building(World& w, MeshBuilder& mb, Rng& rng, double s, double width, int side, bool terrace) {
  const Route& r = *w.route;
  const RoutePoint rp = r.at(s);
  const double setback = terrace ? 1.0 : rng.uniform(0.0, 2.5);
  const double depth = rng.uniform(9, 14), d_front = kPavementOuter + setback;
  const Vec2d c = rp.p + side * (d_front + depth / 2) * rp.right;
  const Vec2f along = f2(rp.tangent);
  if (!footprint_clear(r, f2(c), along, float(width / 2), float(depth / 2), kPavementOuter - 0.2)) return;
  const int floors = terrace ? 2 : rng.integer(2, 6);
  w.layouts.push_back(random_layout(rng, terrace));
  const FacadeLayout& lay = w.layouts.back();
  const float height = float(floors * lay.floor_h + rng.uniform(0.3, 1.0));
  mb.add_object(ObjectKind::Building, Eigen::Vector3d(c.x(), c.y(), -height / 2));
  mb.material(Material::Facade).layout(std::uint16_t(w.layouts.size() - 1)).flags(0);
  mb.box(f2(c), along, float(width / 2), float(depth / 2), -kKerbH, -height, Material::Roof, kRoof);
  mb.layout(0);
  if (terrace) {  // iron railings in front: many identical thin bars, as real terraces have
    const std::uint32_t id = mb.add_object(ObjectKind::Railing, Eigen::Vector3d(c.x(), c.y(), -0.6));
    mb.material(Material::Paint).object(id);
    w.objects[id].colour = Vec3f(0.03f, 0.03f, 0.035f);
    const Vec2d front = rp.p + side * (d_front - 0.6) * rp.right;
    for (double u = -width / 2 + 0.1; u < width / 2; u += 0.14)
      mb.prism(f2(front + u * rp.tangent), 0.012f, 4, -kKerbH, -1.1f);
    mb.box(f2(front), along, float(width / 2), 0.025f, -1.05f, -1.12f, Material::Paint);
  }
}

void add_tree(MeshBuilder& mb, Rng& rng, const Vec2d& p) {
  const float trunk_h = float(rng.uniform(2.5, 4.5)), crown = float(rng.uniform(1.8, 3.2));
  const std::uint32_t id = mb.add_object(ObjectKind::Tree, Eigen::Vector3d(p.x(), p.y(), -trunk_h));
  mb.material(Material::Bark).object(id).flags(0);
  mb.prism(f2(p), float(rng.uniform(0.12, 0.25)), 7, -kKerbH, -trunk_h - crown * 0.8f);
  mb.material(Material::Foliage).flags(kFoliage);
  mb.blob(Vec3f(float(p.x()), float(p.y()), -trunk_h - crown * 0.7f),
          Vec3f(crown, crown, crown * float(rng.uniform(0.8, 1.2))), rng.next());
  mb.flags(0);
}

void add_lamp_post(World& w, MeshBuilder& mb, const Route& r, double s, int side, Rng& rng) {
  const RoutePoint rp = r.at(s);
  const Vec2d base = rp.p + side * 6.2 * rp.right;
  const std::uint32_t id = mb.add_object(ObjectKind::LampPost, Eigen::Vector3d(base.x(), base.y(), -3.5),
                                         Vec3f(0.10f, 0.12f, 0.11f));
  mb.material(Material::Paint).object(id);
  mb.prism(f2(base), 0.08f, 6, -kKerbH, -7.0f);
  const Vec2d head = rp.p + side * 5.0 * rp.right;
  mb.box(f2(0.5 * (base + head)), f2(side * rp.right), 0.6f, 0.04f, -6.9f, -7.0f, Material::Paint);
  mb.material(Material::LampHead);
  mb.box(f2(head), f2(rp.tangent), 0.3f, 0.15f, -6.75f, -6.95f, Material::Paint);
  w.lamps.push_back({Vec3f(float(head.x()), float(head.y()), -6.7f), rng.chance(0.6)});
}

void add_street_furniture(World& w, MeshBuilder& mb, Rng& rng, double s, int side) {
  const Route& r = *w.route;
  const RoutePoint rp = r.at(s);
  const Vec2f along = f2(rp.tangent), across = f2(side * rp.right);
  const double k = rng.uniform();
  if (k < 0.3) {  // sign post with a bold sign
    const Vec2d p = rp.p + side * 6.0 * rp.right;
    const std::uint32_t id = mb.add_object(ObjectKind::SignPost, Eigen::Vector3d(p.x(), p.y(), -2.2),
                                           Vec3f(0.35f, 0.35f, 0.36f));
    mb.material(Material::Paint).object(id);
    mb.prism(f2(p), 0.04f, 6, -kKerbH, -2.6f);
    mb.material(Material::SignFace);
    w.objects[id].colour = rng.chance(0.5) ? Vec3f(0.05f, 0.12f, 0.55f) : Vec3f(0.6f, 0.06f, 0.05f);
    mb.box(f2(p) - 0.06f * across, across, 0.02f, 0.35f, -1.9f, -2.6f, Material::Paint);
  } else if (k < 0.5) {  // post box
    const Vec2d p = rp.p + side * 7.3 * rp.right;
    const std::uint32_t id = mb.add_object(ObjectKind::PostBox, Eigen::Vector3d(p.x(), p.y(), -0.8),
                                           Vec3f(0.55f, 0.04f, 0.03f));
    mb.material(Material::Paint).object(id);
    mb.prism(f2(p), 0.28f, 10, -kKerbH, -1.5f);
  } else if (k < 0.7) {  // bus shelter: frame, back glass, advert, roof
    const Vec2d p = rp.p + side * 7.4 * rp.right;
    const std::uint32_t id = mb.add_object(ObjectKind::BusShelter, Eigen::Vector3d(p.x(), p.y(), -1.2),
                                           Vec3f(0.25f, 0.26f, 0.28f));
    mb.material(Material::Paint).object(id);
    for (int i = -1; i <= 1; i += 2)
      for (int j = -1; j <= 1; j += 2) mb.prism(f2(p) + i * 1.9f * along + j * 0.65f * across, 0.04f, 4, -kKerbH, -2.4f);
    mb.box(f2(p), along, 2.0f, 0.75f, -2.4f, -2.5f, Material::Paint);
    mb.material(Material::Glass);
    mb.box(f2(p) + 0.65f * across, along, 1.9f, 0.01f, -0.3f, -2.3f, Material::Glass);
    mb.material(Material::SignFace);
    w.objects[id].colour = random_paint(rng);
    mb.box(f2(p) + 1.8f * along, across, 0.02f, 0.6f, -0.3f, -2.2f, Material::SignFace);
  } else {  // a row of bollards
    const int n = rng.integer(3, 6);
    for (int i = 0; i < n; ++i) {
      const Vec2d p = rp.p + side * 5.8 * rp.right + (i - n / 2.0) * 1.5 * rp.tangent;
      const std::uint32_t id =
          mb.add_object(ObjectKind::Bollard, Eigen::Vector3d(p.x(), p.y(), -0.5), Vec3f(0.06f, 0.06f, 0.06f));
      mb.material(Material::Paint).object(id);
      mb.prism(f2(p), 0.07f, 8, -kKerbH, -0.95f);
    }
  }
}

void add_parked_car(World& w, MeshBuilder& mb, Rng& rng, double s, int side) {
  const Route& r = *w.route;
  const RoutePoint rp = r.at(s);
  const Vec2d c = rp.p + side * 4.5 * rp.right;
  const Vec2f along = f2(rp.tangent);
  const std::uint32_t id = mb.add_object(ObjectKind::ParkedCar, Eigen::Vector3d(c.x(), c.y(), -0.8), random_paint(rng));
  mb.material(Material::Paint).object(id);
  const float len = float(rng.uniform(3.8, 4.8));
  mb.box(f2(c), along, len / 2, 0.88f, -0.3f, -1.0f, Material::Paint);
  mb.material(Material::Glass);
  mb.box(f2(c) - 0.1f * along, along, len * 0.28f, 0.78f, -1.0f, -1.45f, Material::Paint);
  const std::uint32_t tyres = mb.add_object(ObjectKind::ParkedCar, Eigen::Vector3d(c.x(), c.y(), -0.3),
                                            Vec3f(0.03f, 0.03f, 0.03f));
  mb.material(Material::Paint).object(tyres);
  const Vec2f across(-along.y(), along.x());
  for (int i = -1; i <= 1; i += 2)
    for (int j = -1; j <= 1; j += 2)
      mb.box(f2(c) + i * len * 0.33f * along + j * 0.8f * across, along, 0.32f, 0.1f, 0.0f, -0.62f, Material::Paint);
}

void add_road_works(World& w, MeshBuilder& mb, double s0, int side) {
  const Route& r = *w.route;
  for (double s = s0; s < s0 + 18; s += 2.0) {
    const RoutePoint rp = r.at(s);
    const Vec2d p = rp.p + side * 3.9 * rp.right;
    const std::uint32_t id = mb.add_object(ObjectKind::RoadWorks, Eigen::Vector3d(p.x(), p.y(), -0.5));
    mb.material(Material::Barrier).object(id);
    mb.box(f2(p), f2(rp.tangent), 0.95f, 0.05f, -0.2f, -1.0f, Material::Barrier);
    mb.material(Material::Paint);
    w.objects[id].colour = Vec3f(0.6f, 0.25f, 0.02f);
    mb.prism(f2(p + 0.95 * rp.tangent), 0.06f, 4, 0.0f, -1.0f);
  }
}

void add_skyline(World& w, MeshBuilder& mb, Rng& rng) {
  const Route& r = *w.route;
  const Vec2d mid = 0.5 * (r.bbox_min() + r.bbox_max());
  const double radius = 0.5 * (r.bbox_max() - r.bbox_min()).norm();
  const std::size_t first = w.triangles.size();
  for (int i = 0; i < 90; ++i) {
    const double a = 2 * M_PI * i / 90 + rng.uniform(-0.02, 0.02), dist = radius + rng.uniform(350, 1200);
    const Vec2d p = mid + dist * Vec2d(std::cos(a), std::sin(a));
    const float h = float(rng.uniform(12, 70)), wdt = float(rng.uniform(15, 60));
    const std::uint32_t id = mb.add_object(ObjectKind::Skyline, Eigen::Vector3d(p.x(), p.y(), -h / 2),
                                           Vec3f(0.3f, 0.3f, 0.32f) * float(rng.uniform(0.6, 1.2)));
    mb.material(Material::Skyline).object(id);
    const Vec2f along(float(-std::sin(a)), float(std::cos(a)));
    mb.box(f2(p), along, wdt / 2, wdt / 2, 0.0f, -h, Material::Skyline);
  }
  for (std::size_t t = first; t < w.triangles.size(); ++t) w.always.push_back(std::uint32_t(t));
}

// Groups the cullable triangles into 32 m cells with bounding boxes.
void build_chunks(World& w) {
  std::vector<bool> is_always(w.triangles.size(), false);
  for (auto t : w.always) is_always[t] = true;
  const Vec2d lo = w.route->bbox_min() - Vec2d(100, 100);
  const double cell = 32;
  std::vector<std::pair<std::int64_t, std::uint32_t>> keyed;
  for (std::uint32_t t = 0; t < w.triangles.size(); ++t) {
    if (is_always[t]) continue;
    const Vec3f c = (w.triangles[t].v[0] + w.triangles[t].v[1] + w.triangles[t].v[2]) / 3.0f;
    const std::int64_t gx = std::int64_t((c.x() - lo.x()) / cell), gy = std::int64_t((c.y() - lo.y()) / cell);
    keyed.push_back({gx * 100000 + gy, t});
  }
  std::stable_sort(keyed.begin(), keyed.end(), [](auto& a, auto& b) { return a.first < b.first; });
  for (std::size_t i = 0; i < keyed.size();) {
    Chunk ch;
    ch.lo = Vec3f::Constant(1e30f);
    ch.hi = Vec3f::Constant(-1e30f);
    std::size_t j = i;
    for (; j < keyed.size() && keyed[j].first == keyed[i].first; ++j) {
      const Triangle& tr = w.triangles[keyed[j].second];
      for (auto& v : tr.v) {
        ch.lo = ch.lo.cwiseMin(v);
        ch.hi = ch.hi.cwiseMax(v);
      }
      ch.triangles.push_back(keyed[j].second);
    }
    w.chunks.push_back(std::move(ch));
    i = j;
  }
}

}  // namespace

World build_world(const WorldParams& params) {
  World w;
  w.params = params;
  w.route = std::make_unique<Route>(params.loop_length, params.world);
  static const std::shared_ptr<const TextureSet> textures = std::make_shared<TextureSet>();
  w.textures = textures;
  const Route& r = *w.route;
  const double L = r.length();
  MeshBuilder mb(w);
  w.objects.push_back({ObjectKind::Ground, Vec3f(0.1f, 0.1f, 0.1f), Eigen::Vector3d::Zero()});
  w.layouts.push_back(FacadeLayout{});

  Rng rng(hash_combine(params.world, 0x544F574Eull));
  // A day's changes draw from their own stream so the town itself stays the same.
  Rng day(hash_combine(params.changes, 0x444159ull));
  std::vector<Junction> junctions;
  for (double s = rng.uniform(60, 120); s < L - 60; s += rng.uniform(130, 260))
    if (std::fabs(r.at(s).curvature) < 0.01) junctions.push_back({s, rng.chance(0.5) ? 1 : -1});
  build_ground(w, mb, junctions);

  for (int side = -1; side <= 1; side += 2) {
    for (double s = 0; s < L - 4;) {
      const double kind = rng.uniform();
      double width = rng.uniform(6, 20);
      if (in_junction(junctions, s + width / 2, side, width / 2 + 2, L)) {
        s += 3;
        continue;
      }
      const bool changed = params.changes != 0 && day.chance(0.04);
      if (kind < 0.62) {
        const bool terrace = rng.chance(0.25);
        if (terrace) width = 5.0 * rng.integer(2, 4);
        Rng brng(rng.next());
        if (!changed) add_building(w, mb, brng, s + width / 2, width, side, terrace);  // gone today
      } else if (kind < 0.82) {  // garden: hedge and a tree, or a new building today
        const RoutePoint rp = r.at(s + width / 2);
        Rng brng(rng.next());
        if (changed) {
          add_building(w, mb, brng, s + width / 2, width, side, false);
        } else {
          const Vec2d hp = rp.p + side * (kPavementOuter + 0.5) * rp.right;
          const std::uint32_t id = mb.add_object(ObjectKind::Hedge, Eigen::Vector3d(hp.x(), hp.y(), -0.7));
          mb.material(Material::Hedge).object(id).flags(0);
          mb.box(f2(hp), f2(rp.tangent), float(width / 2 - 0.3), 0.45f, -kKerbH, -1.3f, Material::Hedge);
          add_tree(mb, brng, rp.p + side * (kPavementOuter + 4) * rp.right);
        }
      } else {  // park with trees
        Rng brng(rng.next());
        for (double u = 2; u < width - 1; u += brng.uniform(4, 7)) {
          const double d = kPavementOuter + brng.uniform(2, 9);
          const RoutePoint rp = r.at(s + u);
          if (r.distance_to_centreline(rp.p + side * d * rp.right) > d - 1) add_tree(mb, brng, rp.p + side * d * rp.right);
        }
      }
      s += width + (rng.chance(0.3) ? rng.uniform(1, 4) : 0.2);
    }
  }
  // Street trees, lamps and furniture on the pavements.
  for (double s = 10; s < L - 5; s += rng.uniform(18, 35)) {
    const int side = rng.chance(0.5) ? 1 : -1;
    if (in_junction(junctions, s, side, 3, L)) continue;
    if (std::fabs(r.at(s).curvature) < 0.03) add_tree(mb, rng, r.at(s).p + side * 7.6 * r.at(s).right);
  }
  for (int k = 0; double(k) * 27.0 < L - 5; ++k) {
    const int side = (k % 2) ? 1 : -1;
    if (!in_junction(junctions, k * 27.0, side, 1, L)) add_lamp_post(w, mb, r, k * 27.0, side, rng);
  }
  for (double s = 15; s < L - 5; s += rng.uniform(25, 60)) {
    const int side = rng.chance(0.5) ? 1 : -1;
    if (!in_junction(junctions, s, side, 4, L)) add_street_furniture(w, mb, rng, s + 3, side);
  }
  // Parked cars: where they stand is the day's business.
  Rng cars(params.changes == 0 ? hash_combine(params.world, 0x434152ull) : day.next());
  for (int side = -1; side <= 1; side += 2)
    for (double s = 5; s < L - 6; s += 6.0)
      if (cars.chance(0.3) && std::fabs(r.at(s).curvature) < 0.02 && !in_junction(junctions, s, side, 8, L))
        add_parked_car(w, mb, cars, s, side);
  if (params.changes != 0)
    for (int i = 0; i < std::max(1, int(L / 500)); ++i) add_road_works(w, mb, day.uniform(0, L - 20), day.chance(0.5) ? 1 : -1);
  add_skyline(w, mb, rng);
  build_chunks(w);
  return w;
}

}  // namespace dub4::sim
