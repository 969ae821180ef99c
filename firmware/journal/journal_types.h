#pragma once
// What the pod journal's frame path hands its writer thread: fixed-capacity experience slots and path
// edges, sized once from JournalCapacity. See docs/JOURNAL.md.
#include <Eigen/Geometry>
#include <cstdint>

#include "core/common/fixed_vector.h"
#include "core/localise/map_landmark.h"

namespace dub4::journal {

// A node a path edge, anchor or resume link names. Map: as the pod's bundle names it (bundle::NodeEntry
// experience index and sequence), stable across exports because host experiences are only appended.
// Journal: a node this journal recorded, by its experience's id in the journal (assigned when the
// experience begins, so the frame path knows it) and its sequence there; the merge maps it to the
// host node it creates. Anchor and resume links are always map nodes.
enum class NodeKind : std::uint8_t { Map, Journal };
struct NodeRef {
  std::uint32_t experience = 0, sequence = 0;
  NodeKind kind = NodeKind::Map;
  bool operator==(const NodeRef&) const = default;
};
inline NodeRef journal_node(std::uint32_t experience, std::uint32_t sequence) {
  return {experience, sequence, NodeKind::Journal};
}

struct JournalCapacity {
  int max_pending_experiences = 4;    // ended experiences waiting for the writer (one more can be recording)
  int max_nodes_per_experience = 256;
  int max_landmarks_per_node = 2700;  // every point cue (PointCueConfig capacities)
  int max_landmarks_per_experience = 256 * 1000;  // one slot's landmark arena: 22 MB at 88 bytes each
  int max_path_edges = 8192;          // path edges waiting for the writer
  int path_batch = 64;                // the writer wakes once this many path edges wait...
  int flush_interval_ms = 1000;       // ...or after this long, so path memory reaches the flash anyway
  long long max_file_bytes = 0;       // journal size limit on the pod's flash, 0: none (beyond it: "disk full")
  // The writer's SQLite memory (firmware/journal/sqlite_heap.h), allocated at construction; 0: SQLite's
  // default allocator (the process heap; host tools). What it must hold: docs/JOURNAL.md.
  long long sqlite_heap_bytes = 8 << 20;
};

struct JournalNode {
  double time = 0;
  Eigen::Isometry3d T_prev_this = Eigen::Isometry3d::Identity();  // unused for node 0 (the anchor link places it)
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  std::uint32_t first_landmark = 0, landmark_count = 0;  // range in the slot's landmark arena
};

struct PathEdgeRecord {
  NodeRef from, to;
  double time = 0;
};

// One experience being recorded (frame thread) or written (writer thread), never both at once: the
// slot changes hands through the journal's rings.
struct ExperienceSlot {
  explicit ExperienceSlot(const JournalCapacity& c)
      : nodes(std::size_t(c.max_nodes_per_experience)), landmarks(std::size_t(c.max_landmarks_per_experience)) {}
  void reset() {
    nodes.clear();
    landmarks.clear();
    resumed = false;
    seen_node = false;
    T_pending.setIdentity();
    cov_pending.setZero();
  }

  std::uint32_t id = 0;  // experiences.id in the journal: journal NodeRefs name it
  NodeRef anchor;
  Eigen::Isometry3d T_anchor_first = Eigen::Isometry3d::Identity();  // node 0 in the anchor's frame
  Eigen::Matrix<double, 6, 6> cov_anchor_first = Eigen::Matrix<double, 6, 6>::Zero();
  double start_time = 0;
  char condition[64] = {};
  bool resumed = false;
  NodeRef resume;
  Eigen::Isometry3d T_last_resume = Eigen::Isometry3d::Identity();  // resume node in the last kept node's frame
  Eigen::Matrix<double, 6, 6> cov_last_resume = Eigen::Matrix<double, 6, 6>::Zero();
  BoundedVector<JournalNode> nodes;
  BoundedVector<MapLandmark> landmarks;

  // Motion since the last kept node through nodes dropped for capacity, so a drop never breaks the chain.
  bool seen_node = false;
  Eigen::Isometry3d T_pending = Eigen::Isometry3d::Identity();
  Eigen::Matrix<double, 6, 6> cov_pending = Eigen::Matrix<double, 6, 6>::Zero();
};

}  // namespace dub4::journal
