#pragma once
// One drive along the route: speed profile with bends and stops, a smooth lateral offset in the lane,
// and suspension vibration. Ground truth is T_world_vehicle (vehicle origin on the road under the rig).
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "tools/sim/world.h"

namespace dub4::sim {

struct TraverseParams {
  double length_m = 1000;  // distance to drive (may exceed one lap)
  std::uint64_t seed = 0;  // varies offsets, speeds, stops, vibration
  double rate_hz = 16;
  double max_offset_m = 1.5;
};

struct TraverseFrame {
  double t = 0, s = 0, speed = 0, lateral = 0;  // lateral: metres right of the lane centre
  Eigen::Isometry3d T_world_vehicle = Eigen::Isometry3d::Identity();
};

struct Traverse {
  std::vector<TraverseFrame> frames;
  std::vector<double> knot_s, knot_offset;  // the lateral-offset profile, every 5 m
};

// Along the world's loop (layout loop; no frames for a grid, which has no route of its own).
Traverse plan_traverse(const World& world, const TraverseParams& p);
// Along `path`, an open route through the network (tools/sim/drive_path.h) or the loop; s = 0 at its
// start. Turns slow the drive as bends do.
Traverse plan_traverse(const World& world, const Route& path, const TraverseParams& p);

}  // namespace dub4::sim
