#pragma once
// Shared helpers for the synthetic-town tests: temp dirs and rendering one frame in memory.
#include <filesystem>
#include <string>
#include <vector>

#include "tools/sim/renderer.h"
#include "tools/sim/traverse.h"

namespace dub4::sim::simtest {

inline std::string temp_dir(const std::string& name) {
  const auto p = std::filesystem::temp_directory_path() / ("dub4_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(p);
  return p.string();
}

// The default town, built once for all tests of a binary.
inline const World& default_world() {
  static const World w = build_world(WorldParams{});
  return w;
}

struct RenderedFrame {
  std::vector<std::uint8_t> left, right;
  FrameDebug debug;
  double exposure = 0;
};

// Renders frame `index` of traverse `seed` under `condition` as the first frame of a fresh camera.
inline RenderedFrame render_one(const std::string& condition, int index, std::uint64_t seed = 0) {
  const World& w = default_world();
  TraverseParams tp;
  tp.length_m = 400;
  tp.seed = seed;
  const Traverse t = plan_traverse(w, tp);
  const StereoCalib calib = default_rig_calib();
  StereoRenderer r(w, *find_condition(condition), calib, seed);
  RenderedFrame f;
  f.left.resize(std::size_t(calib.width) * calib.height * 3);
  f.right.resize(f.left.size());
  r.render(0, t.frames[std::size_t(index)].T_world_vehicle, make_view(f.left.data(), calib.width, calib.height, 3),
           make_view(f.right.data(), calib.width, calib.height, 3), &f.debug);
  f.exposure = r.exposure();
  return f;
}

}  // namespace dub4::sim::simtest
