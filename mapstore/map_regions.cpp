#include "mapstore/map_regions.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <map>
#include <tuple>

namespace dub4::mapstore {

Result map_regions(const MapDb& db, const RegionConfig& cfg, std::vector<MapRegion>& out) {
  out.clear();
  if (!(cfg.tile_m > 0) || !std::isfinite(cfg.tile_m) || !(cfg.margin_m >= 0) || !std::isfinite(cfg.margin_m) ||
      cfg.margin_m >= cfg.tile_m)
    return Result::error("regions: the tile must be positive and finite, the margin in [0, tile)");
  GraphArrays g;
  if (auto r = db.load_graph(g); !r) return r;
  const std::size_t n = g.node_ids.size();
  std::vector<int> component(n, -1);
  std::vector<Eigen::Vector2d> xy(n, Eigen::Vector2d::Zero());
  std::vector<Eigen::Isometry3d> pose(n, Eigen::Isometry3d::Identity());
  int components = 0;
  for (std::size_t root = 0; root < n; ++root) {  // node_ids ascend: each component's first node is its root
    if (component[root] >= 0) continue;
    component[root] = components;
    std::deque<std::uint32_t> queue{std::uint32_t(root)};
    while (!queue.empty()) {
      const std::uint32_t a = queue.front();
      queue.pop_front();
      for (std::uint32_t k = g.offsets[a]; k < g.offsets[a + 1]; ++k) {
        const GraphEdge& e = g.edges[k];
        if (component[e.to] >= 0) continue;
        component[e.to] = components;
        pose[e.to] = pose[a] * e.transform();
        queue.push_back(e.to);
      }
    }
    ++components;
  }
  for (std::size_t i = 0; i < n; ++i) xy[i] = pose[i].translation().head<2>();
  std::map<std::tuple<int, int, int>, MapRegion> regions;
  const auto tile = [&](double v) { return int(std::floor(v / cfg.tile_m)); };
  for (std::size_t i = 0; i < n; ++i) {
    const int ix = tile(xy[i].x()), iy = tile(xy[i].y());
    MapRegion& r = regions[{component[i], ix, iy}];
    r.component = component[i], r.ix = ix, r.iy = iy;
    r.home.push_back(g.node_ids[i]);
  }
  for (auto& [key, r] : regions) {
    const double x0 = r.ix * cfg.tile_m - cfg.margin_m, x1 = (r.ix + 1) * cfg.tile_m + cfg.margin_m;
    const double y0 = r.iy * cfg.tile_m - cfg.margin_m, y1 = (r.iy + 1) * cfg.tile_m + cfg.margin_m;
    for (std::size_t i = 0; i < n; ++i)
      if (component[i] == r.component && xy[i].x() >= x0 && xy[i].x() < x1 && xy[i].y() >= y0 && xy[i].y() < y1)
        r.nodes.push_back(g.node_ids[i]);
    r.name = std::to_string(r.component) + "." + std::to_string(r.ix) + "." + std::to_string(r.iy);
    out.push_back(std::move(r));
  }
  return {};
}

}  // namespace dub4::mapstore
