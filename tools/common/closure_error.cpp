#include "tools/common/closure_error.h"

#include <algorithm>
#include <cmath>

#include "hal/log/stereo_log.h"

namespace dub4::host {

mapstore::Result closure_errors(const mapstore::MapDb& db, const std::map<std::int64_t, std::string>& logs,
                                std::int64_t from_experience, std::vector<ClosureError>& out) {
  out.clear();
  std::map<std::int64_t, std::map<long, Eigen::Isometry3d>> truth;  // experience -> time (us) -> T_world_vehicle
  for (const auto& [experience, dir] : logs) {
    hal::StereoLogReader log;
    if (auto st = hal::StereoLogReader::open(dir, log); !st) return mapstore::Result::error(st.message);
    if (!log.has_ground_truth()) return mapstore::Result::error(dir + ": no groundtruth.txt to score against");
    auto& t = truth[experience];
    for (int i = 0; i < log.frame_count(); ++i) t[std::lround(log.time(i) * 1e6)] = log.ground_truth(i);
  }
  std::vector<mapstore::NodeInfo> nodes;
  mapstore::GraphArrays g;
  if (auto r = db.nodes(nodes); !r) return r;
  if (auto r = db.load_graph(g); !r) return r;
  std::map<std::int64_t, mapstore::NodeInfo> by_id;
  for (const auto& n : nodes) by_id[n.id] = n;
  const auto pose = [&](const mapstore::NodeInfo& n, Eigen::Isometry3d& T) -> mapstore::Result {
    const auto& t = truth.at(n.experience);
    const auto it = t.find(std::lround(n.timestamp * 1e6));
    if (it == t.end())
      return mapstore::Result::error("node " + std::to_string(n.id) + ": timestamp " + std::to_string(n.timestamp) +
                                     " is no frame of " + logs.at(n.experience));
    T = it->second;
    return {};
  };
  for (std::uint32_t i = 0; i < g.node_ids.size(); ++i)
    for (std::uint32_t k = g.offsets[i]; k < g.offsets[i + 1]; ++k) {
      const GraphEdge& e = g.edges[k];
      if (e.kind != EdgeKind::LoopClosure) continue;
      const mapstore::NodeInfo& s = by_id.at(g.node_ids[i]);
      const mapstore::NodeInfo& d = by_id.at(g.node_ids[e.to]);
      // Each edge is stored both ways: score it once, from the experience asked for (else from the later node).
      if (from_experience ? s.experience != from_experience : s.id < d.id) continue;
      if (!truth.count(s.experience) || !truth.count(d.experience)) continue;
      Eigen::Isometry3d Ts, Td;
      if (auto r = pose(s, Ts); !r) return r;
      if (auto r = pose(d, Td); !r) return r;
      const Eigen::Isometry3d err = (Ts.inverse() * Td).inverse() * e.transform();
      out.push_back({s.id, d.id, s.experience, d.experience, err.translation().norm(),
                     Eigen::AngleAxisd(err.linear()).angle() * 180 / M_PI});
    }
  return {};
}

ErrorSummary summarise(const std::vector<ClosureError>& errors) {
  ErrorSummary s;
  s.count = int(errors.size());
  if (errors.empty()) return s;
  std::vector<double> t, r;
  for (const auto& e : errors) t.push_back(e.translation_m), r.push_back(e.rotation_deg);
  std::sort(t.begin(), t.end());
  std::sort(r.begin(), r.end());
  const auto at = [](const std::vector<double>& v, double q) { return v[std::size_t(q * double(v.size() - 1) + 0.5)]; };
  s.median_m = at(t, 0.5), s.p95_m = at(t, 0.95), s.max_m = t.back();
  s.median_deg = at(r, 0.5), s.max_deg = r.back();
  return s;
}

}  // namespace dub4::host
