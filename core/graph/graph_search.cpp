#include "core/graph/graph_search.h"

#include <algorithm>

namespace dub4 {

GraphSearch::GraphSearch(std::uint32_t max_nodes, std::uint32_t max_frontier)
    : stamp_(max_nodes), pose_(max_nodes), heap_(max_frontier), dist_(max_nodes) {
  stamp_.resize(max_nodes);
  pose_.resize(max_nodes);
  dist_.resize(max_nodes);
  for (auto& s : stamp_) s = 0;
}

bool GraphSearch::begin(const GraphView& g) {
  if (g.node_count > stamp_.size() || !g.offsets || (g.node_count && !g.edges && g.offsets[g.node_count] > 0))
    return false;
  if (++generation_ == 0) {  // wrapped: old stamps could collide, clear once every 2^32 queries
    for (auto& s : stamp_) s = 0;
    generation_ = 1;
  }
  return true;
}

bool GraphSearch::nodes_within(const GraphView& g, std::uint32_t seed, const Eigen::Isometry3d& T_robot_seed,
                               double radius_m, IVector<NodePose>& out) {
  out.clear();
  if (!begin(g) || seed >= g.node_count) return false;
  stamp_[seed] = generation_;
  if (!out.push_back({seed, T_robot_seed})) return false;
  const double r2 = radius_m * radius_m;
  // `out` is the queue: BFS order is the order nodes are found.
  for (std::size_t head = 0; head < out.size(); ++head) {
    const std::uint32_t n = out[head].node;
    const Eigen::Isometry3d T_robot_n = out[head].T_robot_node;
    for (std::uint32_t k = g.offsets[n]; k < g.offsets[n + 1]; ++k) {
      const GraphEdge& e = g.edges[k];
      if (e.to >= g.node_count || stamp_[e.to] == generation_) continue;
      const Eigen::Isometry3d T_robot_m = T_robot_n * e.T_from_to;
      if (T_robot_m.translation().squaredNorm() > r2) continue;  // outside: not a candidate, not expanded
      stamp_[e.to] = generation_;
      if (!out.push_back({e.to, T_robot_m})) return false;
    }
  }
  return true;
}

bool GraphSearch::relative_pose(const GraphView& g, std::uint32_t a, std::uint32_t b, Eigen::Isometry3d& T_a_b) {
  if (!begin(g) || a >= g.node_count || b >= g.node_count) return false;
  const auto later = [](const HeapItem& x, const HeapItem& y) { return x.dist > y.dist || (x.dist == y.dist && x.node > y.node); };
  heap_.clear();
  stamp_[a] = generation_;
  dist_[a] = 0;
  pose_[a] = Eigen::Isometry3d::Identity();
  heap_.push_back({0.0, a});
  while (!heap_.empty()) {
    std::pop_heap(heap_.begin(), heap_.end(), later);
    const HeapItem top = heap_[heap_.size() - 1];
    heap_.resize(heap_.size() - 1);
    if (top.dist > dist_[top.node]) continue;  // stale entry
    if (top.node == b) {
      T_a_b = pose_[b];
      return true;
    }
    for (std::uint32_t k = g.offsets[top.node]; k < g.offsets[top.node + 1]; ++k) {
      const GraphEdge& e = g.edges[k];
      if (e.to >= g.node_count) continue;
      const double nd = top.dist + e.T_from_to.translation().norm();
      if (stamp_[e.to] == generation_ && nd >= dist_[e.to]) continue;
      stamp_[e.to] = generation_;
      dist_[e.to] = nd;
      pose_[e.to] = pose_[top.node] * e.T_from_to;
      if (!heap_.push_back({nd, e.to})) return false;
      std::push_heap(heap_.begin(), heap_.end(), later);
    }
  }
  return false;
}

}  // namespace dub4
