#include "mapstore/closure_finder.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>

#include "core/geometry/pose_solver.h"
#include "core/graph/graph_search.h"

namespace dub4::mapstore {
namespace {

// The node's own landmarks seen from its own camera: the "live frame" of a stored node.
std::vector<LiveFeature> features_of(const NewNode& n, const MonoCamera& cam) {
  std::vector<LiveFeature> f;
  for (const MapLandmark& l : n.landmarks) {
    const Eigen::Vector3d p = cam.T_camera_vehicle * (l.X.head<3>().cast<double>() / double(l.X.w()));
    Eigen::Vector2d uv;
    if (l.X.w() == 0 || !project_to_image(cam, p, uv)) continue;
    f.push_back({uv.cast<float>(), l.type, l.descriptor});
  }
  return f;
}

double angle_deg(const Eigen::Isometry3d& T) { return Eigen::AngleAxisd(T.linear()).angle() * 180 / M_PI; }

}  // namespace

Result find_closures(const MapDb& db, const GraphArrays& g, const std::vector<NewNode>& nodes, const MonoCamera& cam,
                     int width, int height, const ClosureConfig& cfg, std::vector<Closure>& out, ClosureStats& stats,
                     const ClosureSeed* seed) {
  out.clear();
  stats = ClosureStats{};
  if (g.node_ids.empty()) return {};
  std::size_t max_lm = 1;
  for (const NewNode& n : nodes) max_lm = std::max(max_lm, n.landmarks.size());
  std::map<std::int64_t, std::vector<MapLandmark>> cache;  // map nodes read so far
  const auto landmarks_of = [&](std::uint32_t index, const std::vector<MapLandmark>*& lms) -> Result {
    auto it = cache.find(g.node_ids[index]);
    if (it == cache.end()) {
      std::vector<MapLandmark> v;
      if (auto r = db.landmarks(g.node_ids[index], v); !r) return r;
      it = cache.emplace(g.node_ids[index], std::move(v)).first;
    }
    lms = &it->second;
    return {};
  };
  // Largest map node bounds the matcher's capacity.
  for (std::uint32_t i = 0; i < g.node_ids.size(); ++i) {
    const std::vector<MapLandmark>* l = nullptr;
    if (auto r = landmarks_of(i, l); !r) return r;
    max_lm = std::max(max_lm, l->size());
  }
  NodeMatcher matcher(cam, width, height, int(max_lm), int(max_lm));
  GraphSearch search(std::uint32_t(std::min<std::size_t>(g.node_ids.size(), 1 << 16)));
  BoundedVector<NodePose> region(1 << 14);
  const GraphView view = g.view();

  bool anchored = false;
  std::uint32_t anchor = 0;                                      // map node index
  Eigen::Isometry3d T_anchor_live = Eigen::Isometry3d::Identity();  // new node in the anchor's frame
  double since_closure = 0;
  int since_sweep = cfg.global_every;  // sweep at the first node
  if (seed) {
    const auto at = std::find(g.node_ids.begin(), g.node_ids.end(), seed->node);
    if (at == g.node_ids.end()) return Result::error("closure seed: node " + std::to_string(seed->node) + " is not in the map");
    anchored = true;
    anchor = std::uint32_t(at - g.node_ids.begin());
    T_anchor_live = seed->T_node_first;
  }
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    if (i > 0) {
      T_anchor_live = T_anchor_live * nodes[i].T_prev_this;
      since_closure += nodes[i].T_prev_this.translation().norm();
    }
    if (anchored && since_closure > cfg.reacquire_after_m) anchored = false;
    const std::vector<LiveFeature> live = features_of(nodes[i], cam);
    ++stats.tried_nodes;
    NodeMatch best;
    std::uint32_t best_node = 0;
    bool found = false, global = false;
    const auto consider = [&](std::uint32_t c, const Eigen::Isometry3d* prior, int min_inliers) -> Result {
      const std::vector<MapLandmark>* lms = nullptr;
      if (auto r = landmarks_of(c, lms); !r) return r;
      ++stats.attempts;
      const NodeMatch m = matcher.match(live.data(), int(live.size()), lms->data(), int(lms->size()), prior, cfg.match,
                                        std::uint64_t(i) * 1000003u + c);
      if (!m.ok() || m.inliers < min_inliers) return {};
      if (prior) {
        const Eigen::Isometry3d d = prior->inverse() * m.T_live_node;
        if (d.translation().norm() > cfg.max_prior_disagreement_m || angle_deg(d) > cfg.max_prior_disagreement_deg) return {};
      }
      if (!found || m.inliers > best.inliers) best = m, best_node = c, found = true;
      return {};
    };
    if (anchored) {
      search.nodes_within(view, anchor, T_anchor_live.inverse(), cfg.search_radius_m, region);
      std::vector<std::pair<double, std::uint32_t>> order;
      for (const NodePose& np : region) order.push_back({np.T_robot_node.translation().norm(), std::uint32_t(&np - region.begin())});
      std::sort(order.begin(), order.end());
      for (std::size_t k = 0; k < order.size() && int(k) < cfg.max_candidates; ++k) {
        const NodePose& np = region[order[k].second];
        if (auto r = consider(np.node, &np.T_robot_node, cfg.match.min_inliers); !r) return r;
      }
    } else if (++since_sweep >= cfg.global_every) {
      since_sweep = 0;
      ++stats.global_sweeps;
      global = true;
      for (std::uint32_t c = 0; c < g.node_ids.size(); ++c)
        if (auto r = consider(c, nullptr, cfg.global_min_inliers); !r) return r;
    }
    if (!found) continue;
    Closure cl;
    cl.src = nodes[i].id;
    cl.dst = g.node_ids[best_node];
    cl.T_src_dst = best.T_live_node;
    cl.covariance = best.covariance;
    cl.inliers = best.inliers;
    cl.global = global;
    out.push_back(cl);
    ++stats.closures;
    anchored = true;
    anchor = best_node;
    T_anchor_live = best.T_live_node.inverse();
    since_closure = 0;
  }
  return {};
}

}  // namespace dub4::mapstore
