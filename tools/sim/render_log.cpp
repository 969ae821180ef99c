#include "tools/sim/render_log.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "hal/log/stereo_log.h"
#include "tools/sim/renderer.h"
#include "tools/sim/traffic.h"
#include "tools/sim/traverse.h"

namespace dub4::sim {

namespace {
std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}
double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
bool grid(const RenderRequest& r) { return r.world.layout == Layout::Grid; }
bool traffic_on(const RenderRequest& r) { return r.traffic == "on" || (r.traffic == "auto" && grid(r)); }
RouteSpec route_of(const RenderRequest& r) {
  RouteSpec spec = r.route;
  if (spec.random) spec.seed = r.route_seed.value_or(r.seed);
  return spec;
}
}  // namespace

std::string params_hash(const RenderRequest& r) {
  char buf[1024];
  if (!grid(r))
    std::snprintf(buf, sizeof buf, "%s|%s|len=%.3f|seed=%llu|world=%llu|loop=%.3f|changes=%llu%s", kSimVersion,
                  r.condition.c_str(), r.length_m, (unsigned long long)r.seed, (unsigned long long)r.world.world,
                  r.world.loop_length, (unsigned long long)r.world.changes, traffic_on(r) ? "|traffic" : "");
  else
    std::snprintf(buf, sizeof buf, "%s|%s|len=%.3f|seed=%llu|world=%llu|grid %d|route=%s|route_seed=%llu|changes=%llu|traffic=%d",
                  kSimVersion, r.condition.c_str(), r.length_m, (unsigned long long)r.seed,
                  (unsigned long long)r.world.world, kNetworkVersion, route_spec_text(r.route).c_str(),
                  (unsigned long long)route_of(r).seed, (unsigned long long)r.world.changes, int(traffic_on(r)));
  char out[17];
  std::snprintf(out, sizeof out, "%016llx", (unsigned long long)fnv1a(buf));
  return out;
}

std::string cache_name(const RenderRequest& r) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s%s-%.0fm-s%llu-w%llu-%s", r.condition.c_str(), grid(r) ? "-grid" : "", r.length_m,
                (unsigned long long)r.seed, (unsigned long long)r.world.world, params_hash(r).substr(0, 8).c_str());
  return buf;
}

hal::Status render_log(const RenderRequest& r, RenderResult& result, const std::function<void(int, int)>& progress) {
  result = RenderResult{};
  const Condition* cond = find_condition(r.condition);
  if (!cond) return hal::Status::error("unknown condition '%s' (see dub4-sim conditions)", r.condition.c_str());
  if (!(r.length_m > 0 && r.length_m <= 100000)) return hal::Status::error("length must be in (0, 100000] m");
  if (!grid(r) && !(r.world.loop_length >= 200 && r.world.loop_length <= 10000))
    return hal::Status::error("loop length must be in [200, 10000] m");
  if (r.out_dir.empty()) return hal::Status::error("no output directory given");
  if (r.traffic != "auto" && r.traffic != "on" && r.traffic != "off")
    return hal::Status::error("traffic must be auto, on or off, not '%s'", r.traffic.c_str());
  if (!grid(r) && (!r.route.random || r.route_seed))
    return hal::Status::error("a route (--route, --route-seed) needs the grid layout; the loop has no junctions");
  if (!r.route.random && r.route_seed)
    return hal::Status::error("a route seed (--route-seed) is for random routes, not a junction list");
  if (!grid(r) && traffic_on(r))
    return hal::Status::error("traffic needs the grid layout (the loop stays as it always was)");
  const std::string hash = params_hash(r);
  {  // Already rendered with the same parameters and complete: nothing to do.
    hal::StereoLogReader existing;
    if (std::filesystem::exists(r.out_dir + "/meta.yml") && hal::StereoLogReader::open(r.out_dir, existing) &&
        existing.meta().params_hash == hash) {
      result.cached = true;
      result.frames = existing.frame_count();
      return hal::Status::success();
    }
  }
  const World world = build_world(r.world);
  TraverseParams tp;
  tp.length_m = r.length_m;
  tp.seed = r.seed;
  const RouteSpec spec = route_of(r);
  DrivePath drive;
  if (grid(r)) {
    if (auto st = plan_drive(*world.network, spec, r.length_m, drive); !st) return st;
    if (!spec.random) tp.length_m = std::min(r.length_m, drive.path->length());
  }
  const Traverse trav = grid(r) ? plan_traverse(world, *drive.path, tp) : plan_traverse(world, tp);
  const StereoCalib calib = default_rig_calib();
  hal::LogMeta meta;
  meta.condition = r.condition;
  meta.seed = r.seed;
  meta.world = int(r.world.world);
  char route[160];
  if (grid(r))
    std::snprintf(route, sizeof route, "town-%llu-grid-%s%s%s", (unsigned long long)r.world.world,
                  spec.random ? "random-r" : "", spec.random ? std::to_string(spec.seed).c_str() : route_spec_text(spec).c_str(),
                  r.world.changes ? "-changed" : "");
  else
    std::snprintf(route, sizeof route, "town-%llu-loop-%.0fm%s", (unsigned long long)r.world.world, r.world.loop_length,
                  r.world.changes ? "-changed" : "");
  meta.route = route;
  meta.source = kSimVersion;
  meta.params_hash = hash;
  meta.lateral_s = trav.knot_s;
  meta.lateral_offset = trav.knot_offset;

  hal::StereoLogWriter writer;
  if (auto st = writer.open(r.out_dir, calib, meta); !st) return st;
  result.driven_m = trav.frames.back().s;
  if (grid(r)) {  // the route's ground truth beside groundtruth.txt
    std::vector<double> frame_s;
    for (const auto& f : trav.frames) frame_s.push_back(f.s);
    const std::string text = route_file_text(drive, spec, r.world.world, result.driven_m, frame_s);
    if (auto st = writer.add_file("route.txt", text); !st) return st;
  }
  std::unique_ptr<Traffic> traffic;
  if (traffic_on(r)) {
    std::vector<Eigen::Isometry3d> ego;
    for (const auto& f : trav.frames) ego.push_back(f.T_world_vehicle);
    TrafficParams p;
    p.seed = r.seed;
    traffic = std::make_unique<Traffic>(world, p, ego);
    result.cars = traffic->cars();
    result.cars_left_out_near_rig = traffic->cars_left_out_near_rig();
    result.cars_left_out_near_cars = traffic->cars_left_out_near_cars();
    result.pedestrians = traffic->pedestrians();
  }
  MovingScene moving;
  StereoRenderer renderer(world, *cond, calib, r.seed);
  std::vector<std::uint8_t> left(std::size_t(calib.width) * calib.height * 3), right(left.size());
  const int n = int(trav.frames.size());
  for (int i = 0; i < n; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    if (traffic) traffic->scene(i, renderer.camera(0, trav.frames[i].T_world_vehicle).centre_w().cast<double>(), moving);
    renderer.render(i, trav.frames[i].T_world_vehicle, make_view(left.data(), calib.width, calib.height, 3),
                    make_view(right.data(), calib.width, calib.height, 3), nullptr, traffic ? &moving : nullptr);
    const auto t1 = std::chrono::steady_clock::now();
    result.render_seconds += std::chrono::duration<double>(t1 - t0).count();
    if (auto st = writer.write_frame(trav.frames[i].t, as_const(make_view(left.data(), calib.width, calib.height, 3)),
                                     as_const(make_view(right.data(), calib.width, calib.height, 3)),
                                     &trav.frames[i].T_world_vehicle);
        !st)
      return st;
    result.write_seconds += seconds_since(t1);
    if (progress) progress(i + 1, n);
  }
  const auto t2 = std::chrono::steady_clock::now();
  if (auto st = writer.commit(); !st) return st;
  result.write_seconds += seconds_since(t2);
  result.frames = n;
  for (const RoutePiece& p : drive.pieces)
    if (p.kind == RoutePiece::Kind::Junction && p.s0 <= result.driven_m) result.junctions.push_back(p.id);
  return hal::Status::success();
}

}  // namespace dub4::sim
