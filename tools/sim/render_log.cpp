#include "tools/sim/render_log.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "hal/log/stereo_log.h"
#include "tools/sim/renderer.h"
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
}  // namespace

std::string params_hash(const RenderRequest& r) {
  char buf[512];
  std::snprintf(buf, sizeof buf, "%s|%s|len=%.3f|seed=%llu|world=%llu|loop=%.3f|changes=%llu", kSimVersion,
                r.condition.c_str(), r.length_m, (unsigned long long)r.seed, (unsigned long long)r.world.world,
                r.world.loop_length, (unsigned long long)r.world.changes);
  char out[17];
  std::snprintf(out, sizeof out, "%016llx", (unsigned long long)fnv1a(buf));
  return out;
}

std::string cache_name(const RenderRequest& r) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s-%.0fm-s%llu-w%llu-%s", r.condition.c_str(), r.length_m,
                (unsigned long long)r.seed, (unsigned long long)r.world.world, params_hash(r).substr(0, 8).c_str());
  return buf;
}

hal::Status render_log(const RenderRequest& r, RenderResult& result, const std::function<void(int, int)>& progress) {
  result = RenderResult{};
  const Condition* cond = find_condition(r.condition);
  if (!cond) return hal::Status::error("unknown condition '%s' (see dub4-sim conditions)", r.condition.c_str());
  if (!(r.length_m > 0 && r.length_m <= 100000)) return hal::Status::error("length must be in (0, 100000] m");
  if (!(r.world.loop_length >= 200 && r.world.loop_length <= 10000))
    return hal::Status::error("loop length must be in [200, 10000] m");
  if (r.out_dir.empty()) return hal::Status::error("no output directory given");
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
  const Traverse trav = plan_traverse(world, tp);
  const StereoCalib calib = default_rig_calib();
  hal::LogMeta meta;
  meta.condition = r.condition;
  meta.seed = r.seed;
  meta.world = int(r.world.world);
  char route[96];
  std::snprintf(route, sizeof route, "town-%llu-loop-%.0fm%s", (unsigned long long)r.world.world, r.world.loop_length,
                r.world.changes ? "-changed" : "");
  meta.route = route;
  meta.source = kSimVersion;
  meta.params_hash = hash;
  meta.lateral_s = trav.knot_s;
  meta.lateral_offset = trav.knot_offset;

  hal::StereoLogWriter writer;
  if (auto st = writer.open(r.out_dir, calib, meta); !st) return st;
  StereoRenderer renderer(world, *cond, calib, r.seed);
  std::vector<std::uint8_t> left(std::size_t(calib.width) * calib.height * 3), right(left.size());
  const int n = int(trav.frames.size());
  for (int i = 0; i < n; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    renderer.render(i, trav.frames[i].T_world_vehicle, make_view(left.data(), calib.width, calib.height, 3),
                    make_view(right.data(), calib.width, calib.height, 3));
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
  return hal::Status::success();
}

}  // namespace dub4::sim
