#pragma once
// Scoring only (ground truth never decides anything): each loop-closure edge of a host map against
// the renderer's ground truth of the logs its two nodes came from. The edge's transform T_src_dst is
// compared with T_world_src^-1 T_world_dst, both vehicle poses looked up by the node's timestamp.
// How `dub4-map build`'s closures (tests/mapstore, issue #4 figures) and `dub4-map merge`'s closures
// along new experiences (issue #10, bench/bench_merge_closures) are scored.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "mapstore/map_db.h"

namespace dub4::host {

struct ClosureError {
  std::int64_t src = 0, dst = 0;         // host node ids
  std::int64_t src_experience = 0, dst_experience = 0;
  double translation_m = 0, rotation_deg = 0;
};

struct ErrorSummary {
  int count = 0;
  double median_m = 0, p95_m = 0, max_m = 0, median_deg = 0, max_deg = 0;
};

// logs: host experience id -> the stereo log (with groundtruth.txt) its nodes were made from. Every
// loop-closure edge whose src node belongs to `from_experience` (0: any) and whose two experiences
// both have a log is scored; a node whose timestamp is not a frame of its log is an error.
mapstore::Result closure_errors(const mapstore::MapDb& db, const std::map<std::int64_t, std::string>& logs,
                                std::int64_t from_experience, std::vector<ClosureError>& out);
ErrorSummary summarise(const std::vector<ClosureError>& errors);

}  // namespace dub4::host
