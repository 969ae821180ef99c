#include "tools/sim/traverse.h"

#include <algorithm>
#include <cmath>

#include "tools/sim/random.h"

namespace dub4::sim {
namespace {

struct Sinusoids {
  double amp[4], wavelength[4], phase[4];
  double operator()(double x) const {
    double v = 0;
    for (int i = 0; i < 4; ++i) v += amp[i] * std::sin(2 * M_PI * x / wavelength[i] + phase[i]);
    return v;
  }
};

Sinusoids random_sinusoids(Rng& rng, double min_wl, double max_wl) {
  Sinusoids s;
  for (int i = 0; i < 4; ++i) {
    s.amp[i] = rng.uniform(0.3, 1.0);
    s.wavelength[i] = rng.uniform(min_wl, max_wl);
    s.phase[i] = rng.uniform(0, 2 * M_PI);
  }
  return s;
}

}  // namespace

Traverse plan_traverse(const World& world, const TraverseParams& p) {
  if (!world.route) return {};  // a grid has no route of its own: plan along a DrivePath
  return plan_traverse(world, *world.route, p);
}

Traverse plan_traverse(const World& world, const Route& route, const TraverseParams& p) {
  Rng rng(hash_combine(p.seed, 0x545241ull));
  Traverse out;
  // Lateral offset: a sum of slow sinusoids, scaled so its peak over this drive is within the bound.
  const Sinusoids lat = random_sinusoids(rng, 80, 320);
  double peak = 1e-9;
  for (double s = 0; s <= p.length_m + 50; s += 1) peak = std::max(peak, std::fabs(lat(s)));
  const double lat_scale = p.max_offset_m * rng.uniform(0.7, 1.0) / peak;
  auto offset = [&](double s) { return lat_scale * lat(s); };
  for (double s = 0; s <= p.length_m; s += 5) {
    out.knot_s.push_back(s);
    out.knot_offset.push_back(offset(s));
  }
  // Speed plan: cruising speeds per stretch, slowed for bends, with occasional stops.
  std::vector<std::pair<double, double>> stretches;  // (start s, speed)
  for (double s = 0; s < p.length_m + 300; s += rng.uniform(100, 250)) stretches.push_back({s, rng.uniform(5, 12)});
  std::vector<std::pair<double, double>> stops;  // (s, seconds)
  for (double s = rng.uniform(150, 400); s < p.length_m - 30; s += rng.uniform(300, 600))
    stops.push_back({s, rng.uniform(2, 5)});
  auto cruise = [&](double s) {
    double v = stretches[0].second;
    for (auto& st : stretches)
      if (st.first <= s) v = st.second;
    for (double a = 0; a < 40; a += 2) {  // look ahead for bends: lateral acceleration <= 2 m/s^2
      const double k = std::fabs(route.at(s + a).curvature);
      if (k > 1e-4) v = std::min(v, std::sqrt(2.0 / k + 2 * 1.0 * a));
    }
    return v;
  };
  const Sinusoids pitch = random_sinusoids(rng, 0.4, 1.2), roll = random_sinusoids(rng, 0.5, 1.5),
                  heave = random_sinusoids(rng, 0.3, 0.9);
  const double dt = 1.0 / p.rate_hz, accel = 1.2, decel = 1.5;
  double s = 0, v = cruise(0), t = 0, wait = 0;
  std::size_t next_stop = 0;
  while (s <= p.length_m) {
    TraverseFrame f;
    f.t = t;
    f.s = s;
    f.speed = v;
    f.lateral = offset(s);
    const RoutePoint rp = route.at(s);
    const double d = world.lane_offset + f.lateral;
    const Eigen::Vector2d pos = rp.p + d * rp.right;
    // Heading along the driven path, offset changes included.
    const double ds = 0.5;
    const RoutePoint ra = route.at(s + ds);
    const Eigen::Vector2d ahead = ra.p + (world.lane_offset + offset(s + ds)) * ra.right;
    const double yaw = std::atan2(ahead.y() - pos.y(), ahead.x() - pos.x());
    const double amp = std::min(1.0, v / 8.0);  // vibration grows with speed
    const double pitch_a = amp * 0.25 * M_PI / 180 * pitch(t) / 2, roll_a = amp * 0.2 * M_PI / 180 * roll(t) / 2;
    f.T_world_vehicle = Eigen::Isometry3d::Identity();
    f.T_world_vehicle.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                                  Eigen::AngleAxisd(pitch_a, Eigen::Vector3d::UnitY()) *
                                  Eigen::AngleAxisd(roll_a, Eigen::Vector3d::UnitX()))
                                     .toRotationMatrix();
    f.T_world_vehicle.translation() = Eigen::Vector3d(pos.x(), pos.y(), amp * 0.008 * heave(t) / 2);
    out.frames.push_back(f);
    // Advance.
    double target = cruise(s);
    if (next_stop < stops.size()) {
      const double to_stop = stops[next_stop].first - s;
      if (to_stop < 0.3 && v < 0.5) {
        v = 0;
        wait += dt;
        if (wait >= stops[next_stop].second) {
          ++next_stop;
          wait = 0;
          v = 0.3;
        }
        t += dt;
        continue;
      }
      target = std::min(target, std::sqrt(2 * decel * std::max(0.0, to_stop - 0.2)));
    }
    v = target > v ? std::min(target, v + accel * dt) : std::max(target, v - decel * dt);
    s += v * dt;
    t += dt;
  }
  return out;
}

}  // namespace dub4::sim
