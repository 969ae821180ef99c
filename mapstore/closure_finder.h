#pragma once
// Loop closures between a new experience and the map it joins (thesis §4.2): each new node is matched
// (NodeMatcher: descriptors, P3P-RANSAC, Gauss-Newton) against nearby nodes of other experiences.
// "Nearby" comes from the graph only, never from ground truth: once one closure is known, the next
// node's candidates are a breadth-first search around the last matched node, with the prior carried
// forward by the new experience's own odometry. Until then, and after losing the thread for longer
// than `reacquire_after_m`, every `global_every` node is tried against the whole map without a prior
// (place recognition replaces that sweep in a later issue). A new experience whose start is already
// known in the map (a pod's, anchored to the node it left: journal_merge) starts from that seed
// instead, as if its first node had closed there. `dub4-map build` and `dub4-map merge` both use it.
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "core/geometry/camera.h"
#include "core/localise/node_matcher.h"
#include "mapstore/map_db.h"

namespace dub4::mapstore {

struct ClosureConfig {
  double search_radius_m = 8;
  int max_candidates = 6;          // nearest first
  int global_every = 5;            // nodes between whole-map sweeps while unanchored
  double reacquire_after_m = 30;   // odometry since the last closure before sweeping again
  int global_min_inliers = 60;     // a closure without a prior must be far more certain
  double max_prior_disagreement_m = 3, max_prior_disagreement_deg = 15;
  NodeMatchConfig match;
};

// The new experience as the builder holds it: node i's landmarks and T_{i-1,i} from odometry.
struct NewNode {
  std::int64_t id = 0;
  std::vector<MapLandmark> landmarks;
  Eigen::Isometry3d T_prev_this = Eigen::Isometry3d::Identity();
};

struct Closure {
  std::int64_t src = 0, dst = 0;  // new node, map node
  Eigen::Isometry3d T_src_dst = Eigen::Isometry3d::Identity();
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Identity();
  int inliers = 0;
  bool global = false;  // found by a whole-map sweep
};

// Where the new experience starts in the map: its first node in `node`'s frame (a map node id).
struct ClosureSeed {
  std::int64_t node = 0;
  Eigen::Isometry3d T_node_first = Eigen::Isometry3d::Identity();
};

struct ClosureStats {
  int tried_nodes = 0, attempts = 0, closures = 0, global_sweeps = 0;
};

// graph/map_db: the map before the new experience (its node ids in graph.node_ids). seed: nullptr when
// the start is unknown; a seed naming a node not in the graph is an error.
Result find_closures(const MapDb& db, const GraphArrays& graph, const std::vector<NewNode>& nodes,
                     const MonoCamera& camera, int width, int height, const ClosureConfig& cfg,
                     std::vector<Closure>& out, ClosureStats& stats, const ClosureSeed* seed = nullptr);

}  // namespace dub4::mapstore
