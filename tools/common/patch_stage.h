#pragma once
// The host's patch-mining stage (thesis §6.2, §7.3.4): after VO has laid out an experience's nodes,
// every place_spacing_m one node becomes a place, whose bank of patch landmarks is mined from the
// frames around it (core/patch/patch_mining); every node of the experience then refers to its nearest
// place, with the place's pose in its frame from VO. Places are sparse because a bank is large
// (about 2.6 KB a detector) and a landmark is seen from many metres of road. Places are mined on
// several threads; the result does not depend on how many.
#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <vector>

#include "core/patch/patch_mining.h"
#include "hal/camera/rectifying_source.h"
#include "mapstore/map_db.h"

namespace dub4::host {

// The CPUs this process may run on (its affinity mask: taskset, a Slurm task's CPUs), at least 1.
int usable_cpus();

struct PatchStageConfig {
  double place_spacing_m = 10;
  double elsewhere_m = 20;  // negatives come from frames about this far from the place
  MiningConfig mining;
  int threads = 0;          // 0: the CPUs this process may use (usable_cpus)
};

struct PatchStageSummary {
  int places = 0, detectors = 0;
  MiningStats stats;
  double seconds = 0;       // wall time of the stage
  double mine_seconds = 0;  // CPU time in mining proper, summed over threads
};

// A node of the experience being built: its id, the frame it was made at, its pose along the experience.
struct StageNode {
  std::int64_t id = 0;
  int frame = 0;
  Eigen::Isometry3d T_exp_node = Eigen::Isometry3d::Identity();
};

// T_exp_frame: every frame's vehicle pose along the experience (VO, chained). Writes banks and refs
// into db (inside the caller's transaction).
mapstore::Result mine_patches(mapstore::MapDb& db, hal::RectifyingSource& src, const std::vector<Eigen::Isometry3d>& T_exp_frame,
                              const std::vector<StageNode>& nodes, const PatchStageConfig& cfg,
                              const std::function<void(const char*, int, int)>& progress, PatchStageSummary& summary);

}  // namespace dub4::host
