// The memory init reserves, from the capacities alone, so a configuration can be judged against the
// ECU's budget before anything is allocated. Each term mirrors one constructor's buffer sizes:
//   map       MapBundle: node cache (landmark slots, LRU slots, index, one record, the region), patch
//             bank cache (detector slots, LRU slots, index) and its prefetch GraphSearch over
//             4 x max_region_nodes.
//   localiser Localiser: candidate GraphSearch over 4 x max_candidates, per-candidate and per-attempt
//             arrays, PathMemory, RecentAttempts, PathRanker, and one NodeMatcher per worker.
//   vo        VisualOdometry: raw corners, both frames' features, association and refinement scratch;
//             with an image size, its six image planes and cell grids.
//   journal   PodJournal (firmware/journal): its experience slots, slot rings and path edge buffers;
//             only when journal.path is set.
//   records   PodRuntime's run records (firmware/pod/pod_records.h): the pose ring and the latency
//             histogram; the pose log's 64 KiB text buffer only when a pose log is written (not counted).
// Not counted: fixed-size members, allocator overhead, thread stacks, the camera source's frame
// buffers and rectification maps, and the mapped bundle file (paged in by the kernel on demand).
// tests/config checks each term against the bytes the constructors really allocate.
#include <algorithm>
#include <cstdio>
#include <string>
#include <utility>

#include "firmware/config/pod_config.h"

namespace dub4::config {
namespace {

using u64 = std::uint64_t;

// Layouts of private members, mirrored for their sizes (the test catches a change).
struct BundleSlot {
  mapstore::CachedNode node;
  std::uint64_t last_used;
  bool used;
};
struct BundleIndexEntry {
  std::uint32_t node, slot;
};
struct BundleBankSlot {
  std::uint32_t place, count;
  PatchLandmark* patches;
  std::uint64_t last_used;
  bool used;
};
struct PodPoseRecord {  // firmware/pod/pod_records.h PoseRecord
  std::uint32_t frame, node;
  std::uint8_t state;
  bool localised;
  float open_loop_m, latency_ms;
  double pose[6];
};
struct SearchEntry {
  std::uint32_t node, generation, slot;
};
struct SearchHeapItem {
  double dist;
  std::uint32_t node, slot;
};

u64 graph_search_bytes(u64 max_touched) {
  u64 table = 16;
  while (table < 2 * max_touched) table *= 2;
  return table * sizeof(SearchEntry) + max_touched * (sizeof(Eigen::Isometry3d) + sizeof(double)) +
         (8 * max_touched + 16) * sizeof(SearchHeapItem);
}

u64 grid_cells_bytes(u64 width, u64 height, u64 cell) {
  const u64 cells = ((width + cell - 1) / cell) * ((height + cell - 1) / cell);
  return (2 * cells + 1) * sizeof(int);  // cell_start (cells + 1) and cell_fill (cells)
}

u64 map_cache_bytes(const mapstore::BundleCapacity& c) {
  const u64 nodes = c.cache_nodes, banks = c.cache_patch_banks;
  return nodes * c.max_landmarks_per_node * sizeof(MapLandmark) +
         nodes * (sizeof(BundleSlot) + sizeof(BundleIndexEntry)) +
         banks * c.max_patches_per_place * sizeof(PatchLandmark) +
         banks * (sizeof(BundleBankSlot) + sizeof(BundleIndexEntry)) +
         mapstore::bundle::max_record_bytes(c.max_landmarks_per_node, c.max_patches_per_place) +
         u64(c.max_region_nodes) * sizeof(NodePose);
}

u64 node_matcher_bytes(const LocaliserConfig& c, u64 width, u64 height) {
  const u64 live = u64(std::max(c.max_live, 0)), lms = u64(std::max(c.max_landmarks, 0));
  // One grid of live features per point cue (cell_start has one entry more than the cells).
  const u64 grid = width && height ? kPointCueCount * grid_cells_bytes(width, height, 32) - (kPointCueCount - 1) * sizeof(int) : 0;
  // Live: cell items, best landmark and distance. Landmarks: best live and distance, associations and
  // mask, then RobustPoseEstimator's mask and selection.
  // Associations hold the patch cue's detections too (max_patches more).
  const u64 assoc = lms + u64(std::max(c.max_patches, 0));
  return grid + live * 3 * sizeof(int) + lms * 2 * sizeof(int) + assoc * 2 * (sizeof(Association) + 1);
}

u64 localiser_bytes(const LocaliserConfig& c, u64 width, u64 height) {
  const u64 cand = c.max_candidates, att = c.max_attempts, nodes = c.max_nodes, edges = c.max_path_edges,
            paths = c.max_paths, window = u64(c.window_T) * att;
  const u64 own = graph_search_bytes(4 * cand) + cand * (sizeof(NodePose) + sizeof(std::uint32_t) + sizeof(double)) +
                  att * (sizeof(std::uint32_t) + sizeof(Eigen::Isometry3d) + sizeof(AttemptSlot) + sizeof(Attempt)) +
                  window * (sizeof(std::uint32_t) + 1);                                    // W and Z
  const u64 path_memory = edges * sizeof(PathEdge) + (nodes + 1) * 4 + 2 * edges * 4 + nodes;
  const u64 recent = window * sizeof(Attempt) + u64(c.window_T) * 4 + nodes * 2 * 4;
  const u64 ranker = 8192 * sizeof(double) + cand * (sizeof(double) + 4) + (paths + 1) * 4 +
                     std::min(window * paths, 2 * edges) * 4 + window * 4 + (window + 1) * 4 + 2 * (paths + 1) * 4 +
                     paths;
  // Place recognition: the query's SURF descriptors and words, its candidates, FAB-MAP's buffers.
  const u64 place = c.place.enabled ? u64(std::max(c.max_live, 0)) * (sizeof(SurfDescriptor) + 4) +
                                          att * (sizeof(PlaceCandidate) + 4) +
                                          FabMapQuery::buffer_bytes(c.max_nodes, c.place.max_vocabulary_words,
                                                                    c.place.max_query_words)
                                    : 0;
  return own + path_memory + recent + ranker + place + u64(c.max_workers) * node_matcher_bytes(c, width, height);
}

u64 vo_bytes(const VoConfig& c, u64 width, u64 height) {
  const u64 f = u64(std::max(c.max_features, 0)), raw = u64(std::max(c.max_raw_corners, 0));
  const u64 frame = f * (sizeof(Keypoint) + sizeof(Descriptor256) + 1 + sizeof(Eigen::Vector4d) + sizeof(float));
  const u64 refiner = f * (sizeof(Eigen::Matrix3d) + sizeof(Eigen::Matrix<double, 6, 3>) + sizeof(Eigen::Vector3d));
  const u64 scratch = f * (sizeof(StereoMatch) + 3 * sizeof(Association) + sizeof(TrackedPoint) + 1 + 5 * sizeof(int));
  u64 images = 0;
  if (width && height)  // two smoothed frames, gray left/right, FAST scores, smoothed right; blur row
    images = 6 * width * height + blur_scratch_size(int(width)) * sizeof(std::uint16_t) +
             grid_cells_bytes(width, height, 16);
  return raw * sizeof(Keypoint) + 2 * frame + refiner + scratch + images;
}

// PodJournal: max_pending + 1 experience slots (one may be recording while the others wait), the slot
// rings, the path edge ring plus the writer's batch, and the writer's SQLite heap (its arena, one
// control byte per 64-byte block, alignment slack). As its constructor raises the landmark arena to
// hold at least one full node, so does this.
u64 journal_bytes(const journal::JournalCapacity& c) {
  const u64 slots = u64(std::max(c.max_pending_experiences, 1)) + 1;
  const u64 arena = u64(std::max({c.max_landmarks_per_experience, c.max_landmarks_per_node, 1}));
  const u64 edges = u64(std::max(c.max_path_edges, 1));
  const u64 heap = c.sqlite_heap_bytes > 0 ? u64(c.sqlite_heap_bytes) : 0;
  const u64 sqlite = heap ? heap + heap / 64 + 64 : 0;
  return slots * (u64(std::max(c.max_nodes_per_experience, 1)) * sizeof(journal::JournalNode) +
                  arena * sizeof(MapLandmark) + 2 * sizeof(int)) +
         2 * edges * sizeof(journal::PathEdgeRecord) + sqlite;
}

// PoseRing (at least one record) and LatencyHistogram (its bins plus one beyond the range).
u64 records_bytes(const PodSettings& p) {
  const u64 poses = u64(std::max<std::uint32_t>(p.pose_records, 1)) * sizeof(PodPoseRecord);
  const u64 bin = std::max<std::uint32_t>(p.latency_bin_us, 1), range_us = u64(std::max<std::uint32_t>(p.latency_range_ms, 1)) * 1000;
  return poses + ((range_us + bin - 1) / bin + 1) * sizeof(std::uint32_t);
}

}  // namespace

PodMemoryBudget pod_memory_budget(const PodConfig& cfg, int image_width, int image_height) {
  const u64 w = u64(std::max(image_width, 0)), h = u64(std::max(image_height, 0));
  PodMemoryBudget b;
  b.map_cache = map_cache_bytes(cfg.map.capacity);
  b.map_search = graph_search_bytes(4 * u64(cfg.map.capacity.max_region_nodes));
  b.localiser = localiser_bytes(cfg.localiser, w, h);
  b.vo = vo_bytes(cfg.vo, w, h);
  {
    // A colour camera (the invariant cues on): the larger of the two a camera can give.
    StereoCalib colour;
    colour.width = int(w);
    colour.height = int(h);
    colour.invariance_alpha = 0.5;
    b.cues = PointCues::buffer_bytes(colour, cfg.cues, 3);
    // FramePipeline's ACF extractor and its channel buffer.
    if (cfg.pipeline.patches.enabled)
      b.patches = AcfExtractor::buffer_bytes(int(w), int(h)) + AcfExtractor::output_bytes(int(w), int(h));
  }
  if (!cfg.journal.path.empty()) b.journal = journal_bytes(cfg.journal.capacity);
  b.records = records_bytes(cfg.pod);
  return b;
}

std::uint64_t pod_memory_budget_bytes(const PodConfig& cfg, int image_width, int image_height) {
  return pod_memory_budget(cfg, image_width, image_height).total();
}

std::string memory_ceiling_problem(const PodConfig& cfg, int image_width, int image_height) {
  const PodMemoryBudget b = pod_memory_budget(cfg, image_width, image_height);
  const u64 ceiling = u64(cfg.pod.memory_ceiling_mb) << 20, total = b.total();
  if (total <= ceiling) return "";
  char mib[32];
  std::snprintf(mib, sizeof mib, "%.1f", double(total) / double(1 << 20));
  std::string s = "pod.memory_ceiling_mb: the capacities need " + std::to_string(total) + " bytes (" + mib +
                  " MiB) at init";
  if (image_width > 0 && image_height > 0)
    s += " with " + std::to_string(image_width) + "x" + std::to_string(image_height) + " images";
  s += ", more than the ceiling of " + std::to_string(cfg.pod.memory_ceiling_mb) + " MiB: ";
  const std::pair<const char*, u64> terms[] = {{"map cache", b.map_cache}, {"map search", b.map_search},
                                               {"localiser", b.localiser}, {"vo", b.vo},
                                               {"cues", b.cues},           {"patches", b.patches},
                                               {"journal", b.journal},     {"records", b.records}};
  bool first = true;
  for (const auto& [name, bytes] : terms) {
    if (!bytes) continue;
    s += (first ? "" : ", ") + std::string(name) + " " + std::to_string(bytes);
    first = false;
  }
  return s + " bytes";
}

}  // namespace dub4::config
