#include "tools/eval/global_accuracy.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <queue>
#include <string>

namespace dub4::eval {

using mapstore::Result;

PoseError pose_error(const Eigen::Isometry3d& T_world_truth, const Eigen::Isometry3d& T_world_estimate) {
  const Eigen::Isometry3d e = T_world_truth.inverse() * T_world_estimate;
  PoseError out;
  out.longitudinal_m = e.translation().x();
  out.lateral_m = e.translation().y();
  out.heading_deg = std::atan2(e.linear()(1, 0), e.linear()(0, 0)) * 180 / M_PI;
  return out;
}

void ErrorSums::add(const PoseError& e) {
  ++frames;
  longitudinal2 += e.longitudinal_m * e.longitudinal_m;
  lateral2 += e.lateral_m * e.lateral_m;
  heading2 += e.heading_deg * e.heading_deg;
}

namespace {
double rms(double sum2, int frames) { return frames > 0 ? std::sqrt(sum2 / frames) : std::nan(""); }
}  // namespace

double ErrorSums::rms_longitudinal_m() const { return rms(longitudinal2, frames); }
double ErrorSums::rms_lateral_m() const { return rms(lateral2, frames); }
double ErrorSums::rms_heading_deg() const { return rms(heading2, frames); }

Result GlobalReference::build(const mapstore::MapDb& db, const GraphView& graph,
                              const std::vector<Eigen::Isometry3d>& T_world_node, std::int64_t reference_experience,
                              GlobalReference& out) {
  std::vector<mapstore::NodeInfo> nodes;
  if (auto r = db.nodes(nodes); !r) return r;
  std::vector<std::int64_t> experience_of(nodes.size());
  for (std::size_t i = 0; i < nodes.size(); ++i) experience_of[i] = nodes[i].experience;
  return build(experience_of, graph, T_world_node, reference_experience, out);
}

Result GlobalReference::build(const std::vector<std::int64_t>& node_experience, const GraphView& g,
                              const std::vector<Eigen::Isometry3d>& T_world_node, std::int64_t reference_experience,
                              GlobalReference& out) {
  out = GlobalReference{};
  const std::size_t n = g.node_count;
  if (node_experience.size() != n || T_world_node.size() != n)
    return Result::error("global reference: the graph has " + std::to_string(n) + " nodes, the map " +
                         std::to_string(node_experience.size()) + " and the ground truth " +
                         std::to_string(T_world_node.size()) + ": not the same map");
  if (n == 0) return Result::error("global reference: the map has no nodes");
  if (!g.offsets || (!g.edges && g.offsets[n] > 0)) return Result::error("global reference: the graph has no arrays");
  for (std::size_t i = 0; i < n; ++i) {
    if (g.offsets[i + 1] < g.offsets[i]) return Result::error("global reference: graph offsets of node " + std::to_string(i) + " decrease");
    for (std::uint32_t k = g.offsets[i]; k < g.offsets[i + 1]; ++k)
      if (g.edges[k].to >= n)
        return Result::error("global reference: an edge of node " + std::to_string(i) + " leads to node " +
                             std::to_string(g.edges[k].to) + ", outside the graph");
  }
  std::int64_t ref = reference_experience;
  if (ref == 0) ref = *std::min_element(node_experience.begin(), node_experience.end());
  out.experience_ = ref;

  constexpr double kInf = std::numeric_limits<double>::infinity();
  out.reference_.assign(n, kNone);
  out.distance_m_.assign(n, kInf);
  out.T_world_node_graph_.assign(n, Eigen::Isometry3d::Identity());
  std::vector<Eigen::Isometry3d> T_r_node(n, Eigen::Isometry3d::Identity());
  // Multi-source Dijkstra: every reference node is a source at distance 0, so each node settles with
  // the reference node nearest to it along the graph. Ties break by node index (deterministic).
  using Item = std::pair<double, std::uint32_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> heap;
  std::size_t sources = 0;
  for (std::uint32_t i = 0; i < n; ++i) {
    if (node_experience[i] != ref) continue;
    if (!T_world_node[i].matrix().allFinite())
      return Result::error("global reference: ground truth of node " + std::to_string(i) + " (experience " +
                           std::to_string(ref) + ") is not finite");
    out.reference_[i] = i;
    out.distance_m_[i] = 0;
    heap.push({0.0, i});
    ++sources;
  }
  if (sources == 0) {
    std::vector<std::int64_t> ids = node_experience;
    std::sort(ids.begin(), ids.end());
    ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
    std::string list;
    for (std::int64_t id : ids) list += (list.empty() ? "" : ", ") + std::to_string(id);
    return Result::error("global reference: experience " + std::to_string(ref) +
                         " has no nodes in this map (its experiences: " + list + ")");
  }
  while (!heap.empty()) {
    const auto [d, u] = heap.top();
    heap.pop();
    if (d > out.distance_m_[u]) continue;  // stale
    for (std::uint32_t k = g.offsets[u]; k < g.offsets[u + 1]; ++k) {
      const GraphEdge& e = g.edges[k];
      const double nd = d + e.length();
      if (!(nd < out.distance_m_[e.to])) continue;
      out.distance_m_[e.to] = nd;
      out.reference_[e.to] = out.reference_[u];
      T_r_node[e.to] = T_r_node[u] * e.transform();
      heap.push({nd, e.to});
    }
  }
  for (std::uint32_t i = 0; i < n; ++i) {
    if (out.reference_[i] == kNone) {
      ++out.unreachable_;
      continue;
    }
    out.T_world_node_graph_[i] = T_world_node[out.reference_[i]] * T_r_node[i];
  }
  return {};
}

bool GlobalReference::world_pose(std::uint32_t node, const Eigen::Isometry3d& T_node_robot,
                                 Eigen::Isometry3d& T_world_robot) const {
  if (node >= reference_.size() || reference_[node] == kNone) return false;
  T_world_robot = T_world_node_graph_[node] * T_node_robot;
  return true;
}

double GlobalReference::graph_distance_m(std::uint32_t node) const {
  return node < distance_m_.size() ? distance_m_[node] : std::numeric_limits<double>::infinity();
}

void AccuracyScorer::frame(const Eigen::Isometry3d& T_world_truth, const Eigen::Isometry3d& T_world_node,
                           std::uint32_t node, const Eigen::Isometry3d& T_node_robot) {
  local_.add(pose_error(T_world_truth, T_world_node * T_node_robot));
  Eigen::Isometry3d T_world_robot;
  if (reference_.world_pose(node, T_node_robot, T_world_robot)) global_.add(pose_error(T_world_truth, T_world_robot));
  else ++without_reference_;
}

void AccuracyScorer::finish(TraverseResult& out) const {
  out.rms_longitudinal_m = local_.rms_longitudinal_m();
  out.rms_lateral_m = local_.rms_lateral_m();
  out.rms_heading_deg = local_.rms_heading_deg();
  out.rms_longitudinal_global_m = global_.rms_longitudinal_m();
  out.rms_lateral_global_m = global_.rms_lateral_m();
  out.rms_heading_global_deg = global_.rms_heading_deg();
  out.frames_without_reference = without_reference_;
  out.reference_experience = reference_.experience();
}

}  // namespace dub4::eval
