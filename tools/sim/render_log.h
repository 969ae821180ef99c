#pragma once
// Turns (world, condition, traverse) into a stereo log on disk, or finds it already rendered.
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "hal/log/status.h"
#include "tools/sim/drive_path.h"
#include "tools/sim/world.h"

namespace dub4::sim {

// Bumped whenever rendering changes what a log looks like, so cached logs are not reused wrongly.
constexpr const char* kSimVersion = "dub4-sim 2";
// Bumped whenever a grid log changes (network, routes, traffic) while the loop's do not (3: verges meet).
constexpr int kNetworkVersion = 3;

struct RenderRequest {
  std::string condition = "overcast";
  double length_m = 1000;  // how far to drive (a junction route ends at its last junction)
  std::uint64_t seed = 0;  // the traverse (and the traffic)
  WorldParams world;       // world.layout: loop (the default here) or grid
  std::string out_dir;
  // Grid only: the route through the network; a random route's streets and turns come from
  // route_seed, or from `seed` when it is not set.
  RouteSpec route;
  std::optional<std::uint64_t> route_seed;
  std::string traffic = "auto";  // auto: on for a grid, off for the loop; on; off
};

struct RenderResult {
  int frames = 0;
  bool cached = false;     // an identical log was already there
  double render_seconds = 0, write_seconds = 0;
  double driven_m = 0;               // along the route
  std::vector<int> junctions;        // grid: the junctions passed, in order
  int cars = 0, cars_left_out_near_rig = 0, cars_left_out_near_cars = 0, pedestrians = 0;  // traffic
};

// Hash of every parameter that determines the log's bytes (a loop log without traffic hashes as it did
// before there were layouts, so cached loop logs stay valid).
std::string params_hash(const RenderRequest& r);
// Directory name used under a cache root: condition, length, seed, world and hash.
std::string cache_name(const RenderRequest& r);

// Progress is called with (frames done, frames total).
hal::Status render_log(const RenderRequest& r, RenderResult& result,
                       const std::function<void(int, int)>& progress = nullptr);

}  // namespace dub4::sim
