#pragma once
// The experience graph as core sees it (thesis ch. 4): nodes joined by edges that carry the 6-DOF
// transform between them. Compressed sparse rows over caller-owned arrays, which mapstore fills from
// SQLite on the host or from the map bundle on the pod; core never reads files.
#include <Eigen/Geometry>
#include <cstdint>

namespace dub4 {

enum class EdgeKind : std::uint8_t { Odometry = 0, LoopClosure = 1 };

struct GraphEdge {
  std::uint32_t to = 0;
  EdgeKind kind = EdgeKind::Odometry;
  Eigen::Isometry3d T_from_to = Eigen::Isometry3d::Identity();  // pose of `to` in the frame of `from`
};

// Edges of node i are edges[offsets[i] .. offsets[i + 1]); every edge is stored in both directions.
struct GraphView {
  const std::uint32_t* offsets = nullptr;  // node_count + 1 entries
  const GraphEdge* edges = nullptr;
  std::uint32_t node_count = 0;
};

}  // namespace dub4
