#include "tools/common/map_builder.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <ctime>

#include "hal/camera/rectifying_source.h"
#include "mapstore/closure_finder.h"
#include "tools/common/png_io.h"

namespace dub4::host {

std::string hex64(std::uint64_t v) {
  char b[17];
  std::snprintf(b, sizeof b, "%016llx", (unsigned long long)v);
  return b;
}

mapstore::Result check_calibration(mapstore::MapDb& db, const StereoCalib& c, const std::string& log) {
  std::string stored;
  if (auto r = db.get_meta("calib_hash", stored); !r) return r;
  const std::string mine = hex64(calib_hash(c));
  if (stored.empty()) {
    char desc[256];
    std::snprintf(desc, sizeof desc, "%dx%d fx %.4f fy %.4f cx %.4f cy %.4f baseline %.6f", c.width, c.height, c.fx, c.fy,
                  c.cx, c.cy, c.baseline);
    if (auto r = db.set_meta("calib_hash", mine); !r) return r;
    if (auto r = db.set_meta("calibration", desc); !r) return r;
    return db.set_meta("creator", "dub4-map");
  }
  if (stored != mine) {
    std::string desc;
    db.get_meta("calibration", desc);
    return mapstore::Result::error(log + ": calibration mismatch: the map was built with another camera (" + desc +
                                   ", hash " + stored + "; this log " + mine + ")");
  }
  return {};
}

std::vector<MapLandmark> frame_landmarks(const CueFrameView& f) {
  std::vector<MapLandmark> out;
  for_each_node_landmark(f, [&out](const MapLandmark& l) {
    out.push_back(l);
    return true;
  });
  return out;
}

mapstore::Result build_experience(mapstore::MapDb& db, const std::string& dir, const PngDecoder* png,
                                  const Progress& progress, BuildSummary& sum, const BuildConfig& config) {
  sum = BuildSummary{};
  hal::RectifyingSource src;
  if (auto st = hal::RectifyingSource::open(dir, src, png); !st) return mapstore::Result::error(st.message);
  const StereoCalib& c = src.calib();
  const int ch = src.channels();
  std::vector<std::uint8_t> l(std::size_t(c.width) * c.height * ch), r(l.size());
  VisualOdometry vo(c, config.vo);
  PointCues cues(c, config.cues, ch);
  mapstore::GraphArrays before;  // the map this experience joins: closure candidates
  if (auto res = db.load_graph(before); !res) return res;
  const std::string uuid = dir + "@" + std::to_string(::getpid()) + "-" + std::to_string(std::time(nullptr));
  const auto fail = [&db](mapstore::Result res) {
    db.rollback();
    return res;
  };
  if (auto res = db.begin_experience(uuid, src.log().meta().condition, dir, sum.experience); !res) return fail(res);
  if (auto res = check_calibration(db, c, dir); !res) return fail(res);
  Eigen::Isometry3d T_node_k = Eigen::Isometry3d::Identity();  // live frame in the last node's frame
  Eigen::Matrix<double, 6, 6> cov = Eigen::Matrix<double, 6, 6>::Zero();
  std::vector<mapstore::NewNode> nodes;
  std::vector<Eigen::Isometry3d> T_exp_frame;  // every frame's pose along the experience (patch mining)
  std::vector<StageNode> stage_nodes;
  Eigen::Isometry3d T_exp_k = Eigen::Isometry3d::Identity();
  for (int i = 0; i < src.frame_count(); ++i) {
    const ImageU8 lv = make_view(l.data(), c.width, c.height, ch), rv = make_view(r.data(), c.width, c.height, ch);
    if (auto st = src.read_frame(i, lv, rv); !st) return fail(mapstore::Result::error(st.message));
    const VoResult v = vo.process(as_const(lv), as_const(rv), std::uint64_t(i));
    sum.frames = i + 1;
    if (i > 0 && v.status != VoStatus::Ok) ++sum.vo_failures;
    if (v.status == VoStatus::Ok) {
      T_node_k = T_node_k * v.T_k_km1.inverse();
      T_exp_k = T_exp_k * v.T_k_km1.inverse();
      cov += v.covariance;  // first-order: per-frame uncertainties add along the chain
    }
    T_exp_frame.push_back(T_exp_k);
    if (progress && (i % 16 == 0 || i + 1 == src.frame_count())) progress("odometry", i + 1, src.frame_count());
    if (!v.new_node) continue;
    mapstore::NewNode n;
    mapstore::Result res = db.add_node(sum.experience, int(nodes.size()), src.log().time(i), n.id);
    if (res && !nodes.empty()) res = db.add_edge(nodes.back().id, n.id, EdgeKind::Odometry, T_node_k, cov);
    if (res) {
      cues.extract(as_const(lv), as_const(rv), vo.last_frame());
      n.landmarks = frame_landmarks(cues.view());
      res = db.put_landmarks(n.id, n.landmarks);
    }
    if (!res) return fail(res);
    n.T_prev_this = nodes.empty() ? Eigen::Isometry3d::Identity() : T_node_k;
    stage_nodes.push_back({n.id, i, T_exp_k});
    nodes.push_back(std::move(n));
    T_node_k = Eigen::Isometry3d::Identity();
    cov.setZero();
  }
  sum.nodes = int(nodes.size());
  {
    const int pairs = std::max(sum.frames - 1, 0), tracked = pairs - sum.vo_failures;
    if (sum.nodes < config.min_nodes || double(tracked) < config.min_tracked_fraction * pairs) {
      char need[96];
      std::snprintf(need, sizeof need, "at least %d nodes and %.0f%% of its frame pairs tracked", config.min_nodes,
                    100.0 * config.min_tracked_fraction);
      return fail(mapstore::Result::error(dir + ": VO failed on " + std::to_string(sum.vo_failures) + " of " +
                                          std::to_string(pairs) + " frame pairs and gave " + std::to_string(sum.nodes) +
                                          (sum.nodes == 1 ? " node" : " nodes") + "; an experience needs " + need +
                                          " (--min-nodes, --min-tracked)"));
    }
  }
  if (config.patches)
    if (auto res = mine_patches(db, src, T_exp_frame, stage_nodes, config.patch, progress, sum.patches); !res)
      return fail(res);
  if (config.closures)
    if (auto res = add_closures(db, before, nodes, c, sum); !res) return fail(res);
  if (auto res = db.commit_experience(); !res) return res;
  sum.nodes = int(nodes.size());
  return {};
}

mapstore::Result add_closures(mapstore::MapDb& db, const mapstore::GraphArrays& before,
                              const std::vector<mapstore::NewNode>& nodes, const StereoCalib& c, BuildSummary& sum) {
  std::vector<mapstore::Closure> closures;
  mapstore::ClosureStats stats;
  if (auto res = mapstore::find_closures(db, before, nodes, left_camera(c), c.width, c.height, mapstore::ClosureConfig{},
                                         closures, stats);
      !res)
    return res;
  for (const auto& cl : closures)
    if (auto res = db.add_edge(cl.src, cl.dst, EdgeKind::LoopClosure, cl.T_src_dst, cl.covariance); !res) return res;
  sum.closures = int(closures.size());
  sum.match_attempts = stats.attempts;
  sum.global_sweeps = stats.global_sweeps;
  return {};
}

}  // namespace dub4::host
