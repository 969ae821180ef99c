#include "tools/sim/traffic.h"

#include <algorithm>
#include <cmath>

#include "tools/sim/drive_path.h"
#include "tools/sim/footprint.h"
#include "tools/sim/mesh_builder.h"
#include "tools/sim/random.h"
#include "tools/sim/traverse.h"

namespace dub4::sim {
namespace {

using Vec2 = Eigen::Vector2d;
using Vec2f = Eigen::Vector2f;
using Vec3f = Eigen::Vector3f;

Vec3f pick(Rng& rng, const std::vector<Vec3f>& palette) {
  return palette[std::size_t(rng.integer(0, int(palette.size()) - 1))] * float(rng.uniform(0.85, 1.1));
}
const std::vector<Vec3f> kCarPaint = {{0.55f, 0.05f, 0.05f}, {0.05f, 0.10f, 0.35f}, {0.70f, 0.70f, 0.68f},
                                      {0.04f, 0.04f, 0.05f}, {0.30f, 0.30f, 0.32f}, {0.08f, 0.25f, 0.10f},
                                      {0.60f, 0.45f, 0.10f}, {0.45f, 0.42f, 0.40f}, {0.75f, 0.75f, 0.74f}};
const std::vector<Vec3f> kClothes = {{0.05f, 0.05f, 0.06f}, {0.10f, 0.12f, 0.30f}, {0.45f, 0.10f, 0.08f},
                                     {0.55f, 0.52f, 0.45f}, {0.15f, 0.30f, 0.15f}, {0.60f, 0.58f, 0.55f},
                                     {0.25f, 0.20f, 0.15f}, {0.70f, 0.55f, 0.20f}};
const std::vector<Vec3f> kSkin = {{0.65f, 0.47f, 0.38f}, {0.45f, 0.30f, 0.22f}, {0.25f, 0.16f, 0.11f},
                                  {0.70f, 0.55f, 0.46f}};

// The rig's car around its vehicle origin (the road under the rig): 3.2 m behind to 2.4 m ahead.
Footprint ego_footprint(const Eigen::Isometry3d& T) {
  Footprint f;
  f.along = (T.linear() * Eigen::Vector3d::UnitX()).head<2>().normalized();
  f.c = T.translation().head<2>() - 0.4 * f.along;
  f.half_along = 2.8;
  f.half_across = 1.0;
  return f;
}

}  // namespace

Traffic::Traffic(const World& world, const TrafficParams& p, const std::vector<Eigen::Isometry3d>& ego)
    : world_(world), rate_hz_(p.rate_hz) {
  const RoadNetwork& net = *world.network;
  const int frames = int(ego.size());
  Rng rng(hash_combine(p.seed, 0x545246ull));
  std::vector<Footprint> ego_box(static_cast<std::size_t>(frames));
  for (int i = 0; i < frames; ++i) ego_box[std::size_t(i)] = ego_footprint(ego[std::size_t(i)]);
  auto box = [](const Car& c, int frame) {
    const std::size_t i = std::size_t(frame - c.first);
    Footprint f;
    f.c = c.p[i];
    f.along = c.along[i];
    f.half_along = c.length / 2;
    f.half_across = 0.9;
    return f;
  };
  auto rig = [&](int frame) { return Vec2(ego[std::size_t(frame)].translation().head<2>()); };
  // Each of n_cars slots holds one car at a time, living 25-60 s; a car starts (after the log's first
  // frame) and ends only out of sight, kFar from the rig.
  const int n_cars = int(std::lround(p.cars_per_km * net.total_length() / 1000));
  const int life_min = int(25 * p.rate_hz), life_max = int(60 * p.rate_hz);
  const double kFar = 250;
  for (int slot = 0; slot < n_cars; ++slot) {
    int t = 0;
    while (t < frames) {
      bool placed = false;
      for (int attempt = 0; attempt < 8 && !placed; ++attempt) {
        RouteSpec spec;
        spec.seed = rng.next();
        DrivePath drive;
        const double reach = life_max / p.rate_hz * 12.5 + 50;
        const std::uint64_t traverse_seed = rng.next();
        const float length = float(rng.uniform(3.9, 4.7));
        const Vec3f colour = pick(rng, kCarPaint);
        if (!plan_drive(net, spec, reach, drive)) continue;
        TraverseParams tp;
        tp.length_m = std::min(reach - 10, drive.path->length() - 1);
        tp.seed = traverse_seed;
        tp.rate_hz = p.rate_hz;
        tp.max_offset_m = 0.25;  // keeps to its lane
        const Traverse tr = plan_traverse(world, *drive.path, tp);
        const int n = std::min(int(tr.frames.size()), frames - t);
        if (t > 0 && (tr.frames[0].T_world_vehicle.translation().head<2>() - rig(t)).norm() < kFar) continue;
        // Its life ends at the first frame from life_min on where it is out of sight, or with the log.
        int end = -1;
        for (int j = std::min(life_min, n); j <= std::min(life_max, n) && end < 0; ++j)
          if (t + j >= frames || (j < n && (tr.frames[std::size_t(j)].T_world_vehicle.translation().head<2>() -
                                            rig(t + j)).norm() >= kFar))
            end = j;
        if (end <= 0) continue;
        Car car;
        car.first = t;
        car.length = length;
        car.colour = colour;
        for (int j = 0; j < end; ++j) {
          const auto& T = tr.frames[std::size_t(j)].T_world_vehicle;
          car.p.push_back(T.translation().head<2>());
          car.along.push_back((T.linear() * Eigen::Vector3d::UnitX()).head<2>().normalized());
        }
        bool near_rig = false, near_car = false;
        for (int i = t; i < t + end && !near_rig; ++i) near_rig = footprints_overlap(box(car, i), ego_box[std::size_t(i)], 0.3);
        for (std::size_t k = 0; k < cars_.size() && !near_rig && !near_car; ++k) {
          const Car& o = cars_[k];
          const int from = std::max(t, o.first), to = std::min(t + end, o.first + int(o.p.size()));
          for (int i = from; i < to && !near_car; ++i) near_car = footprints_overlap(box(car, i), box(o, i), 0.3);
        }
        if (near_rig) ++left_out_near_rig_;
        else if (near_car) ++left_out_near_cars_;
        if (near_rig || near_car) continue;
        cars_.push_back(std::move(car));
        placed = true;
        t += end;
      }
      if (!placed) t += int(5 * p.rate_hz);  // the slot stays empty a while
    }
  }
  // Pedestrians: each its own stretch (15-45 m) of a pavement, clear of its ends and of bus shelters.
  const double per_span = std::clamp(p.pedestrians_per_km / 32.0, 0.0, 1.0);
  for (std::size_t si = 0; si < net.streets().size(); ++si) {
    const Street& st = net.streets()[si];
    const double L = st.centreline.length();
    for (int side = -1; side <= 1; side += 2) {
      const int k = side > 0 ? 1 : 0;
      std::vector<std::pair<double, double>> blocked;
      for (const PavementObstacle& o : world.pavement_obstacles)
        if (o.street == int(si) && o.side == side) blocked.push_back({o.s0 - 0.5, o.s1 + 0.5});
      std::sort(blocked.begin(), blocked.end());
      double x = st.end[0].side_clear[k] + 1.5;
      const double end = L - st.end[1].side_clear[k] - 1.5;
      while (x + 10 < end) {
        double to = std::min(end, x + rng.uniform(15, 45));
        for (const auto& b : blocked)
          if (b.second > x && b.first < to) to = std::min(to, b.first);
        if (to - x >= 10 && rng.chance(per_span)) {
          Walker w;
          w.street = int(si);
          w.side = side;
          w.s0 = x;
          w.s1 = to;
          w.lateral = rng.uniform(6.6, 6.8);
          w.speed = rng.uniform(1.0, 1.6);
          w.phase = rng.uniform(0, 2 * (to - x));
          w.height = float(rng.uniform(1.6, 1.9));
          w.shirt = pick(rng, kClothes);
          w.trousers = pick(rng, kClothes);
          w.skin = pick(rng, kSkin);
          walkers_.push_back(w);
        }
        // Next stretch: after this one, or past the obstacle that ended it.
        double next = to + 1;
        for (const auto& b : blocked)
          if (b.first <= to + 1e-9 && b.second > to) next = std::max(next, b.second);
        x = next;
      }
    }
  }
}

void Traffic::walker_at(const Walker& w, double t, double& s, int& dir, double& walked) const {
  const double D = w.s1 - w.s0;
  walked = w.phase + w.speed * t;
  const double x = std::fmod(walked, 2 * D);
  if (x < D) s = w.s0 + x, dir = 1;
  else s = w.s0 + 2 * D - x, dir = -1;
}

std::vector<TrafficAgent> Traffic::agents(int frame) const {
  std::vector<TrafficAgent> out;
  for (std::size_t k = 0; k < cars_.size(); ++k) {
    const Car& c = cars_[k];
    if (frame < c.first || frame >= c.first + int(c.p.size())) continue;
    const std::size_t i = std::size_t(frame - c.first);
    out.push_back({ObjectKind::MovingCar, int(k), c.p[i], c.along[i], c.length, 1.76});
  }
  const double t = frame / rate_hz_;
  for (std::size_t k = 0; k < walkers_.size(); ++k) {
    const Walker& w = walkers_[k];
    double s, walked;
    int dir;
    walker_at(w, t, s, dir, walked);
    const RoutePoint rp = world_.network->streets()[std::size_t(w.street)].centreline.at(s);
    out.push_back({ObjectKind::Pedestrian, int(k), rp.p + w.side * w.lateral * rp.right, dir * rp.tangent, 0.3, 0.5});
  }
  return out;
}

void Traffic::scene(int frame, const Eigen::Vector3d& camera, MovingScene& out) const {
  out.clear();
  MeshBuilder mb(out.triangles, out.objects);
  const Vec2 cam = camera.head<2>();
  for (const Car& c : cars_) {
    if (frame < c.first || frame >= c.first + int(c.p.size())) continue;
    const std::size_t i = std::size_t(frame - c.first);
    if ((c.p[i] - cam).norm() > 250) continue;
    const std::uint32_t body =
        mb.add_object(ObjectKind::MovingCar, Eigen::Vector3d(c.p[i].x(), c.p[i].y(), -0.8), c.colour);
    car_mesh(mb, body, ObjectKind::MovingCar, c.p[i], c.along[i].cast<float>(), c.length);
  }
  const double t = frame / rate_hz_;
  const float g = -0.12f;  // the pavement's top
  for (const Walker& w : walkers_) {
    double s, walked;
    int dir;
    walker_at(w, t, s, dir, walked);
    const RoutePoint rp = world_.network->streets()[std::size_t(w.street)].centreline.at(s);
    const Vec2 pos = rp.p + w.side * w.lateral * rp.right;
    if ((pos - cam).norm() > 120) continue;
    const Vec2f p = pos.cast<float>(), along = (dir * rp.tangent).cast<float>(), across(-along.y(), along.x());
    const float h = w.height, swing = 0.18f * float(std::sin(walked / 0.7 * M_PI));
    const Eigen::Vector3d centre(pos.x(), pos.y(), g - 0.5 * h);
    mb.add_object(ObjectKind::Pedestrian, centre, w.trousers);
    mb.material(Material::Paint);
    for (int leg = -1; leg <= 1; leg += 2)
      mb.prism(p + float(leg) * swing * along + float(leg) * 0.1f * across, 0.075f, 6, g, g - 0.47f * h);
    mb.add_object(ObjectKind::Pedestrian, centre, w.shirt);
    mb.box(p, along, 0.13f, 0.21f, g - 0.45f * h, g - 0.82f * h, Material::Paint);
    for (int arm = -1; arm <= 1; arm += 2)
      mb.prism(p - float(arm) * 0.7f * swing * along + float(arm) * 0.26f * across, 0.05f, 5, g - 0.5f * h,
               g - 0.8f * h);
    mb.add_object(ObjectKind::Pedestrian, centre, w.skin);
    mb.prism(p, 0.1f, 8, g - 0.84f * h, g - h);
  }
  const std::uint32_t base = std::uint32_t(world_.objects.size());
  for (Triangle& tri : out.triangles) tri.object += base;
}

}  // namespace dub4::sim
