#pragma once
// Localising one log against the map exactly as the pod does, then scoring it against ground truth.
// What runs is the pod's: its configuration (firmware/config defaults, or the caller's), the frame
// pipeline (VO, prefetch from the exported bundle, ranked attempts on N_p workers for N_r rounds), its
// frame budget on the virtual clock (firmware/runtime/frame_clock.h: modelled costs against 1/16 s,
// so the same input and the same N_p, N_r give the same output on every run), and, with
// experiences or record_paths, its journal recorder (firmware/pod/journal_recorder) writing a pod
// journal that `dub4-map merge`'s merge_journal then brings into the host map. Ground truth is read
// after each frame is decided, only to score it (thesis §3.2.1, §7.4.3): node-local, through the
// reported node's own ground truth, and global, through the graph to one reference experience.
#include <Eigen/Geometry>
#include <functional>
#include <string>
#include <vector>

#include "firmware/pipeline/frame_pipeline.h"
#include "firmware/pod/run_pod.h"
#include "firmware/runtime/frame_clock.h"
#include "mapstore/map_db.h"
#include "tools/eval/eval_report.h"

namespace dub4::eval {

struct EvalSettings {
  int np = 2, nr = 2;  // worker threads, rounds
  RankingPolicy policy = RankingPolicy::Path;
  bool experiences = false;      // the experience policy: failed stretches become experiences (journal, merge)
  bool record_paths = false;     // path memory of the outing (journal, merge)
  // Bundle node index where every traverse starts; -1: where place recognition finds it (the pod's default).
  std::int64_t start_node = 0;
  bool unbounded = false;        // no frame budget at all (comparison only; default: the pod's, virtual clock)
  std::int64_t reference_experience = 0;  // global accuracy's reference; 0: the map's first experience
  // The pod's configuration: pipeline (VO, localiser, cache, pool; np/nr/policy above override it),
  // frame rate and publish margin (the budget), journal capacity and min_experience_m.
  pod::PodOptions pod = pod::default_options();
  std::function<void(int done, int total)> progress;  // after each frame (nullable): the tool's progress line
};

// Ground truth of every map node (scoring only): T_world_node from its own experience's log at the
// node's time, and each node's experience.
mapstore::Result node_ground_truth(const mapstore::MapDb& db, std::vector<Eigen::Isometry3d>& out,
                                   std::vector<std::int64_t>& node_experience);
// The pod's pipeline configuration with the evaluation's N_p, N_r, policy and the log's channels.
pipeline::PipelineConfig pipeline_config(const EvalSettings& settings, int channels);
// The virtual clock the evaluation runs the pod's budget on (or no budget: settings.unbounded).
runtime::FrameClock eval_clock(const EvalSettings& settings);

// db: the host map the bundle was exported from (for node ground truth; written to by the merge when
// experiences or record_paths is set). `bundle_path`: that map exported. new_metres: length of the
// experiences the merge added (their VO length).
mapstore::Result localise_log(mapstore::MapDb& db, const std::string& bundle_path, const std::string& log,
                              const EvalSettings& settings, TraverseResult& out, double* new_metres = nullptr);

}  // namespace dub4::eval
