#include "tools/sim/renderer.h"

#include <algorithm>
#include <cmath>
#include <thread>

#include "tools/sim/random.h"
#include "tools/sim/surface.h"

namespace dub4::sim {

using Vec3 = Eigen::Vector3f;

StereoCalib default_rig_calib() {
  StereoCalib c;
  c.width = 640;
  c.height = 480;
  c.fx = c.fy = 0.5 * c.width / std::tan(33.0 * M_PI / 180.0);  // 66 deg horizontal field of view
  c.cx = 0.5 * (c.width - 1);
  c.cy = 0.5 * (c.height - 1);
  c.baseline = 0.24;
  c.T_vehicle_camera = Eigen::Isometry3d::Identity();
  c.T_vehicle_camera.linear() = camera_to_vehicle_axes();
  c.T_vehicle_camera.translation() = Eigen::Vector3d(0, -0.12, -1.5);  // left camera, rig centred on the car
  c.channel_wavelength_nm = {620.0, 540.0, 470.0};
  c.invariance_alpha = invariance_alpha_from_wavelengths(470.0, 540.0, 620.0);
  return c;
}

// Light sources of this condition as per-channel irradiances (or intensities) at the rig's wavelengths.
struct StereoRenderer::Lights {
  Vec3 sun = Vec3::Zero(), sky = Vec3::Zero(), sky_colour = Vec3::Zero();
  Vec3 sodium = Vec3::Zero(), led = Vec3::Zero(), headlight = Vec3::Zero(), interior = Vec3::Zero();
  Vec3 glow = Vec3::Zero();
  Vec3 to_sun = Vec3::UnitZ();
  float fog_beta = 0;
  std::vector<Vec3> lamps_near;  // lamp positions near the rig this frame
  std::vector<Vec3> lamp_colour;  // sodium or LED spectrum of each near lamp
};

namespace {
Vec3 spectrum(const StereoCalib& c, double temperature, double level) {
  return Vec3(float(level * planck_relative(c.channel_wavelength_nm[0], temperature)),
              float(level * planck_relative(c.channel_wavelength_nm[1], temperature)),
              float(level * planck_relative(c.channel_wavelength_nm[2], temperature)));
}
}  // namespace

StereoRenderer::StereoRenderer(const World& world, const Condition& condition, const StereoCalib& calib,
                               std::uint64_t seed)
    : world_(world), cond_(condition), calib_(calib), seed_(seed), lights_(std::make_unique<Lights>()),
      response_(calib.width, calib.height, seed, condition.rain_on_lens, condition.noise_scale) {
  hidden_flags_ = cond_.snow ? kFoliage : 0;  // bare trees in winter
  Lights& L = *lights_;
  L.to_sun = sun_direction(cond_).cast<float>();
  if (cond_.sun_irradiance > 0) L.sun = spectrum(calib_, cond_.sun_temperature_k, cond_.sun_irradiance);
  L.sky = spectrum(calib_, cond_.sky_temperature_k, cond_.sky_irradiance);
  L.sky_colour = L.sky / float(M_PI);
  L.glow = spectrum(calib_, 2600, cond_.sky_irradiance * cond_.horizon_glow) / float(M_PI);
  if (cond_.street_lamps) {
    L.sodium = spectrum(calib_, 2100, cond_.lamp_intensity_cd);
    L.led = spectrum(calib_, 4000, cond_.lamp_intensity_cd);
  }
  if (cond_.headlights) L.headlight = spectrum(calib_, 4300, cond_.headlight_intensity_cd);
  if (cond_.street_lamps) L.interior = spectrum(calib_, 2700, 25.0);  // lit rooms seen through windows
  if (cond_.fog_visibility_m > 0) L.fog_beta = float(3.0 / cond_.fog_visibility_m);
  sky_map_.resize(std::size_t(kSkyW) * kSkyH);
  for (int y = 0; y < kSkyH; ++y)
    for (int x = 0; x < kSkyW; ++x) {
      const float up = float(y) / (kSkyH - 1), az = 2.0f * float(M_PI) * x / kSkyW, h = std::sqrt(1 - up * up);
      sky_map_[std::size_t(y) * kSkyW + x] = sky_without_sun(Vec3(h * std::cos(az), h * std::sin(az), -up));
    }
  if (cond_.sun_irradiance > 0 && cond_.sun_elevation_deg > 0)
    shadows_ = std::make_unique<SunShadows>(world_, sun_direction(cond_), hidden_flags_);
}

StereoRenderer::~StereoRenderer() = default;

PinholeCamera StereoRenderer::camera(int index, const Eigen::Isometry3d& T_world_vehicle) const {
  Eigen::Isometry3d T_wc = T_world_vehicle * calib_.T_vehicle_camera;
  if (index == 1) T_wc = T_wc * Eigen::Translation3d(calib_.baseline, 0, 0);
  PinholeCamera cam;
  cam.width = calib_.width;
  cam.height = calib_.height;
  cam.fx = float(calib_.fx);
  cam.fy = float(calib_.fy);
  cam.cx = float(calib_.cx);
  cam.cy = float(calib_.cy);
  const Eigen::Isometry3d T_cw = T_wc.inverse();
  cam.R_cw = T_cw.linear().cast<float>();
  cam.t_cw = T_cw.translation().cast<float>();
  return cam;
}

namespace {
// atan2 to about 1e-5 rad (odd minimax polynomial on [0, 1] plus octant folding): the sky map's
// columns are 6e-3 rad apart, so this is exact enough and several times cheaper than libm's.
inline float fast_atan2(float y, float x) {
  const float ax = std::fabs(x), ay = std::fabs(y);
  const float mx = std::max(ax, ay), mn = std::min(ax, ay);
  if (mx == 0.0f) return 0.0f;
  const float a = mn / mx, s = a * a;
  float r = ((((-0.0134804f * s + 0.0574773f) * s - 0.1212391f) * s + 0.1956359f) * s - 0.3329946f) * s * a + a;
  if (ay > ax) r = 1.5707963f - r;
  if (x < 0) r = 3.1415927f - r;
  return y < 0 ? -r : r;
}
}  // namespace

Vec3 StereoRenderer::sky_radiance(const Vec3& dir) const {
  // Baked sky (gradient, clouds, glow) from the lat-long map, plus the sun, which is too small to bake.
  const float up = std::clamp(-dir.z(), 0.0f, 1.0f);
  float az = fast_atan2(dir.y(), dir.x()) * float(0.5 / M_PI);
  if (az < 0) az += 1.0f;
  const float fx = az * kSkyW, fy = up * (kSkyH - 1);
  const int x0 = int(fx) % kSkyW, y0 = std::min(int(fy), kSkyH - 2), x1 = (x0 + 1) % kSkyW;
  const float tx = fx - std::floor(fx), ty = fy - float(y0);
  const Vec3* m = sky_map_.data();
  const Vec3 a = m[y0 * kSkyW + x0] + tx * (m[y0 * kSkyW + x1] - m[y0 * kSkyW + x0]);
  const Vec3 b = m[(y0 + 1) * kSkyW + x0] + tx * (m[(y0 + 1) * kSkyW + x1] - m[(y0 + 1) * kSkyW + x0]);
  Vec3 r = a + ty * (b - a);
  const Lights& L = *lights_;
  if (cond_.clear_sky && L.sun.y() > 0) {
    const float c = dir.dot(L.to_sun);
    const float ang2 = 2.0f * std::max(0.0f, 1.0f - c);                    // ~ angle^2
    if (ang2 < 2.2e-5f) r += L.sun * (1.0f / (float(M_PI) * 2.2e-5f));  // the disc: saturates
    r += L.sun * (0.0004f / (ang2 + 0.004f));                             // aureole
  }
  return r;
}

Vec3 StereoRenderer::sky_without_sun(const Vec3& dir) const {
  const Lights& L = *lights_;
  const float up = std::max(0.0f, -dir.z());
  Vec3 r;
  if (cond_.clear_sky) {
    // Clear sky: brighter and whiter at the horizon, deeper blue overhead, a few clouds.
    const float k = 1.6f - 0.9f * std::sqrt(up);
    r = L.sky_colour.cwiseProduct(Vec3(0.75f + 0.35f * (1 - up), 0.95f, 1.15f)) * k;
    if (up > 0.02f) {
      const float cl = fbm(dir.x() / up * 1.5f, dir.y() / up * 1.5f, 4, seed_ + 77);
      const float cover = std::clamp((cl - 0.58f) * 5.0f, 0.0f, 1.0f);
      const Vec3 cloud = (L.sun * 0.25f + L.sky) / float(M_PI);
      r = r + cover * (cloud - r);
    }
    if (cond_.horizon_glow > 0) {
      Eigen::Vector2f h(dir.x(), dir.y()), s(L.to_sun.x(), L.to_sun.y());
      const float c = h.norm() > 1e-6f && s.norm() > 1e-6f ? h.normalized().dot(s.normalized()) : 0.0f;
      r += L.glow * std::exp(-up / 0.12f) * (0.3f + 0.7f * std::max(0.0f, c));
    }
  } else {
    // Even cloud deck (CIE overcast): zenith about three times the horizon, with soft structure.
    const float k = (1.0f + 2.0f * up) / 2.2f;
    const float cl = up > 0.02f ? fbm(dir.x() / (up + 0.1f) * 0.8f, dir.y() / (up + 0.1f) * 0.8f, 4, 91) : 0.5f;
    r = L.sky_colour * k * (0.85f + 0.3f * cl);
  }
  return r;
}

void StereoRenderer::shade(int cam_index, const PinholeCamera& cam, const VisibilityBuffer& vis,
                           std::vector<Vec3>& rad, const Eigen::Isometry3d& T_wv, FrameDebug* debug) const {
  const Lights& L = *lights_;
  const Eigen::Matrix3f R_wc = cam.R_cw.transpose();
  const Vec3 C = cam.centre_w();
  const int W = cam.width, H = cam.height;
  rad.resize(std::size_t(W) * H);
  SurfaceContext sc{world_, cond_, *world_.textures, seed_, moving_ ? &moving_->objects : nullptr};
  const std::size_t world_triangles = world_.triangles.size();
  SunShadows::Cursor cursor;
  // Headlights in the world: two lamps 1.2 m ahead of the rig, aimed slightly down.
  const Vec3 hl_dir = (T_wv.linear() * Eigen::Vector3d(1, 0, 0.05).normalized()).cast<float>();
  Vec3 hl_pos[2];
  for (int i = 0; i < 2; ++i) hl_pos[i] = (T_wv * Eigen::Vector3d(1.2, i ? 0.75 : -0.75, -0.65)).cast<float>();
  const Vec3 haze_air = L.sky_colour * 0.9f;
  const float haze_beta = 1.0f / 4000.0f;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const std::size_t i = std::size_t(y) * W + x;
      const Vec3 ray_c((x - cam.cx) / cam.fx, (y - cam.cy) / cam.fy, 1.0f);
      const std::uint32_t t = vis.triangle[i];
      if (t == kNoTriangle) {
        Vec3 sky = sky_radiance((R_wc * ray_c).normalized());
        if (L.fog_beta > 0) sky = haze_air;
        rad[i] = sky;
        if (debug && cam_index == 0) {
          debug->object[i] = debug->triangle[i] = kNoTriangle;
          debug->sun_visibility[i] = 1;
          debug->depth[i] = 0;
        }
        continue;
      }
      const Triangle& tri = t < world_triangles ? world_.triangles[t] : moving_->triangles[t - world_triangles];
      const float z = 1.0f / vis.inv_depth[i];
      const Vec3 P = R_wc * (ray_c * z) + C;
      const Vec3 view = (P - C);
      const float dist = view.norm();
      const Vec3 vdir = view / dist;
      Vec3 n = tri.normal;
      if (n.dot(vdir) > 0) n = -n;  // shade the side we see
      const float cos_v = std::max(0.08f, -n.dot(vdir));
      const float footprint = z / (cam.fx * cos_v);
      const SurfaceSample s = sample_surface(sc, tri, P, footprint);
      // Irradiance on the surface.
      float sun_vis = 1;
      Vec3 E = Vec3::Zero();
      if (L.sun.y() > 0) {
        const float ns = n.dot(L.to_sun);
        if (ns > 0) {
          if (shadows_ && dist < shadows_->max_distance()) sun_vis = shadows_->visibility(P, n, cursor);
          E += L.sun * (ns * sun_vis);
        } else {
          sun_vis = 0;
        }
      }
      const float sky_view = 0.5f - 0.5f * n.z();  // facing up sees the whole sky
      const float ground_view = 1.0f - sky_view;
      E += L.sky * sky_view + (L.sun * std::max(0.0f, -L.to_sun.z()) + L.sky) * (0.12f * ground_view);
      if (!L.lamps_near.empty()) {
        for (std::size_t k = 0; k < L.lamps_near.size(); ++k) {
          const Vec3 d = L.lamps_near[k] - P;
          const float nd = n.dot(d);
          if (nd <= 0) continue;  // lamp behind the surface
          const float inv = 1.0f / std::sqrt(d.squaredNorm());
          const float down = std::max(0.0f, -d.z() * inv);  // light leaves the lamp mostly downwards
          E += L.lamp_colour[k] * (nd * inv * inv * inv * (0.15f + 0.85f * down));
        }
      }
      if (L.headlight.y() > 0) {
        for (const Vec3& hp : hl_pos) {
          const Vec3 d = P - hp;
          const float d2 = std::max(1.0f, d.squaredNorm()), inv = 1.0f / std::sqrt(d2);
          const float cos_s = -n.dot(d) * inv, axis = hl_dir.dot(d) * inv;
          if (cos_s <= 0 || axis <= 0.5f) continue;
          // Hot spot within ~25 deg of the axis, a weak spill outside it.
          const float beam = (axis > 0.9f ? std::exp(-(1.0f - axis) / 0.012f) : 0.0f) + 0.05f * axis;
          E += L.headlight * (cos_s * beam / d2);
        }
      }
      Vec3 Lo = s.albedo.cwiseProduct(E) * float(1.0 / M_PI) + s.emission;
      if (s.specular > 0) {  // glass and wet road mirror the sky
        const Vec3 refl = vdir - 2.0f * vdir.dot(n) * n;
        const float f = s.specular * (0.04f + 0.96f * std::pow(1.0f - cos_v, 5.0f));
        Lo += f * sky_radiance(refl);
      }
      // Aerial perspective: a little haze always, fog when there is fog.
      const float beta = haze_beta + L.fog_beta;
      const float tr = std::exp(-beta * dist);
      rad[i] = Lo * tr + haze_air * (1.0f - tr);
      if (debug && cam_index == 0) {
        debug->object[i] = tri.object;
        debug->triangle[i] = t;
        debug->sun_visibility[i] = L.sun.y() > 0 ? sun_vis : 1.0f;
        debug->depth[i] = z;
      }
    }
}

void StereoRenderer::render(int frame, const Eigen::Isometry3d& T_wv, ImageU8 left, ImageU8 right,
                            FrameDebug* debug, const MovingScene* moving) {
  moving_ = moving && !moving->triangles.empty() ? moving : nullptr;
  const std::vector<Triangle>* extra = moving_ ? &moving_->triangles : nullptr;
  const PinholeCamera cams[2] = {camera(0, T_wv), camera(1, T_wv)};
  std::thread rt([&] { rasterize(world_, cams[1], hidden_flags_, vis_[1], extra); });
  rasterize(world_, cams[0], hidden_flags_, vis_[0], extra);
  rt.join();
  if (shadows_) {  // shadow tiles for what both cameras see
    std::vector<Vec3> pts;
    for (int c = 0; c < 2; ++c) {
      const Eigen::Matrix3f R_wc = cams[c].R_cw.transpose();
      const Vec3 C = cams[c].centre_w();
      for (int y = 0; y < cams[c].height; y += 4)
        for (int x = 0; x < cams[c].width; x += 4) {
          const float iz = vis_[c].inv_depth[std::size_t(y) * cams[c].width + x];
          if (iz <= 1.0f / shadows_->max_distance()) continue;
          const Vec3 rc((x - cams[c].cx) / cams[c].fx, (y - cams[c].cy) / cams[c].fy, 1.0f);
          pts.push_back(R_wc * (rc / iz) + C);
        }
    }
    shadows_->prepare(pts);
  }
  Lights& L = *lights_;
  L.lamps_near.clear();
  L.lamp_colour.clear();
  std::vector<GlareSource> glare[2];
  if (cond_.street_lamps) {
    const Vec3 C = cams[0].centre_w();
    for (const Lamp& lamp : world_.lamps) {
      if ((lamp.position - C).norm() > 50) continue;  // beyond, a lamp adds < 1 lux
      L.lamps_near.push_back(lamp.position);
      L.lamp_colour.push_back(lamp.sodium ? L.sodium : L.led);
      for (int c = 0; c < 2; ++c) {  // a lamp head in view, unoccluded, glares
        const Vec3 q = cams[c].R_cw * (lamp.position + Vec3(0, 0, -0.1f)) + cams[c].t_cw;
        if (q.z() < 1) continue;
        const float u = cams[c].fx * q.x() / q.z() + cams[c].cx, v = cams[c].fy * q.y() / q.z() + cams[c].cy;
        if (u < 0 || v < 0 || u >= cams[c].width || v >= cams[c].height) continue;
        const float iz = vis_[c].inv_depth[std::size_t(v) * cams[c].width + std::size_t(u)];
        if (iz > 1.0f / q.z() * 1.05f) continue;
        glare[c].push_back({u, v, L.lamp_colour.back() * (0.02f / (q.z() * q.z()))});
      }
    }
  }
  if (debug) {
    const std::size_t n = std::size_t(calib_.width) * calib_.height;
    debug->object.assign(n, kNoTriangle);
    debug->triangle.assign(n, kNoTriangle);
    debug->sun_visibility.assign(n, 1.0f);
    debug->depth.assign(n, 0.0f);
  }
  std::thread st([&] { shade(1, cams[1], vis_[1], radiance_[1], T_wv, nullptr); });
  shade(0, cams[0], vis_[0], radiance_[0], T_wv, debug);
  st.join();
  response_.meter(radiance_[0], frame == 0);
  std::thread ot([&] {
    response_.apply_optics(1, frame, radiance_[1], glare[1]);
    response_.expose(1, frame, radiance_[1], right);
  });
  response_.apply_optics(0, frame, radiance_[0], glare[0]);
  response_.expose(0, frame, radiance_[0], left);
  ot.join();
  moving_ = nullptr;
}

}  // namespace dub4::sim
