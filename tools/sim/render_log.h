#pragma once
// Turns (world, condition, traverse) into a stereo log on disk, or finds it already rendered.
#include <cstdint>
#include <functional>
#include <string>

#include "hal/log/status.h"
#include "tools/sim/world.h"

namespace dub4::sim {

// Bumped whenever rendering changes what a log looks like, so cached logs are not reused wrongly.
constexpr const char* kSimVersion = "dub4-sim 2";

struct RenderRequest {
  std::string condition = "overcast";
  double length_m = 1000;  // how far to drive
  std::uint64_t seed = 0;  // the traverse
  WorldParams world;
  std::string out_dir;
};

struct RenderResult {
  int frames = 0;
  bool cached = false;     // an identical log was already there
  double render_seconds = 0, write_seconds = 0;
};

// Hash of every parameter that determines the log's bytes.
std::string params_hash(const RenderRequest& r);
// Directory name used under a cache root: condition, length, seed, world and hash.
std::string cache_name(const RenderRequest& r);

// Progress is called with (frames done, frames total).
hal::Status render_log(const RenderRequest& r, RenderResult& result,
                       const std::function<void(int, int)>& progress = nullptr);

}  // namespace dub4::sim
