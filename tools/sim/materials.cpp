#include <algorithm>
#include <cmath>

#include "tools/sim/conditions.h"
#include "tools/sim/random.h"
#include "tools/sim/surface.h"

namespace dub4::sim {
namespace {

using Vec3 = Eigen::Vector3f;
using Vec2 = Eigen::Vector2f;

const Vec3 kSnow(0.82f, 0.84f, 0.88f);
const Vec3 kWhitePaint(0.72f, 0.72f, 0.70f);

// Relative emission of a black body in the three channels (the rig's wavelengths: 620, 540, 470 nm).
Vec3 black_body(double kelvin) {
  return Vec3(float(planck_relative(620, kelvin)), 1.0f, float(planck_relative(470, kelvin)));
}

float smooth_mask(float d, float half_width, float footprint) {
  // Coverage of a stripe of given half width, softened over the pixel footprint (antialiased).
  const float w = std::max(footprint, 1e-3f);
  return std::clamp((half_width - std::fabs(d)) / w + 0.5f, 0.0f, 1.0f);
}

Vec3 leaves(const Vec3& base, const Vec3& P, float density) {
  const float n = value_noise(P.x() * 6.0f, P.y() * 6.0f, 4242);
  if (n > 1.0f - density) {
    const float k = hash_unit(std::uint64_t(std::floor(P.x() * 6)) * 31 + std::uint64_t(std::floor(P.y() * 6)));
    return Vec3(0.45f, 0.22f + 0.12f * k, 0.05f);
  }
  return base;
}

Vec3 road(const SurfaceContext& c, const Triangle& tri, const Vec2& uv, const Vec3& P, float fp, float& spec) {
  const float s = uv.x(), d = uv.y();
  Vec3 a = c.tex.get(TextureKind::Asphalt).sample(s, d, fp);
  float paint = 0;
  if (tri.flags & 16) {  // a painted marking laid on the road
    paint = 1;
  } else if (tri.flags & 8) {  // junction surface: plain asphalt
  } else if (tri.flags & 4) {  // side road: give-way line at the mouth and a centre line
    paint = std::max(smooth_mask(s - 0.5f, 0.15f, fp) * (std::fmod(std::fabs(d) + 10, 1.2f) < 0.6f ? 1.0f : 0.0f),
                     smooth_mask(d, 0.06f, fp) * (std::fmod(s, 6.0f) < 2.0f ? 1.0f : 0.0f));
  } else {
    const float dash = std::fmod(s, 9.0f) < 3.0f ? 1.0f : 0.0f;
    paint = std::max({smooth_mask(d, 0.06f, fp) * dash, smooth_mask(std::fabs(d) - 3.5f, 0.05f, fp)});
  }
  a = a + paint * (kWhitePaint - a);
  if (c.cond.snow) {
    // Snow except in the tyre tracks, which are grey slush.
    const float lane = 1.75f, track = std::min(std::fabs(std::fabs(d) - lane - 0.8f), std::fabs(std::fabs(d) - lane + 0.8f));
    const float slush = tri.flags & 24 ? 0.5f : smooth_mask(track, 0.3f, 0.2f);  // a junction is churned
    const Vec3 snow = kSnow * (0.9f + 0.1f * c.tex.get(TextureKind::Concrete).sample(s, d, fp).y() / 0.38f);
    a = snow + slush * (Vec3(0.2f, 0.2f, 0.21f) + 0.5f * a - snow);
  }
  if (c.cond.autumn && std::fabs(d) > 3.8f && !(tri.flags & 24)) a = leaves(a, P, 0.25f);
  if (c.cond.wet) {
    a *= 0.55f;
    spec = 0.7f;
  }
  return a;
}

Vec3 window_glass(const SurfaceContext& c, std::uint64_t key, SurfaceSample& out) {
  const float h = hash_unit(key);
  out.specular = 0.9f;
  if (c.cond.street_lamps && h < 0.3f) {  // a lit room at night
    out.emission = black_body(2700) * 6.0f;
    return Vec3(0.3f, 0.3f, 0.3f);
  }
  if (h > 0.75f) return Vec3(0.35f, 0.32f, 0.28f);  // curtains behind the glass
  return Vec3(0.03f, 0.035f, 0.04f);
}

Vec3 facade(const SurfaceContext& c, const Triangle& tri, const Vec2& uv, float fp, SurfaceSample& out) {
  const FacadeLayout& f = c.world.layouts[tri.layout];
  const float u = uv.x(), v = uv.y();
  const std::uint64_t bkey = hash_combine(tri.object, 0xFACull);
  const auto wall_at = [&] { return c.tex.get(f.wall).sample(u, v, fp); };
  if (v < 0.35f) return c.tex.get(TextureKind::Stone).sample(u, v, fp) * 0.7f;  // plinth
  if (f.curtain_glass) {
    const float pu = std::fmod(u, 1.5f), pv = std::fmod(v, f.floor_h);
    if (pu < 0.06f || pv < 0.12f) return Vec3(0.25f, 0.26f, 0.28f);  // mullions and floor bands
    return window_glass(c, hash_combine(bkey, std::uint64_t(u / 1.5f) * 977 + std::uint64_t(v / f.floor_h)), out) *
           0.8f;
  }
  const float gf = std::max(3.3f, f.floor_h);
  if (v < gf) {
    if (f.ground_floor == 1) {  // shop: sign band, display windows, doors
      if (v > gf - 0.85f && v < gf - 0.2f) {
        const int cu = int(std::floor(u / 0.28f)), cv = int(std::floor((v - (gf - 0.85f)) / 0.32f));
        const bool letter = hash_unit(hash_combine(f.sign_seed, std::uint64_t(cu) * 7 + cv)) > 0.45f &&
                            std::fmod(u, 0.28f) > 0.05f && std::fmod(v - (gf - 0.85f), 0.32f) > 0.06f;
        return letter ? Vec3(0.85f, 0.85f, 0.8f) : f.sign_colour;
      }
      const float bay = std::fmod(u, 4.0f);
      const int bay_i = int(u / 4.0f);
      if (bay_i % 3 == 1 && bay > 1.5f && bay < 2.5f && v < 2.3f) return f.door_colour;
      if (bay > 0.25f && bay < 3.75f && v > 0.6f && v < gf - 1.0f)
        return window_glass(c, hash_combine(bkey, std::uint64_t(bay_i) + 5000), out);
      return wall_at();
    }
    if (f.ground_floor == 2) {  // terrace: the same door and window every 5 m
      const float bay = std::fmod(u, 5.0f);
      if (bay > 0.8f && bay < 1.8f && v < 2.2f) return bay < 0.86f || bay > 1.74f ? kWhitePaint : f.door_colour;
      if (bay > 0.8f && bay < 1.8f && v > 2.3f && v < 2.7f) return window_glass(c, bkey + 17, out);
      if (bay > 2.6f && bay < 4.2f && v > 0.9f && v < 2.4f) {
        if (std::fabs(bay - 3.4f) < 0.03f || bay < 2.66f || bay > 4.14f || v > 2.34f) return kWhitePaint;
        return window_glass(c, hash_combine(bkey, std::uint64_t(u / 5.0f)), out);
      }
      return wall_at();
    }
  }
  // Upper floors (and plain ground floors): a regular grid of framed windows with sills.
  const float vf = v < gf ? v : v - gf;
  const float fh = v < gf ? gf : f.floor_h;
  const int floor_i = v < gf ? 0 : 1 + int(vf / fh);
  const float vl = std::fmod(vf, fh);
  const float um = std::fmod(u, f.spacing), margin = 0.5f * (f.spacing - f.window_w);
  const bool in_w = um > margin && um < margin + f.window_w && vl > f.sill && vl < f.sill + f.window_h;
  if (in_w) {
    const float frame = 0.06f;
    if (um < margin + frame || um > margin + f.window_w - frame || vl < f.sill + frame ||
        vl > f.sill + f.window_h - frame || std::fabs(vl - f.sill - 0.62f * f.window_h) < 0.025f)
      return f.wall == TextureKind::Brick ? kWhitePaint : Vec3(0.2f, 0.2f, 0.22f);
    return window_glass(c, hash_combine(bkey, std::uint64_t(u / f.spacing) * 131 + std::uint64_t(floor_i)), out);
  }
  if (um > margin - 0.05f && um < margin + f.window_w + 0.05f && vl > f.sill - 0.08f && vl <= f.sill)
    return Vec3(0.55f, 0.53f, 0.5f);  // stone sill
  return wall_at();
}

}  // namespace

SurfaceSample sample_surface(const SurfaceContext& c, const Triangle& tri, const Vec3& P, float fp) {
  SurfaceSample out;
  const Vec2 uv = tri.uv0 + tri.uv_A * (P - tri.v[0]);
  const ObjectInfo& obj = tri.object < c.world.objects.size() || !c.moving_objects
                              ? c.world.objects[tri.object]
                              : (*c.moving_objects)[tri.object - c.world.objects.size()];
  const bool up = tri.normal.z() < -0.7f || tri.normal.z() > 0.7f;  // horizontal face (either winding)
  switch (tri.material) {
    case Material::Road:
      out.albedo = road(c, tri, uv, P, fp, out.specular);
      break;
    case Material::Pavement:
      out.albedo = c.tex.get(TextureKind::Pavement).sample(uv.x(), uv.y(), fp);
      if (c.cond.snow) out.albedo = kSnow * 0.95f;
      if (c.cond.autumn) out.albedo = leaves(out.albedo, P, 0.18f);
      if (c.cond.wet) out.albedo *= 0.6f, out.specular = 0.3f;
      break;
    case Material::Kerb:
      out.albedo = c.tex.get(TextureKind::Concrete).sample(uv.x(), uv.y(), fp) * 1.2f;
      if (c.cond.wet) out.albedo *= 0.7f;
      break;
    case Material::Grass:
    case Material::Earth:
      out.albedo = c.tex.get(TextureKind::Grass).sample(uv.x(), uv.y(), fp);
      if (tri.material == Material::Earth) out.albedo = out.albedo.cwiseProduct(Vec3(1.4f, 0.9f, 0.9f));
      if (c.cond.snow) out.albedo = kSnow * 0.97f;
      else if (c.cond.autumn) out.albedo = leaves(out.albedo.cwiseProduct(Vec3(1.5f, 0.9f, 0.8f)), P, 0.3f);
      break;
    case Material::Facade:
      out.albedo = facade(c, tri, uv, fp, out);
      break;
    case Material::Roof:
      out.albedo = c.cond.snow && up ? kSnow : c.tex.get(TextureKind::RoofSlate).sample(uv.x(), uv.y(), fp);
      break;
    case Material::Foliage:
    case Material::Hedge: {
      out.albedo = c.tex.get(TextureKind::Foliage).sample(uv.x(), uv.y(), fp);
      if (c.cond.autumn) {  // each tree turns its own shade of yellow, orange or red
        const float k = hash_unit(tri.object * 2654435761ull);
        const Vec3 tint = k < 0.33f ? Vec3(4.5f, 1.6f, 0.6f) : k < 0.66f ? Vec3(5.0f, 1.1f, 0.5f) : Vec3(3.8f, 0.6f, 0.6f);
        out.albedo = out.albedo.cwiseProduct(tint).cwiseMin(0.9f);
      }
      if (c.cond.snow && tri.material == Material::Hedge && up) out.albedo = kSnow;
      break;
    }
    case Material::Bark:
      out.albedo = c.tex.get(TextureKind::Bark).sample(uv.x(), uv.y(), fp);
      break;
    case Material::Paint:
      out.albedo = obj.colour.cwiseProduct(c.tex.get(TextureKind::Paint).sample(uv.x(), uv.y(), fp));
      if (c.cond.snow && up && obj.kind == ObjectKind::ParkedCar) out.albedo = kSnow;
      if ((obj.kind == ObjectKind::ParkedCar || obj.kind == ObjectKind::MovingCar) && obj.colour.x() > 0.04f)
        out.specular = 0.25f;
      break;
    case Material::Glass:
      out.albedo = Vec3(0.03f, 0.035f, 0.04f);
      out.specular = 0.9f;
      break;
    case Material::SignFace: {
      const bool border = std::fmod(std::fabs(uv.x()) + 100.0f, 0.7f) < 0.05f || std::fmod(uv.y(), 0.7f) < 0.05f;
      const int cu = int(std::floor(uv.x() / 0.12f)), cv = int(std::floor(uv.y() / 0.12f));
      const bool mark = hash_unit(hash_combine(tri.object, std::uint64_t(cu) * 131 + cv)) > 0.6f;
      out.albedo = border || mark ? Vec3(0.85f, 0.85f, 0.85f) : obj.colour;
      break;
    }
    case Material::Barrier: {
      const bool red = std::fmod(uv.x() + uv.y() + 100.0f, 0.6f) < 0.3f;
      out.albedo = red ? Vec3(0.6f, 0.05f, 0.04f) : Vec3(0.8f, 0.8f, 0.78f);
      break;
    }
    case Material::Skyline:
      out.albedo = obj.colour;
      if (c.cond.street_lamps && hash_unit(std::uint64_t(uv.x() / 3) * 7 + std::uint64_t(uv.y() / 3.5f) + tri.object) < 0.2f)
        out.emission = black_body(2700) * 3.0f;  // distant lit windows
      break;
    case Material::LampHead:
      out.albedo = Vec3(0.6f, 0.6f, 0.6f);
      if (c.cond.street_lamps) out.emission = black_body(2100) * 3000.0f;
      break;
    case Material::Concrete:
      out.albedo = c.tex.get(TextureKind::Concrete).sample(uv.x(), uv.y(), fp);
      break;
  }
  return out;
}

}  // namespace dub4::sim
