#include "tools/common/fleet_stages.h"

#include <cstdio>
#include <map>
#include <memory>

#include "hal/camera/rectifying_source.h"
#include "tools/common/build_with_progress.h"
#include "tools/common/png_io.h"
#include "tools/common/progress.h"

namespace dub4::host {

namespace {

void remove_with_sidecars(const std::string& path) {
  for (const char* s : {"", "-wal", "-shm", "-journal"}) std::remove((path + s).c_str());
}

}  // namespace

mapstore::Result ingest_log(const std::string& log_dir, const std::string& part_path, const PngDecoder* png,
                            BuildSummary& summary, BuildConfig config) {
  config.closures = false;
  // One temporary name per part: a task killed half-way (SIGKILL: no cleanup) leaves it, and its retry
  // starts by removing it. One writer per part is the stage's contract (one array task per log).
  const std::string tmp = part_path + ".tmp";
  remove_with_sidecars(tmp);
  {
    mapstore::MapDb db;
    mapstore::Result r = db.open(tmp, true);
    if (r) r = build_experience_with_progress(db, log_dir, png, summary, config);
    if (!r) {
      db.rollback();
      remove_with_sidecars(tmp);
      return r;
    }
  }  // closed: SQLite checkpoints the WAL into the file and removes it
  for (const char* s : {"-wal", "-shm", "-journal"}) std::remove((part_path + s).c_str());  // a stale one must not apply to the new file
  if (std::rename(tmp.c_str(), part_path.c_str()) != 0) {
    remove_with_sidecars(tmp);
    return mapstore::Result::error(part_path + ": cannot rename the finished part into place");
  }
  return {};
}

namespace {

mapstore::Result close_experience(mapstore::MapDb& host, const mapstore::MapDb& part, const std::string& part_path,
                                  const mapstore::ExperienceInfo& e, const std::vector<mapstore::NodeInfo>& part_nodes,
                                  const std::vector<mapstore::EdgeRecord>& part_edges, const PngDecoder* png,
                                  CloseSummary& sum) {
  hal::RectifyingSource src;
  if (auto st = hal::RectifyingSource::open(e.source, src, png); !st)
    return mapstore::Result::error(part_path + ": experience " + std::to_string(e.id) + ": its log " + e.source +
                                   ": " + st.message);
  const StereoCalib& calib = src.calib();
  mapstore::GraphArrays before;
  if (auto r = host.load_graph(before); !r) return r;
  std::int64_t id = 0;
  const auto fail = [&host](mapstore::Result r) {
    host.rollback();
    return r;
  };
  if (auto r = host.begin_experience(e.uuid, e.conditions, e.source, id); !r) return fail(r);
  if (auto r = check_calibration(host, calib, e.source); !r) return fail(r);
  std::map<std::int64_t, std::int64_t> host_id;  // part node id -> host node id
  std::vector<mapstore::NewNode> nodes;
  for (const mapstore::NodeInfo& n : part_nodes) {
    if (n.experience != e.id) continue;
    mapstore::NewNode nn;
    if (auto r = host.add_node(id, n.sequence, n.timestamp, nn.id); !r) return fail(r);
    if (auto r = part.landmarks(n.id, nn.landmarks); !r) return fail(r);
    if (auto r = host.put_landmarks(nn.id, nn.landmarks); !r) return fail(r);
    host_id[n.id] = nn.id;
    nodes.push_back(std::move(nn));
  }
  // Odometry edges in the part's order; each joins node i-1 to node i of this experience.
  std::size_t next = 1;
  for (const mapstore::EdgeRecord& ed : part_edges) {
    const auto s = host_id.find(ed.src), d = host_id.find(ed.dst);
    if (s == host_id.end() && d == host_id.end()) continue;  // another experience's
    if (s == host_id.end() || d == host_id.end() || ed.kind != EdgeKind::Odometry || next >= nodes.size() ||
        nodes[next - 1].id != s->second || nodes[next].id != d->second)
      return fail(mapstore::Result::error(part_path + ": edge " + std::to_string(ed.id) +
                                          " is not the next odometry edge of its experience (not a part that "
                                          "dub4-map ingest wrote)"));
    if (auto r = host.add_edge(s->second, d->second, ed.kind, ed.T_src_dst, ed.covariance); !r) return fail(r);
    nodes[next].T_prev_this = ed.T_src_dst;
    ++next;
  }
  if (next != nodes.size() && !nodes.empty())
    return fail(mapstore::Result::error(part_path + ": experience " + std::to_string(e.id) + ": its odometry chain is broken"));
  // Patch banks, then each node's reference to its place, as the patch stage wrote them.
  for (const mapstore::NodeInfo& n : part_nodes) {
    if (n.experience != e.id) continue;
    std::vector<PatchLandmark> bank;
    if (auto r = part.patch_bank(n.id, bank); !r) return fail(r);
    if (!bank.empty())
      if (auto r = host.put_patch_bank(host_id[n.id], bank); !r) return fail(r);
  }
  for (const mapstore::NodeInfo& n : part_nodes) {
    if (n.experience != e.id) continue;
    std::int64_t place = 0;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    bool found = false;
    if (auto r = part.patch_ref(n.id, place, T, found); !r) return fail(r);
    if (!found) continue;
    const auto p = host_id.find(place);
    if (p == host_id.end())
      return fail(mapstore::Result::error(part_path + ": node " + std::to_string(n.id) + " refers to place " +
                                          std::to_string(place) + " of another experience"));
    if (auto r = host.put_patch_ref(host_id[n.id], p->second, T); !r) return fail(r);
  }
  BuildSummary b;
  if (auto r = add_closures(host, before, nodes, calib, b); !r) return fail(r);
  if (auto r = host.commit_experience(); !r) return r;
  ++sum.experiences;
  sum.nodes += int(nodes.size());
  sum.closures += b.closures;
  sum.match_attempts += b.match_attempts;
  sum.global_sweeps += b.global_sweeps;
  return {};
}

}  // namespace

mapstore::Result close_parts(mapstore::MapDb& host, const std::vector<std::string>& parts, const PngDecoder* png,
                             CloseSummary& sum) {
  sum = CloseSummary{};
  for (const std::string& path : parts) {
    mapstore::MapDb part;
    if (auto r = part.open_read_only(path); !r) return r;
    std::vector<mapstore::ExperienceInfo> exps, in_host;
    std::vector<mapstore::NodeInfo> nodes;
    std::vector<mapstore::EdgeRecord> edges;
    if (auto r = part.experiences(exps); !r) return r;
    if (auto r = part.nodes(nodes); !r) return r;
    if (auto r = part.edges(edges); !r) return r;
    if (auto r = host.experiences(in_host); !r) return r;
    for (const mapstore::ExperienceInfo& e : exps) {
      bool present = false;
      for (const auto& h : in_host) present = present || h.uuid == e.uuid;
      if (present) {
        ++sum.skipped;
        continue;
      }
      Heartbeat beat("close " + path + ": loop closures");
      const int before = sum.closures;
      const mapstore::Result r = close_experience(host, part, path, e, nodes, edges, png, sum);
      beat.stop(r ? std::to_string(sum.closures - before) + " closures" : "failed");
      if (!r) return r;
    }
  }
  return {};
}

}  // namespace dub4::host
