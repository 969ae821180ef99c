#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "tools/sim/footprint.h"
#include "tools/sim/mesh_builder.h"
#include "tools/sim/random.h"
#include "tools/sim/world.h"

namespace dub4::sim {

const char* object_kind_name(ObjectKind k) {
  static const char* names[] = {"ground",  "building", "tree",       "hedge",      "lamp-post",
                                "sign-post", "post-box", "bus-shelter", "bollard",   "parked-car",
                                "railing", "road-works", "skyline",    "moving-car", "pedestrian"};
  return names[int(k)];
}

namespace {

using Vec2f = Eigen::Vector2f;
using Vec3f = Eigen::Vector3f;
using Vec2d = Eigen::Vector2d;

constexpr float kKerbH = 0.12f;       // pavement is this far above the road
constexpr float kPavementOuter = float(kPavementOuterM);

// A side road joining the loop (layout loop): asphalt stub, no junction of the network.
struct SideRoad {
  double s;
  int side;  // +1 right, -1 left
};

Vec2f f2(const Vec2d& v) { return v.cast<float>(); }
Vec2f world_at(const Route& r, double s, double d) {
  const RoutePoint rp = r.at(s);
  return f2(rp.p + d * rp.right);
}
Vec2d right_of(const Vec2d& d) { return Vec2d(-d.y(), d.x()); }

bool in_junction(const std::vector<SideRoad>& js, double s, int side, double margin, double L) {
  for (const auto& j : js) {
    double ds = std::fabs(s - j.s);
    ds = std::min(ds, L - ds);
    if (j.side == side && ds < 4.5 + margin) return true;
  }
  return false;
}

// Oriented rectangles already standing on the grid's lots: nothing placed later may overlap them
// (streets meet at corners, so the lots of two streets do).
class Footprints {
 public:
  bool clear(const Footprint& b, double margin) const {
    for (const Footprint& a : boxes_)
      if (footprints_overlap(a, b, margin)) return false;
    return true;
  }
  void add(const Footprint& b) { boxes_.push_back(b); }

 private:
  std::vector<Footprint> boxes_;
};

// One street being furnished: its centreline, where it may not build (side-road stubs of the loop,
// the junctions at a grid street's ends) and, on a grid, what already stands on the lots.
struct StreetCtx {
  StreetCtx(const Route& route, const RoadNetwork& network) : r(route), net(network) {}
  const Route& r;
  const RoadNetwork& net;
  int street = 0;
  std::vector<SideRoad> stubs;
  double L = 0;
  bool closed = true;
  double clear[2][2] = {{0, 0}, {0, 0}};  // [end][side: 0 left, 1 right]: kerb, pavement and lots start
  double cut[2] = {0, 0};                 // [end]: the street's own road surface starts
  Footprints* lots = nullptr;             // grid only
};

// No kerb, pavement, lot or furniture here: a side road (loop) or a junction (grid street's ends).
bool blocked(const StreetCtx& c, double s, int side, double margin) {
  if (in_junction(c.stubs, s, side, margin, c.L)) return true;
  if (c.closed) return false;
  const int k = side > 0 ? 1 : 0;
  return s < c.clear[0][k] + margin || s > c.L - c.clear[1][k] - margin;
}
// No parked car or road works here: as blocked, and off the junction's surface.
bool blocked_road(const StreetCtx& c, double s, int side, double margin) {
  if (in_junction(c.stubs, s, side, margin, c.L)) return true;
  if (c.closed) return false;
  return s < c.cut[0] + margin || s > c.L - c.cut[1] - margin;
}
// On a grid, is this rectangle clear of the other lots (and then taken)?
bool take_lot(const StreetCtx& c, const Vec2f& centre, const Vec2f& along, float ha, float hc) {
  if (!c.lots) return true;
  Footprint b;
  b.c = centre.cast<double>();
  b.along = along.cast<double>().normalized();
  b.half_along = ha;
  b.half_across = hc;
  if (!c.lots->clear(b, 0.3)) return false;
  c.lots->add(b);
  return true;
}

Vec3f P_at(const Route& r, double s, double d, float z) {
  const Vec2f p = world_at(r, s, d);
  return Vec3f(p.x(), p.y(), z);
}

// The road between s0 and s1.
void road_segment(const World& w, MeshBuilder& mb, const Route& r, double s0, double s1) {
  const float hw = float(w.road_half_width);
  auto P = [&](double s, double d, float z) { return P_at(r, s, d, z); };
  mb.material(Material::Road);
  mb.quad(P(s0, -hw, 0), P(s1, -hw, 0), P(s1, hw, 0), P(s0, hw, 0), Vec2f(float(s0), -hw), Vec2f(float(s1), -hw),
          Vec2f(float(s1), hw), Vec2f(float(s0), hw));
}

// Kerb, pavement and verge on one side between s0 and s1.
void side_segment(const World& w, MeshBuilder& mb, const StreetCtx& sc, double s0, double s1, int side) {
  const Route& r = sc.r;
  const float hw = float(w.road_half_width);
  auto P = [&](double s, double d, float z) { return P_at(r, s, d, z); };
  const Vec2f a(float(s0), 0), b(float(s1), 0);
  const float d0 = side * hw, d1 = side * kPavementOuter;
  mb.material(Material::Kerb);
  mb.quad(P(s0, d0, 0), P(s1, d0, 0), P(s1, d0, -kKerbH), P(s0, d0, -kKerbH), a, b, Vec2f(b.x(), kKerbH),
          Vec2f(a.x(), kKerbH));
  mb.material(Material::Pavement);
  mb.quad(P(s0, d0, -kKerbH), P(s1, d0, -kKerbH), P(s1, d1, -kKerbH), P(s0, d1, -kKerbH),
          f2(r.at(s0).p + d0 * r.at(s0).right), f2(r.at(s1).p + d0 * r.at(s1).right),
          f2(r.at(s1).p + d1 * r.at(s1).right), f2(r.at(s0).p + d1 * r.at(s0).right));
  // Verge out to where this stretch stops being the nearest road (inside bends, near other streets).
  auto reach = [&](double s) {
    double d = 30;
    if (sc.closed) {  // the loop, as it always was
      while (d > 9 && sc.net.distance_to_road(r.at(s).p + side * d * r.at(s).right) < d - 0.5) d -= 1;
      return d;
    }
    // A grid street: to within 0.25 m of where the next street's verge begins, so two streets'
    // verges meet without a gap of open ground between them.
    while (d > 9 && sc.net.distance_to_road(r.at(s).p + side * d * r.at(s).right) < d - 0.05) d -= 0.25;
    return d;
  };
  const double e0 = reach(s0), e1 = reach(s1);
  mb.material(Material::Grass);
  mb.quad(P(s0, d1, -kKerbH), P(s1, d1, -kKerbH), P(s1, side * e1, -kKerbH), P(s0, side * e0, -kKerbH),
          f2(r.at(s0).p + d1 * r.at(s0).right), f2(r.at(s1).p + d1 * r.at(s1).right),
          f2(r.at(s1).p + side * e1 * r.at(s1).right), f2(r.at(s0).p + side * e0 * r.at(s0).right));
}

// Open ground under everything, out to the horizon.
void open_ground(World& w, MeshBuilder& mb) {
  const Vec2d lo = w.network->bbox_min() - Vec2d(3000, 3000), hi = w.network->bbox_max() + Vec2d(3000, 3000);
  const std::uint32_t id = mb.add_object(ObjectKind::Ground, Eigen::Vector3d(0, 0, 0));
  mb.material(Material::Earth).object(id);
  const std::size_t first = w.triangles.size();
  const float z = 0.03f;
  mb.quad(Vec3f(float(lo.x()), float(lo.y()), z), Vec3f(float(hi.x()), float(lo.y()), z),
          Vec3f(float(hi.x()), float(hi.y()), z), Vec3f(float(lo.x()), float(hi.y()), z), f2(lo),
          Vec2f(float(hi.x()), float(lo.y())), f2(hi), Vec2f(float(lo.x()), float(hi.y())));
  for (std::size_t t = first; t < w.triangles.size(); ++t) w.always.push_back(std::uint32_t(t));
}

// Road, kerbs, pavements and verges as strips along the loop, with gaps where side roads join.
void build_loop_ground(World& w, MeshBuilder& mb, const StreetCtx& sc) {
  const Route& r = sc.r;
  const std::vector<SideRoad>& js = sc.stubs;
  const double L = r.length(), step = 2.0;
  const int n = int(std::round(L / step));
  const float hw = float(w.road_half_width);
  mb.object(0).flags(0);
  for (int i = 0; i < n; ++i) {
    const double s0 = i * step, s1 = (i + 1) * step;
    road_segment(w, mb, r, s0, s1);
    for (int side = -1; side <= 1; side += 2) {
      if (in_junction(js, 0.5 * (s0 + s1), side, 0.0, L)) continue;
      side_segment(w, mb, sc, s0, s1, side);
    }
  }
  // Side roads: asphalt leading away, pavements either side.
  for (const auto& j : js) {
    const RoutePoint rp = r.at(j.s);
    const Vec2d out = j.side * rp.right, along = rp.tangent;
    double len = 40;
    while (len > 12 && sc.net.distance_to_road(rp.p + out * (len + 10)) < len) len -= 2;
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
  open_ground(w, mb);
}

// A grid street's road between its cuts, and its kerbs, pavements and verges between its side
// clearances, in pieces of about 2 m.
void build_street_ground(World& w, MeshBuilder& mb, const StreetCtx& sc) {
  mb.object(0).flags(0);
  auto pieces = [](double a, double b, auto&& emit) {
    if (!(b > a + 0.05)) return;
    const int n = std::max(1, int(std::ceil((b - a) / 2.0)));
    for (int i = 0; i < n; ++i) emit(a + (b - a) * i / n, a + (b - a) * (i + 1) / n);
  };
  pieces(sc.cut[0], sc.L - sc.cut[1], [&](double s0, double s1) { road_segment(w, mb, sc.r, s0, s1); });
  for (int side = -1; side <= 1; side += 2) {
    const int k = side > 0 ? 1 : 0;
    pieces(sc.clear[0][k], sc.L - sc.clear[1][k], [&](double s0, double s1) { side_segment(w, mb, sc, s0, s1, side); });
  }
}

// A junction of the grid: its road surface (the polygon between the arms' cuts and the kerb corners,
// plain asphalt), the kerb fillets with their pavement and a grass corner, and give-way dashes across
// the incoming lane of the arms that give way.
void build_junction_ground(World& w, MeshBuilder& mb, const dub4::sim::Junction& j) {
  const double hw = w.road_half_width, rc = kKerbRadius, rp = rc - (kPavementOuterM - hw);
  const std::size_t n = j.arms.size();
  auto V = [](const Vec2d& p, float z) { return Vec3f(float(p.x()), float(p.y()), z); };
  std::vector<Vec2d> poly;
  for (std::size_t i = 0; i < n; ++i) {
    const JunctionArm& a = j.arms[i];
    const JunctionArm& b = j.arms[(i + 1) % n];
    const JunctionCorner& c = j.corners[i];
    const Vec2d ra = right_of(a.dir), rb = right_of(b.dir);
    poly.push_back(j.p + a.cut * a.dir - hw * ra);
    poly.push_back(j.p + a.cut * a.dir + hw * ra);
    if (c.straight) {
      poly.push_back(j.p + hw * ra);
      continue;
    }
    const Vec2d ta = j.p + c.tangent * a.dir + hw * ra, tb = j.p + c.tangent * b.dir - hw * rb;
    const double a0 = std::atan2(ta.y() - c.centre.y(), ta.x() - c.centre.x());
    const double a1 = std::atan2(tb.y() - c.centre.y(), tb.x() - c.centre.x());
    const double sweep = std::remainder(a1 - a0, 2 * M_PI);
    const int m = 10;
    std::vector<Vec2d> dirs;
    for (int k = 0; k <= m; ++k) {
      const double t = a0 + sweep * k / m;
      dirs.push_back(Vec2d(std::cos(t), std::sin(t)));
    }
    if (c.tangent < a.cut - 1e-6) poly.push_back(ta);
    for (int k = 1; k < m; ++k) poly.push_back(c.centre + rc * dirs[std::size_t(k)]);
    if (c.tangent < b.cut - 1e-6) poly.push_back(tb);
    // The kerb's face, the pavement round the corner and the grass inside it.
    double u = 0;
    for (int k = 0; k < m; ++k) {
      const Vec2d p0 = c.centre + rc * dirs[std::size_t(k)], p1 = c.centre + rc * dirs[std::size_t(k) + 1];
      const Vec2d q0 = c.centre + rp * dirs[std::size_t(k)], q1 = c.centre + rp * dirs[std::size_t(k) + 1];
      const float du = float((p1 - p0).norm());
      mb.material(Material::Kerb);
      mb.quad(V(p0, 0), V(p1, 0), V(p1, -kKerbH), V(p0, -kKerbH), Vec2f(float(u), 0), Vec2f(float(u) + du, 0),
              Vec2f(float(u) + du, kKerbH), Vec2f(float(u), kKerbH));
      u += du;
      mb.material(Material::Pavement);
      mb.quad(V(p0, -kKerbH), V(p1, -kKerbH), V(q1, -kKerbH), V(q0, -kKerbH), f2(p0), f2(p1), f2(q1), f2(q0));
      mb.material(Material::Grass);
      mb.tri(V(c.centre, -kKerbH), V(q0, -kKerbH), V(q1, -kKerbH), f2(c.centre), f2(q0), f2(q1));
    }
  }
  mb.material(Material::Road).flags(8);
  for (std::size_t k = 0; k < poly.size(); ++k) {
    const Vec2d& p0 = poly[k];
    const Vec2d& p1 = poly[(k + 1) % poly.size()];
    mb.tri(V(j.p, 0), V(p0, 0), V(p1, 0), f2(j.p), f2(p0), f2(p1));
  }
  mb.flags(16);
  for (const JunctionArm& a : j.arms) {
    if (!a.give_way) continue;
    const Vec2d ra = right_of(a.dir);  // the lane coming in (traffic keeps left)
    for (double v = 0.25; v + 0.6 <= 3.4; v += 0.9) {
      const Vec2d p0 = j.p + (a.cut + 0.3) * a.dir + v * ra, p1 = j.p + (a.cut + 0.6) * a.dir + v * ra;
      const Vec2d p2 = p1 + 0.6 * ra, p3 = p0 + 0.6 * ra;
      mb.quad(V(p0, -0.005f), V(p1, -0.005f), V(p2, -0.005f), V(p3, -0.005f), f2(p0), f2(p1), f2(p2), f2(p3));
    }
  }
  mb.flags(0);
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

// Is the footprint clear of the road, and of the other roads of the loop or network?
bool footprint_clear(const RoadNetwork& r, const Vec2f& c, const Vec2f& along, float ha, float hc, double min_d) {
  const Vec2f across(-along.y(), along.x());
  for (int i = -1; i <= 1; ++i)
    for (int j = -1; j <= 1; ++j) {
      const Vec2f p = c + float(i) * ha * along + float(j) * hc * across;
      if (r.distance_to_road(p.cast<double>()) < min_d) return false;
    }
  return true;
}

void add_building(World& w, MeshBuilder& mb, const StreetCtx& sc, Rng& rng, double s, double width, int side,
                  bool terrace) {
  const Route& r = sc.r;
  const RoutePoint rp = r.at(s);
  const double setback = terrace ? 1.0 : rng.uniform(0.0, 2.5);
  const double depth = rng.uniform(9, 14), d_front = kPavementOuter + setback;
  const Vec2d c = rp.p + side * (d_front + depth / 2) * rp.right;
  const Vec2f along = f2(rp.tangent);
  if (!footprint_clear(sc.net, f2(c), along, float(width / 2), float(depth / 2), kPavementOuter - 0.2)) return;
  if (!take_lot(sc, f2(c), along, float(width / 2), float(depth / 2))) return;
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

void add_street_furniture(World& w, MeshBuilder& mb, const StreetCtx& sc, Rng& rng, double s, int side) {
  const Route& r = sc.r;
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
    w.pavement_obstacles.push_back({sc.street, side, s - 2.4, s + 2.4});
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

void add_parked_car(MeshBuilder& mb, const StreetCtx& sc, Rng& rng, double s, int side) {
  const RoutePoint rp = sc.r.at(s);
  const Vec2d c = rp.p + side * 4.5 * rp.right;
  const Vec2f along = f2(rp.tangent);
  const std::uint32_t id = mb.add_object(ObjectKind::ParkedCar, Eigen::Vector3d(c.x(), c.y(), -0.8), random_paint(rng));
  const float len = float(rng.uniform(3.8, 4.8));
  car_mesh(mb, id, ObjectKind::ParkedCar, c, along, len);
}

}  // namespace

void car_mesh(MeshBuilder& mb, std::uint32_t body, ObjectKind kind, const Vec2d& c, const Vec2f& along, float len) {
  mb.material(Material::Paint).object(body);
  mb.box(f2(c), along, len / 2, 0.88f, -0.3f, -1.0f, Material::Paint);
  mb.material(Material::Glass);
  mb.box(f2(c) - 0.1f * along, along, len * 0.28f, 0.78f, -1.0f, -1.45f, Material::Paint);
  const std::uint32_t tyres = mb.add_object(kind, Eigen::Vector3d(c.x(), c.y(), -0.3), Vec3f(0.03f, 0.03f, 0.03f));
  mb.material(Material::Paint).object(tyres);
  const Vec2f across(-along.y(), along.x());
  for (int i = -1; i <= 1; i += 2)
    for (int j = -1; j <= 1; j += 2)
      mb.box(f2(c) + i * len * 0.33f * along + j * 0.8f * across, along, 0.32f, 0.1f, 0.0f, -0.62f, Material::Paint);
}

namespace {

void add_road_works(World& w, MeshBuilder& mb, const Route& r, double s0, int side) {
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
  const RoadNetwork& r = *w.network;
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
  const Vec2d lo = w.network->bbox_min() - Vec2d(100, 100);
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

// Lots along both sides (buildings, gardens, parks), then street trees, lamps and furniture on the
// pavements, drawing from `rng`; `day` decides a day's changes.
void furnish_street(World& w, MeshBuilder& mb, const StreetCtx& sc, Rng& rng, Rng& day) {
  const Route& r = sc.r;
  const double L = sc.L;
  const WorldParams& params = w.params;
  for (int side = -1; side <= 1; side += 2) {
    for (double s = sc.closed ? 0.0 : sc.clear[0][side > 0 ? 1 : 0]; s < L - 4;) {
      const double kind = rng.uniform();
      double width = rng.uniform(6, 20);
      if (blocked(sc, s + width / 2, side, width / 2 + 2)) {
        s += 3;
        continue;
      }
      const bool changed = params.changes != 0 && day.chance(0.04);
      if (kind < 0.62) {
        const bool terrace = rng.chance(0.25);
        if (terrace) width = 5.0 * rng.integer(2, 4);
        Rng brng(rng.next());
        if (!changed) add_building(w, mb, sc, brng, s + width / 2, width, side, terrace);  // gone today
      } else if (kind < 0.82) {  // garden: hedge and a tree, or a new building today
        const RoutePoint rp = r.at(s + width / 2);
        Rng brng(rng.next());
        if (changed) {
          add_building(w, mb, sc, brng, s + width / 2, width, side, false);
        } else {
          const Vec2d hp = rp.p + side * (kPavementOuter + 0.5) * rp.right;
          const Vec2d tp = rp.p + side * (kPavementOuter + 4) * rp.right;
          const bool hedge = !sc.lots || (footprint_clear(sc.net, f2(hp), f2(rp.tangent), float(width / 2 - 0.3), 0.45f,
                                                          kPavementOuter - 0.2) &&
                                          take_lot(sc, f2(hp), f2(rp.tangent), float(width / 2 - 0.3), 0.45f));
          if (hedge) {
            const std::uint32_t id = mb.add_object(ObjectKind::Hedge, Eigen::Vector3d(hp.x(), hp.y(), -0.7));
            mb.material(Material::Hedge).object(id).flags(0);
            mb.box(f2(hp), f2(rp.tangent), float(width / 2 - 0.3), 0.45f, -kKerbH, -1.3f, Material::Hedge);
          }
          if (!sc.lots || (sc.net.distance_to_road(tp) > kPavementOuter + 1 &&
                           take_lot(sc, f2(tp), f2(rp.tangent), 2.5f, 2.5f)))
            add_tree(mb, brng, tp);
        }
      } else {  // park with trees
        Rng brng(rng.next());
        for (double u = 2; u < width - 1; u += brng.uniform(4, 7)) {
          const double d = kPavementOuter + brng.uniform(2, 9);
          const RoutePoint rp = r.at(s + u);
          const Vec2d tp = rp.p + side * d * rp.right;
          if (sc.net.distance_to_road(tp) > d - 1 && (!sc.lots || take_lot(sc, f2(tp), f2(rp.tangent), 2.5f, 2.5f)))
            add_tree(mb, brng, tp);
        }
      }
      s += width + (rng.chance(0.3) ? rng.uniform(1, 4) : 0.2);
    }
  }
  // Street trees, lamps and furniture on the pavements.
  for (double s = 10; s < L - 5; s += rng.uniform(18, 35)) {
    const int side = rng.chance(0.5) ? 1 : -1;
    if (blocked(sc, s, side, 3)) continue;
    if (std::fabs(r.at(s).curvature) < 0.03) add_tree(mb, rng, r.at(s).p + side * 7.6 * r.at(s).right);
  }
  for (int k = 0; double(k) * 27.0 < L - 5; ++k) {
    const int side = (k % 2) ? 1 : -1;
    if (!blocked(sc, k * 27.0, side, 1)) add_lamp_post(w, mb, r, k * 27.0, side, rng);
  }
  for (double s = 15; s < L - 5; s += rng.uniform(25, 60)) {
    const int side = rng.chance(0.5) ? 1 : -1;
    if (!blocked(sc, s, side, 4)) add_street_furniture(w, mb, sc, rng, s + 3, side);
  }
}

// Parked cars: where they stand is the day's business.
void park_cars(MeshBuilder& mb, const StreetCtx& sc, Rng& cars) {
  for (int side = -1; side <= 1; side += 2)
    for (double s = 5; s < sc.L - 6; s += 6.0)
      if (cars.chance(0.3) && std::fabs(sc.r.at(s).curvature) < 0.02 && !blocked_road(sc, s, side, 8))
        add_parked_car(mb, sc, cars, s, side);
}

}  // namespace

World build_world(const WorldParams& params) {
  World w;
  w.params = params;
  w.network = std::make_unique<RoadNetwork>(params.layout == Layout::Loop ? RoadNetwork::loop(params.loop_length, params.world)
                                                                          : RoadNetwork::grid(params.world));
  static const std::shared_ptr<const TextureSet> textures = std::make_shared<TextureSet>();
  w.textures = textures;
  const RoadNetwork& net = *w.network;
  MeshBuilder mb(w);
  w.objects.push_back({ObjectKind::Ground, Vec3f(0.1f, 0.1f, 0.1f), Eigen::Vector3d::Zero()});
  w.layouts.push_back(FacadeLayout{});

  Rng rng(hash_combine(params.world, 0x544F574Eull));
  // A day's changes draw from their own stream so the town itself stays the same.
  Rng day(hash_combine(params.changes, 0x444159ull));
  if (params.layout == Layout::Loop) {
    w.route = &net.streets()[0].centreline;
    const Route& r = *w.route;
    const double L = r.length();
    StreetCtx sc(r, net);
    sc.L = L;
    for (double s = rng.uniform(60, 120); s < L - 60; s += rng.uniform(130, 260))
      if (std::fabs(r.at(s).curvature) < 0.01) sc.stubs.push_back({s, rng.chance(0.5) ? 1 : -1});
    build_loop_ground(w, mb, sc);
    furnish_street(w, mb, sc, rng, day);
    Rng cars(params.changes == 0 ? hash_combine(params.world, 0x434152ull) : day.next());
    park_cars(mb, sc, cars);
    if (params.changes != 0)
      for (int i = 0; i < std::max(1, int(L / 500)); ++i)
        add_road_works(w, mb, r, day.uniform(0, L - 20), day.chance(0.5) ? 1 : -1);
  } else {
    Footprints lots;
    auto context = [&](std::size_t si) {
      const Street& st = net.streets()[si];
      StreetCtx sc(st.centreline, net);
      sc.street = int(si);
      sc.L = st.centreline.length();
      sc.closed = false;
      for (int e = 0; e < 2; ++e) {
        sc.cut[e] = st.end[e].cut;
        for (int k = 0; k < 2; ++k) sc.clear[e][k] = st.end[e].side_clear[k];
      }
      sc.lots = &lots;
      return sc;
    };
    for (std::size_t si = 0; si < net.streets().size(); ++si) build_street_ground(w, mb, context(si));
    for (const dub4::sim::Junction& j : net.junctions()) build_junction_ground(w, mb, j);
    open_ground(w, mb);
    // Each street draws from its own streams, so one street's lots do not shift another's.
    for (std::size_t si = 0; si < net.streets().size(); ++si) {
      const StreetCtx sc = context(si);
      Rng srng(hash_combine(hash_combine(params.world, 0x53545245ull), si));
      Rng sday(hash_combine(hash_combine(params.changes, 0x444159ull), si));
      furnish_street(w, mb, sc, srng, sday);
      Rng cars(params.changes == 0 ? hash_combine(hash_combine(params.world, 0x434152ull), si) : sday.next());
      park_cars(mb, sc, cars);
      const double works_from = sc.cut[0] + 2, works_to = sc.L - sc.cut[1] - 20;
      if (params.changes != 0 && works_to > works_from && sday.chance(sc.L / 500))
        add_road_works(w, mb, sc.r, sday.uniform(works_from, works_to), sday.chance(0.5) ? 1 : -1);
    }
  }
  add_skyline(w, mb, rng);
  build_chunks(w);
  return w;
}

}  // namespace dub4::sim
