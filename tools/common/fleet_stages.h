#pragma once
// The host map's preparation as stages that shard (issue 15, docs/FLEET.md). `dub4-map build` is
// these stages run one after the other on one machine; tools/fleet/ runs them as Slurm jobs.
//
//   ingest: one log -> one part map (PART.db): VO, nodes, every cue's landmarks and patch mining, all
//           that build_experience does but the loop closures. Independent per log, so one array task
//           each. Written under a temporary name and renamed on success: a task killed half-way
//           leaves no PART.db, and running it again gives the same part.
//   close:  parts -> the host map, in the order given (the manifest's): each part's experience is
//           copied in, then its loop closures into the map before it are found (add_closures, the
//           builder's own step). An experience already in the host map (same uuid: an earlier close
//           was cut short after committing it) is skipped, so close can be run again.
//
// ingest then close over the same logs in the same order gives the map that `dub4-map build` gives,
// row for row (mapstore/map_dump.h): nodes, edges and landmarks are written in the same order, and
// the closures are searched against the same map with the same landmarks (the part stores them
// exactly: float positions and descriptor bytes).
#include <string>
#include <vector>

#include "tools/common/map_builder.h"

namespace dub4::host {

// Builds `log_dir` into a new part map at `part_path` (replaced if it exists). config.closures is
// ignored (a part has no map to close into).
mapstore::Result ingest_log(const std::string& log_dir, const std::string& part_path, const PngDecoder* png,
                            BuildSummary& summary, BuildConfig config = {});

struct CloseSummary {
  int experiences = 0;  // copied in by this run
  int skipped = 0;      // already in the host map
  int nodes = 0, closures = 0, match_attempts = 0, global_sweeps = 0;
};

// Brings every experience of each part, in order, into `host` with its loop closures. The camera of
// each experience is read from its log (experiences.source), as build_experience reads it, so the
// logs must still be where ingest read them. On an error the experience being copied is rolled back;
// those committed before it stay.
mapstore::Result close_parts(mapstore::MapDb& host, const std::vector<std::string>& parts, const PngDecoder* png,
                             CloseSummary& summary);

}  // namespace dub4::host
