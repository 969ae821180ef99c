#pragma once
// Queries on the experience graph, allocation-free after construction:
// - nodes_within: breadth-first search from a seed node with a prior T_robot_seed, integrating edge
//   transforms to give every node within r metres of the robot with its T_robot_node (thesis §4.2,
//   fig. 4.6). Nodes beyond r are not expanded: the metric neighbourhood is what localisation needs.
// - relative_pose: T_a_b along the shortest path (summed edge lengths; Dijkstra) between two nodes.
#include <Eigen/Geometry>
#include <cstdint>

#include "core/common/fixed_vector.h"
#include "core/graph/graph_view.h"

namespace dub4 {

struct NodePose {
  std::uint32_t node = 0;
  Eigen::Isometry3d T_robot_node = Eigen::Isometry3d::Identity();
};

class GraphSearch {
 public:
  // max_nodes: the largest graph it will search (visited marks); max_frontier: most nodes one query
  // may touch (the candidate capacity).
  GraphSearch(std::uint32_t max_nodes, std::uint32_t max_frontier);

  // Fills `out` (cleared first) in BFS order, the seed first. Returns false if the seed is invalid or
  // the frontier capacity was reached (out then holds what fitted, nearest hops first).
  bool nodes_within(const GraphView& g, std::uint32_t seed, const Eigen::Isometry3d& T_robot_seed, double radius_m,
                    IVector<NodePose>& out);

  // False if no path exists or a capacity was reached.
  bool relative_pose(const GraphView& g, std::uint32_t a, std::uint32_t b, Eigen::Isometry3d& T_a_b);

 private:
  bool begin(const GraphView& g);
  std::uint32_t generation_ = 0;
  BoundedVector<std::uint32_t> stamp_;  // stamp_[n] == generation_: reached in this query
  BoundedVector<Eigen::Isometry3d> pose_;  // per node, valid when stamped (relative_pose)
  struct HeapItem {
    double dist;
    std::uint32_t node;
  };
  BoundedVector<HeapItem> heap_;
  BoundedVector<double> dist_;
};

}  // namespace dub4
