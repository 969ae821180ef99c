#pragma once
// Accuracy as the thesis measures it (§7.4.3): every pose the localiser reports, relative to map node
// n, is carried through the experience graph to one globally aligned reference experience and only
// then compared with ground truth. The chain is the map's own edges (VO odometry and loop closures,
// errors included), so graph drift shows in the figure:
//
//   T_world_robot = GT(r) * T_r_n(graph) * T_n_robot
//
// where r is the node of the reference experience nearest to n along the graph (shortest path by
// summed edge length, as GraphSearch::relative_pose measures paths), and GT(r) is r's ground truth: the
// reference log's ground truth is the world frame. Ground truth enters only at r, never along the
// chain, and only to score. The node-local measure composes with n's own ground truth instead
// (GT(n) * T_n_robot); for nodes of the reference experience the two agree.
//
// Host-side evaluation code: build() searches the whole graph once (a multi-source Dijkstra from
// every reference node), caching r and GT(r) * T_r_n for every map node, so a per-frame query is one
// table look-up and one product.
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "core/graph/graph_view.h"
#include "mapstore/map_db.h"
#include "tools/eval/eval_report.h"

namespace dub4::eval {

// The error of an estimated pose in the true vehicle frame, e = truth^-1 * estimate: longitudinal is
// e's x, lateral its y (vehicle frame: x forward, y left), heading the yaw of e's rotation in degrees.
struct PoseError {
  double longitudinal_m = 0, lateral_m = 0, heading_deg = 0;
};
PoseError pose_error(const Eigen::Isometry3d& T_world_truth, const Eigen::Isometry3d& T_world_estimate);

// Sums of squared errors over the frames scored.
struct ErrorSums {
  int frames = 0;
  double longitudinal2 = 0, lateral2 = 0, heading2 = 0;
  void add(const PoseError& e);
  // sqrt(sum / frames); NaN when no frame was scored (written as null in the JSON).
  double rms_longitudinal_m() const;
  double rms_lateral_m() const;
  double rms_heading_deg() const;
};

class GlobalReference {
 public:
  static constexpr std::uint32_t kNone = 0xffffffffu;

  // graph: the map the localiser searches (the pod's bundle graph, or MapDb::load_graph; the same
  // graph). Node i of the graph is db.nodes()[i] (both ordered by id). T_world_node[i]: node i's
  // ground truth (only the reference experience's nodes are read). reference_experience: a host
  // experience id; 0 picks the map's first experience (the lowest id). Errors name what is wrong:
  // sizes that disagree, an edge to a node outside the graph, an unknown or empty experience, a
  // non-finite ground truth.
  static mapstore::Result build(const mapstore::MapDb& db, const GraphView& graph,
                                const std::vector<Eigen::Isometry3d>& T_world_node, std::int64_t reference_experience,
                                GlobalReference& out);
  // The same from each node's experience id (node_experience[i] for graph node i), without a database.
  static mapstore::Result build(const std::vector<std::int64_t>& node_experience, const GraphView& graph,
                                const std::vector<Eigen::Isometry3d>& T_world_node, std::int64_t reference_experience,
                                GlobalReference& out);

  // The reported pose T_node_robot (relative to graph node `node`) in the reference world frame.
  // False, leaving T_world_robot untouched, when no reference node is reachable from `node` (or
  // `node` is outside the map): count such frames, do not score them.
  bool world_pose(std::uint32_t node, const Eigen::Isometry3d& T_node_robot, Eigen::Isometry3d& T_world_robot) const;

  std::int64_t experience() const { return experience_; }  // the reference experience's host id
  std::uint32_t node_count() const { return std::uint32_t(reference_.size()); }
  // The reference node nearest to `node` along the graph, or kNone when none is reachable.
  std::uint32_t reference_node(std::uint32_t node) const { return node < reference_.size() ? reference_[node] : kNone; }
  // Summed edge length of that path, metres (infinite when unreachable).
  double graph_distance_m(std::uint32_t node) const;
  std::uint32_t unreachable_nodes() const { return unreachable_; }

 private:
  std::int64_t experience_ = 0;
  std::vector<std::uint32_t> reference_;             // per node: r, or kNone
  std::vector<double> distance_m_;                   // per node: path length to r
  std::vector<Eigen::Isometry3d> T_world_node_graph_;  // per node: GT(r) * T_r_n
  std::uint32_t unreachable_ = 0;
};

// Scores one traverse both ways, frame by frame, with the same pose_error: node-local (through the
// reported node's own ground truth) and global (through the reference). Every frame is scored
// node-locally; a frame whose node reaches no reference node is counted in frames_without_reference
// and left out of the global RMS.
class AccuracyScorer {
 public:
  explicit AccuracyScorer(const GlobalReference& reference) : reference_(reference) {}
  // T_world_truth: the frame's ground truth; T_world_node: ground truth of the reported node;
  // node, T_node_robot: the localiser's output for the frame.
  void frame(const Eigen::Isometry3d& T_world_truth, const Eigen::Isometry3d& T_world_node, std::uint32_t node,
             const Eigen::Isometry3d& T_node_robot);
  // Writes rms_*_m/deg (node-local), rms_*_global_*, frames_without_reference and reference_experience.
  void finish(TraverseResult& out) const;
  const ErrorSums& node_local() const { return local_; }
  const ErrorSums& global() const { return global_; }
  int frames_without_reference() const { return without_reference_; }

 private:
  const GlobalReference& reference_;
  ErrorSums local_, global_;
  int without_reference_ = 0;
};

}  // namespace dub4::eval
