#pragma once
// Turning a stereo log into an experience of the host map (thesis ch. 4): VO over every frame, one node
// per node_spacing_m with its landmarks, odometry edges with VO covariances, then loop closures into
// the map it joins; all in one transaction. Shared by dub4-map build and dub4-eval.
#include <functional>
#include <string>
#include <vector>

#include "core/camera/stereo_calib.h"
#include "core/localise/point_cues.h"
#include "core/vo/visual_odometry.h"
#include "mapstore/closure_finder.h"
#include "mapstore/map_db.h"
#include "tools/common/patch_stage.h"

namespace dub4::host {

class PngDecoder;

using Progress = std::function<void(const char* stage, int done, int total)>;

struct BuildSummary {
  std::int64_t experience = 0;
  int nodes = 0, closures = 0, match_attempts = 0, global_sweeps = 0;
  // VO over the log: frames read, and of the frame pairs (every frame after the first) those VO did
  // not track (a status other than Ok: too few matches, RANSAC or the solver failed, bad input).
  int frames = 0, vo_failures = 0;
  PatchStageSummary patches;  // when mined
};

std::string hex64(std::uint64_t v);

// The first log fixes the map's camera (calib_hash and a description in map_meta); every later log
// must match it. Call inside the experience's transaction.
mapstore::Result check_calibration(mapstore::MapDb& db, const StereoCalib& calib, const std::string& log);

// A node's landmarks: the frame's features of every cue with a descriptor and stereo depth, in its
// vehicle frame.
std::vector<MapLandmark> frame_landmarks(const CueFrameView& frame);

// What the builder extracts: the pod's VO and point cues (the pod's defaults unless told otherwise).
struct BuildConfig {
  VoConfig vo;
  PointCueConfig cues;
  bool patches = true;  // mine patch landmarks (the `patch` cue), as the pod's cues.patch.enabled defaults
  PatchStageConfig patch;
  // Too little of the log tracked to be an experience: refused (an error naming the counts, nothing
  // written) when VO gives it fewer than min_nodes nodes, or tracks fewer than min_tracked_fraction of
  // its frame pairs. `dub4-map build --min-nodes / --min-tracked`. Defaults: 2 nodes (an experience
  // needs one odometry edge to localise along) and half the frame pairs.
  int min_nodes = 2;
  double min_tracked_fraction = 0.5;
  // Loop closures into the map the experience joins. false: `dub4-map ingest` (a part map holds one
  // log; `dub4-map close` finds them when it brings the part into the host map, with add_closures).
  bool closures = true;
};

// The loop closures of an experience's new nodes into the map it joins (`before`: that map's graph
// without them), written as LoopClosure edges inside the open experience transaction. The one
// implementation of the step for `dub4-map build` and `dub4-map close`.
mapstore::Result add_closures(mapstore::MapDb& db, const mapstore::GraphArrays& before,
                              const std::vector<mapstore::NewNode>& nodes, const StereoCalib& calib, BuildSummary& summary);

// Appends `log_dir` as one experience. On any error nothing of it is written.
mapstore::Result build_experience(mapstore::MapDb& db, const std::string& log_dir, const PngDecoder* png,
                                  const Progress& progress, BuildSummary& summary, const BuildConfig& config = {});

}  // namespace dub4::host
