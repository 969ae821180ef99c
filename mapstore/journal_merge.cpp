#include "mapstore/journal_merge.h"

#include <sqlite3.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <map>
#include <utility>
#include <vector>

namespace dub4::mapstore {
namespace {

struct Link {
  bool present = false;
  std::uint32_t experience = 0, sequence = 0;  // the map node, as the pod's bundle named it
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  Eigen::Matrix<double, 6, 6> covariance = unrecorded_link_covariance();  // versions 1 and 2 have none
};

struct Node {
  std::int64_t id = 0;
  double time = 0;
  std::vector<StoredLandmark> landmarks;
  bool has_odometry = false;
  std::int64_t odometry_src = 0;
  Eigen::Isometry3d T_prev_this = Eigen::Isometry3d::Identity();
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
};

struct Experience {
  std::int64_t id = 0;
  double started = 0;
  std::string condition;
  std::vector<Node> nodes;
  Link anchor, resume;
};

// A node as a journal path edge names it: a map node (bundle experience index, sequence) or one of the
// journal's own (experiences.id, sequence).
struct Ref {
  bool journal = false;
  std::uint32_t experience = 0, sequence = 0;
  bool operator==(const Ref&) const = default;
};

struct PathEdge {
  Ref src, dst;
  double time;
};

struct Journal {
  int version = 0;
  std::string uuid, pod_id, calib_hash, created, calibration;
  std::uint64_t map_revision = 0;
  std::vector<Experience> experiences;
  std::vector<PathEdge> path;
};

struct Db {
  sqlite3* db = nullptr;
  ~Db() { sqlite3_close(db); }
};
struct Stmt {
  sqlite3_stmt* s = nullptr;
  int rc = SQLITE_OK;
  Stmt(sqlite3* db, const char* sql) { rc = sqlite3_prepare_v2(db, sql, -1, &s, nullptr); }
  ~Stmt() { sqlite3_finalize(s); }
  bool row() { return s && (rc = sqlite3_step(s)) == SQLITE_ROW; }
  bool done() const { return rc == SQLITE_DONE; }
};

std::string text(sqlite3_stmt* s, int col) {
  const unsigned char* t = sqlite3_column_text(s, col);
  return t ? reinterpret_cast<const char*>(t) : "";
}

// A 3x4 row-major [R | t] that really is a rigid transform.
bool read_transform(sqlite3_stmt* s, int col, Eigen::Isometry3d& T) {
  if (sqlite3_column_bytes(s, col) != 96) return false;
  double v[12];
  std::memcpy(v, sqlite3_column_blob(s, col), sizeof v);
  T.setIdentity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) {
      if (!std::isfinite(v[r * 4 + c])) return false;
      T.matrix()(r, c) = v[r * 4 + c];
    }
  return (T.linear().transpose() * T.linear() - Eigen::Matrix3d::Identity()).norm() < 1e-6;
}

bool read_covariance(sqlite3_stmt* s, int col, Eigen::Matrix<double, 6, 6>& C) {
  if (sqlite3_column_bytes(s, col) != 288) return false;
  double v[36];
  std::memcpy(v, sqlite3_column_blob(s, col), sizeof v);
  for (int i = 0; i < 36; ++i) {
    if (!std::isfinite(v[i])) return false;
    C(i / 6, i % 6) = v[i];
  }
  return true;
}

// journal_meta's "calibration" (firmware/journal/journal_writer.cpp): width height fx fy cx cy baseline
// and T_vehicle_camera's 3x4 [R | t], row-major, in full precision.
bool parse_calibration(const std::string& text, StereoCalib& c) {
  double v[19];
  const char* p = text.c_str();
  for (double& x : v) {
    char* end = nullptr;
    x = std::strtod(p, &end);
    if (end == p || !std::isfinite(x)) return false;
    p = end;
  }
  while (*p == ' ') ++p;
  if (*p) return false;
  c = StereoCalib{};
  c.width = int(v[0]), c.height = int(v[1]);
  c.fx = v[2], c.fy = v[3], c.cx = v[4], c.cy = v[5], c.baseline = v[6];
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 4; ++k) c.T_vehicle_camera.matrix()(r, k) = v[7 + 4 * r + k];
  return double(c.width) == v[0] && double(c.height) == v[1] && c.width > 0 && c.height > 0 && c.fx > 0 && c.fy > 0;
}

std::string now_utc() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char b[32];
  std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return b;
}

MergeReport& fail(MergeReport& r, MergeError e, const std::string& message) {
  r.error = e;
  r.message = message;
  return r;
}

// SQLite's own verdict on a file it cannot read: someone else's file, or a damaged journal.
MergeError sqlite_error_kind(int rc) {
  return (rc & 0xFF) == SQLITE_CORRUPT ? MergeError::Corrupt : MergeError::NotAJournal;
}

bool read_meta(sqlite3* db, const std::string& path, Journal& j, MergeReport& r) {
  {
    Stmt v(db, "PRAGMA user_version");
    if (!v.row()) {
      fail(r, sqlite_error_kind(v.rc), path + ": not a dub4 journal (" + sqlite3_errmsg(db) + ")");
      return false;
    }
    Stmt meta(db, "SELECT key, value FROM journal_meta");
    if (!meta.s) {
      fail(r, sqlite_error_kind(meta.rc), path + ": not a dub4 journal (no journal_meta table)");
      return false;
    }
    std::string format, revision;
    while (meta.row()) {
      const std::string key = text(meta.s, 0), value = text(meta.s, 1);
      if (key == "format") format = value;
      else if (key == "uuid") j.uuid = value;
      else if (key == "pod_id") j.pod_id = value;
      else if (key == "calib_hash") j.calib_hash = value;
      else if (key == "map_revision") revision = value;
      else if (key == "created") j.created = value;
      else if (key == "calibration") j.calibration = value;
    }
    if (!meta.done()) {  // a step that failed part way would read as missing keys
      fail(r, sqlite_error_kind(meta.rc), path + ": journal_meta: " + sqlite3_errmsg(db));
      return false;
    }
    if (format != kJournalFormat) {
      fail(r, MergeError::NotAJournal, path + ": not a dub4 journal (format '" + format + "')");
      return false;
    }
    j.version = sqlite3_column_int(v.s, 0);
    if (j.version < kJournalOldestSchemaVersion || j.version > kJournalSchemaVersion) {
      fail(r, MergeError::Version, path + ": journal schema version " + std::to_string(j.version) + ", this build reads " +
                                       std::to_string(kJournalOldestSchemaVersion) + " to " +
                                       std::to_string(kJournalSchemaVersion));
      return false;
    }
    char* end = nullptr;
    j.map_revision = std::strtoull(revision.c_str(), &end, 10);
    if (j.uuid.empty() || j.calib_hash.empty() || revision.empty() || *end) {
      fail(r, MergeError::Corrupt, path + ": journal metadata incomplete (uuid, calib_hash, map_revision)");
      return false;
    }
  }
  Stmt check(db, "PRAGMA integrity_check");
  if (!check.row() || text(check.s, 0) != "ok") {
    fail(r, MergeError::Corrupt, path + ": journal fails SQLite's integrity check (" +
                                     (check.s ? text(check.s, 0) : std::string(sqlite3_errmsg(db))) + ")");
    return false;
  }
  return true;
}

bool read_content(sqlite3* db, const std::string& path, Journal& j, MergeReport& r) {
  const auto corrupt = [&](const std::string& what) {
    fail(r, MergeError::Corrupt, path + ": " + what);
    return false;
  };
  std::map<std::int64_t, std::size_t> experience_at;
  std::map<std::int64_t, std::pair<std::size_t, std::size_t>> node_at;  // journal node id -> (experience, position)
  {
    Stmt st(db, "SELECT id, started, condition FROM experiences ORDER BY id");
    while (st.row()) {
      experience_at[sqlite3_column_int64(st.s, 0)] = j.experiences.size();
      j.experiences.push_back({sqlite3_column_int64(st.s, 0), sqlite3_column_double(st.s, 1), text(st.s, 2), {}, {}, {}});
    }
    if (!st.done()) return corrupt(std::string("experiences: ") + sqlite3_errmsg(db));
  }
  {
    Stmt st(db, "SELECT id, experience, sequence, timestamp, landmarks FROM nodes ORDER BY experience, sequence");
    while (st.row()) {
      const std::int64_t id = sqlite3_column_int64(st.s, 0);
      const auto e = experience_at.find(sqlite3_column_int64(st.s, 1));
      if (e == experience_at.end()) return corrupt("node " + std::to_string(id) + " has no experience");
      Experience& x = j.experiences[e->second];
      if (sqlite3_column_int64(st.s, 2) != std::int64_t(x.nodes.size()))
        return corrupt("experience " + std::to_string(x.id) + ": node sequence has a gap at " + std::to_string(x.nodes.size()));
      Node n;
      n.id = id;
      n.time = sqlite3_column_double(st.s, 3);
      const std::string err = decode_landmarks(static_cast<const std::uint8_t*>(sqlite3_column_blob(st.s, 4)),
                                               std::size_t(sqlite3_column_bytes(st.s, 4)), n.landmarks);
      if (!err.empty()) return corrupt("node " + std::to_string(id) + ": " + err);
      node_at[id] = {e->second, x.nodes.size()};
      x.nodes.push_back(std::move(n));
    }
    if (!st.done()) return corrupt(std::string("nodes: ") + sqlite3_errmsg(db));
  }
  {
    Stmt st(db, "SELECT src, dst, transform, covariance FROM odometry");
    while (st.row()) {
      const auto d = node_at.find(sqlite3_column_int64(st.s, 1));
      if (d == node_at.end()) return corrupt("odometry edge to a missing node");
      Node& n = j.experiences[d->second.first].nodes[d->second.second];
      n.has_odometry = true;
      n.odometry_src = sqlite3_column_int64(st.s, 0);
      if (!read_transform(st.s, 2, n.T_prev_this) || !read_covariance(st.s, 3, n.covariance))
        return corrupt("odometry edge to node " + std::to_string(n.id) + ": bad transform or covariance");
      // The host map's edge checks (edge_fault), before anything is written: add_edge would refuse it
      // part way through the merge.
      if (const char* why = edge_fault(n.T_prev_this, n.covariance))
        return corrupt("odometry edge to node " + std::to_string(n.id) + ": " + why);
    }
    if (!st.done()) return corrupt(std::string("odometry: ") + sqlite3_errmsg(db));
  }
  {
    Stmt st(db, j.version >= 3 ? "SELECT experience, kind, map_experience, map_sequence, transform, covariance FROM links"
                               : "SELECT experience, kind, map_experience, map_sequence, transform FROM links");
    while (st.row()) {
      const auto e = experience_at.find(sqlite3_column_int64(st.s, 0));
      const std::string kind = text(st.s, 1);
      if (e == experience_at.end() || (kind != "anchor" && kind != "resume")) return corrupt("link of unknown experience or kind");
      Link& l = kind == "anchor" ? j.experiences[e->second].anchor : j.experiences[e->second].resume;
      l.present = true;
      l.experience = std::uint32_t(sqlite3_column_int64(st.s, 2));
      l.sequence = std::uint32_t(sqlite3_column_int64(st.s, 3));
      if (!read_transform(st.s, 4, l.T)) return corrupt(kind + " link of experience " + std::to_string(e->first) + ": bad transform");
      if (j.version >= 3 && !read_covariance(st.s, 5, l.covariance))
        return corrupt(kind + " link of experience " + std::to_string(e->first) + ": bad covariance");
      if (const char* why = edge_fault(l.T, l.covariance))
        return corrupt(kind + " link of experience " + std::to_string(e->first) + ": " + why);
    }
    if (!st.done()) return corrupt(std::string("links: ") + sqlite3_errmsg(db));
  }
  // Each experience is one chain: node k's odometry edge comes from node k-1, and it leaves an anchor.
  for (const Experience& x : j.experiences) {
    if (x.nodes.empty() || !x.anchor.present)
      return corrupt("experience " + std::to_string(x.id) + " has no nodes or no anchor link");
    for (std::size_t k = 0; k < x.nodes.size(); ++k)
      if (x.nodes[k].has_odometry != (k > 0) || (k > 0 && x.nodes[k].odometry_src != x.nodes[k - 1].id))
        return corrupt("experience " + std::to_string(x.id) + ": odometry chain broken at node " + std::to_string(k));
  }
  // Version 1 path edges name map nodes only.
  Stmt st(db, j.version >= 2 ? "SELECT src_kind, src_experience, src_sequence, dst_kind, dst_experience, dst_sequence, "
                               "timestamp FROM path_edges ORDER BY id"
                             : "SELECT 'map', src_experience, src_sequence, 'map', dst_experience, dst_sequence, "
                               "timestamp FROM path_edges ORDER BY id");
  const auto ref = [&](int col, Ref& out) {
    const std::string kind = text(st.s, col);
    out = {kind == "journal", std::uint32_t(sqlite3_column_int64(st.s, col + 1)), std::uint32_t(sqlite3_column_int64(st.s, col + 2))};
    if (kind != "map" && !out.journal) return corrupt("path edge " + std::to_string(j.path.size()) + ": node kind '" + kind + "'");
    // A journal node of an experience the journal has must exist: the pod names only nodes it kept.
    // One of an experience it lacks is a write that failed (disk full); the merge skips it.
    const auto e = experience_at.find(out.experience);
    if (out.journal && e != experience_at.end() && out.sequence >= j.experiences[e->second].nodes.size())
      return corrupt("path edge " + std::to_string(j.path.size()) + " names node " + std::to_string(out.sequence) +
                     " of journal experience " + std::to_string(out.experience) + ", which has " +
                     std::to_string(j.experiences[e->second].nodes.size()));
    return true;
  };
  while (st.row()) {
    PathEdge e{};
    if (!ref(0, e.src) || !ref(3, e.dst)) return false;
    e.time = sqlite3_column_double(st.s, 6);
    j.path.push_back(e);
  }
  if (!st.done()) return corrupt(std::string("path edges: ") + sqlite3_errmsg(db));
  return true;
}

// Host node ids by (experience index, sequence): the index counts experiences in id order, as the
// bundle the pod drove with numbered them.
struct HostNodes {
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::int64_t> by_ref;
  std::int64_t find(std::uint32_t experience, std::uint32_t sequence) const {
    const auto it = by_ref.find({experience, sequence});
    return it == by_ref.end() ? -1 : it->second;
  }
};

Result index_host(const MapDb& host, HostNodes& out, std::vector<ExperienceInfo>& exps) {
  std::vector<NodeInfo> nodes;
  if (auto r = host.experiences(exps); !r) return r;
  if (auto r = host.nodes(nodes); !r) return r;
  std::map<std::int64_t, std::uint32_t> index;
  for (std::size_t i = 0; i < exps.size(); ++i) index[exps[i].id] = std::uint32_t(i);
  for (const NodeInfo& n : nodes)
    if (const auto e = index.find(n.experience); e != index.end()) out.by_ref[{e->second, std::uint32_t(n.sequence)}] = n.id;
  return {};
}

// closures: along the experience, src the node's sequence, dst a host node (find_closures).
Result write_experience(MapDb& host, const Journal& j, const Experience& x, const std::string& uuid, std::int64_t anchor,
                        std::int64_t resume, const std::vector<Closure>& closures, std::vector<std::int64_t>& ids,
                        MergeReport& rep) {
  std::int64_t exp = 0, prev = -1;
  const std::string source = "pod " + j.pod_id + " journal " + j.uuid + " experience " + std::to_string(x.id);
  if (auto r = host.begin_experience(uuid, x.condition, source, exp); !r) return r;
  Result r;
  for (std::size_t k = 0; r && k < x.nodes.size(); ++k) {
    const Node& n = x.nodes[k];
    std::int64_t id = 0;
    r = host.add_node(exp, int(k), n.time, id);
    ids.push_back(id);
    if (r) r = host.put_landmarks(id, n.landmarks);
    if (r && k == 0) r = host.add_edge(anchor, id, EdgeKind::LoopClosure, x.anchor.T, x.anchor.covariance);
    if (r && k > 0) r = host.add_edge(prev, id, EdgeKind::Odometry, n.T_prev_this, n.covariance);
    prev = id;
  }
  if (r && resume >= 0) r = host.add_edge(prev, resume, EdgeKind::LoopClosure, x.resume.T, x.resume.covariance);
  for (std::size_t c = 0; r && c < closures.size(); ++c)
    r = host.add_edge(ids[std::size_t(closures[c].src)], closures[c].dst, EdgeKind::LoopClosure, closures[c].T_src_dst,
                      closures[c].covariance);
  if (r) r = host.commit_experience();
  if (!r) {
    host.rollback();
    return r;
  }
  ++rep.experiences;
  rep.nodes += int(x.nodes.size());
  rep.loop_closures += 1 + (resume >= 0) + int(closures.size());
  rep.closures_along += int(closures.size());
  for (const Node& n : x.nodes) rep.landmarks += (long long)n.landmarks.size();
  return {};
}

// The journal's path in host ids. Journal nodes are looked up in `made` (host node ids of each
// journal experience the map now has, by journal experience id). An edge naming a journal experience
// the journal lacks is skipped; a chain of skipped edges from written node A to written node B
// becomes one edge A -> B, as if the pod had abandoned that stretch.
std::vector<PathEdgeInfo> host_path(const Journal& j, const HostNodes& nodes,
                                    const std::map<std::uint32_t, std::vector<std::int64_t>>& made, MergeReport& rep) {
  const auto resolve = [&](const Ref& r) -> std::int64_t {
    if (!r.journal) return nodes.find(r.experience, r.sequence);
    const auto it = made.find(r.experience);
    return it == made.end() ? -1 : it->second[r.sequence];  // read_content checked the sequence
  };
  std::vector<PathEdgeInfo> out;
  std::int64_t gap_from = -1;  // the written node a run of skipped edges left, -1: none
  Ref gap_at;                  // the missing node that run has reached
  for (const PathEdge& e : j.path) {
    const std::int64_t a = resolve(e.src), b = resolve(e.dst);
    if (a >= 0 && b >= 0) {
      out.push_back({0, a, b, e.time});
      gap_from = -1;
      continue;
    }
    ++rep.path_edges_skipped;
    const bool continues = gap_from >= 0 && e.src == gap_at;
    if (a >= 0) {
      gap_from = a;
      gap_at = e.dst;
    } else if (continues && b < 0) {
      gap_at = e.dst;
    } else {
      if (continues && b != gap_from) {
        out.push_back({0, gap_from, b, e.time});
        ++rep.path_bridges;
      }
      gap_from = -1;
    }
  }
  return out;
}

}  // namespace

Eigen::Matrix<double, 6, 6> unrecorded_link_covariance() {
  Eigen::Matrix<double, 6, 6> C = Eigen::Matrix<double, 6, 6>::Zero();
  const double rad = M_PI / 180;
  C.diagonal() << 0.25 * 0.25, 0.25 * 0.25, 0.25 * 0.25, rad * rad, rad * rad, rad * rad;
  return C;
}

const char* merge_error_name(MergeError e) {
  switch (e) {
    case MergeError::None: return "ok";
    case MergeError::NotAJournal: return "not a journal";
    case MergeError::Version: return "journal version";
    case MergeError::Corrupt: return "corrupt journal";
    case MergeError::CalibrationMismatch: return "calibration mismatch";
    case MergeError::MapMismatch: return "map mismatch";
    case MergeError::AlreadyMerged: return "already merged";
    case MergeError::Write: return "map write failed";
  }
  return "?";
}

std::string merged_journal_key(const std::string& uuid) { return "merged_journal:" + uuid; }

MergeReport merge_journal(MapDb& host, const std::string& path, const MergeOptions& opt) {
  MergeReport rep;
  Journal j;
  {
    Db jdb;
    if (sqlite3_open_v2(path.c_str(), &jdb.db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK)
      return fail(rep, MergeError::NotAJournal, path + ": cannot open journal: " + (jdb.db ? sqlite3_errmsg(jdb.db) : "out of memory"));
    sqlite3_extended_result_codes(jdb.db, 1);
    if (!read_meta(jdb.db, path, j, rep)) return rep;
    rep.uuid = j.uuid;
    rep.pod_id = j.pod_id;
    rep.map_revision = j.map_revision;
    if (!read_content(jdb.db, path, j, rep)) return rep;
  }
  // Calibration, map and merge history, before a single write.
  std::string map_calib, merged;
  if (auto r = host.get_meta("calib_hash", map_calib); !r) return fail(rep, MergeError::Write, r.message);
  if (map_calib.empty() || std::strtoull(map_calib.c_str(), nullptr, 16) != std::strtoull(j.calib_hash.c_str(), nullptr, 16))
    return fail(rep, MergeError::CalibrationMismatch,
                path + ": journal recorded with calibration " + j.calib_hash + ", the map's is " +
                    (map_calib.empty() ? "not set" : map_calib) + ": nothing merged");
  if (auto r = host.get_meta(merged_journal_key(j.uuid), merged); !r) return fail(rep, MergeError::Write, r.message);
  if (!merged.empty())
    return fail(rep, MergeError::AlreadyMerged, path + ": journal " + j.uuid + " was already merged into this map (" + merged + ")");
  if (std::uint64_t(host.revision()) < j.map_revision)
    return fail(rep, MergeError::MapMismatch, path + ": journal recorded against map revision " + std::to_string(j.map_revision) +
                                                  ", newer than this map's " + std::to_string(host.revision()) + ": another map?");
  // The camera the journal's nodes were seen with, for loop closures along each new experience: the
  // pod's, as the journal recorded it, else the caller's; either must be the camera of calib_hash.
  StereoCalib calib;
  bool have_camera = false;
  if (!j.calibration.empty()) {
    if (!parse_calibration(j.calibration, calib))
      return fail(rep, MergeError::Corrupt, path + ": journal calibration unreadable ('" + j.calibration + "')");
    if (calib_hash(calib) != std::strtoull(j.calib_hash.c_str(), nullptr, 16))
      return fail(rep, MergeError::Corrupt, path + ": journal calibration does not hash to its calib_hash " + j.calib_hash);
    have_camera = true;
  } else if (opt.calibration) {
    if (calib_hash(*opt.calibration) != std::strtoull(j.calib_hash.c_str(), nullptr, 16))
      return fail(rep, MergeError::CalibrationMismatch, path + ": the calibration given is not the journal's (" +
                                                            j.calib_hash + "): nothing merged");
    calib = *opt.calibration;
    have_camera = true;
  }
  rep.closures_searched = have_camera && opt.find_closures;
  if (!have_camera && opt.find_closures)
    rep.closures_note = "no loop closures along new experiences: the journal has no calibration (schema " +
                        std::to_string(j.version) + "); give the camera's to find them";
  HostNodes nodes;
  std::vector<ExperienceInfo> exps;
  if (auto r = index_host(host, nodes, exps); !r) return fail(rep, MergeError::Write, r.message);
  const auto missing = [&](const char* what, std::uint32_t e, std::uint32_t s) {
    return fail(rep, MergeError::MapMismatch, path + ": " + what + " names map node (experience " + std::to_string(e) +
                                                  ", sequence " + std::to_string(s) + "), which this map does not have");
  };
  for (const PathEdge& e : j.path)
    for (const Ref& n : {e.src, e.dst})
      if (!n.journal && nodes.find(n.experience, n.sequence) < 0) return missing("a path edge", n.experience, n.sequence);
  std::vector<std::pair<std::int64_t, std::int64_t>> links;  // host anchor and resume node (-1: none)
  for (const Experience& x : j.experiences) {
    const std::int64_t a = nodes.find(x.anchor.experience, x.anchor.sequence);
    const std::int64_t b = x.resume.present ? nodes.find(x.resume.experience, x.resume.sequence) : -1;
    if (a < 0) return missing("an anchor link", x.anchor.experience, x.anchor.sequence);
    if (x.resume.present && b < 0) return missing("a resume link", x.resume.experience, x.resume.sequence);
    links.push_back({a, b});
  }
  // Writes. Host experience uuids are derived from the journal's, so a rerun after an interruption
  // recognises what it had committed (and finds its nodes for the path by index and sequence).
  std::map<std::uint32_t, std::vector<std::int64_t>> made;  // journal experience id -> its host node ids
  for (std::size_t i = 0; i < j.experiences.size(); ++i) {
    const Experience& x = j.experiences[i];
    const std::string uuid = j.uuid + "/" + std::to_string(x.id);
    std::vector<std::int64_t>& ids = made[std::uint32_t(x.id)];
    std::size_t present = exps.size();
    for (std::size_t e = 0; e < exps.size(); ++e)
      if (exps[e].uuid == uuid) present = e;
    if (present < exps.size()) {
      ++rep.already_present;
      for (std::size_t k = 0; k < x.nodes.size(); ++k) ids.push_back(nodes.find(std::uint32_t(present), std::uint32_t(k)));
      continue;
    }
    // Loop closures along it (thesis §4.3.3) against everything the map has before it, by the
    // builder's closure finder, seeded at its anchor. Found before its transaction opens.
    std::vector<Closure> closures;
    if (rep.closures_searched) {
      GraphArrays before;
      if (auto r = host.load_graph(before); !r) return fail(rep, MergeError::Write, r.message);
      std::vector<NewNode> along(x.nodes.size());
      for (std::size_t k = 0; k < x.nodes.size(); ++k) {
        along[k].id = std::int64_t(k);  // its sequence: host ids exist only once written
        along[k].landmarks = x.nodes[k].landmarks;
        if (k > 0) along[k].T_prev_this = x.nodes[k].T_prev_this;
      }
      const ClosureSeed seed{links[i].first, x.anchor.T};
      ClosureStats stats;
      if (auto r = find_closures(host, before, along, left_camera(calib), calib.width, calib.height, opt.closure, closures,
                                 stats, &seed);
          !r)
        return fail(rep, MergeError::Write, path + ": loop closures along experience " + std::to_string(x.id) + ": " + r.message);
      rep.closure_attempts += stats.attempts;
    }
    if (auto r = write_experience(host, j, x, uuid, links[i].first, links[i].second, closures, ids, rep); !r)
      return fail(rep, MergeError::Write, r.message + " (experiences before it are merged; run the merge again)");
  }
  const std::vector<PathEdgeInfo> path_edges = host_path(j, nodes, made, rep);
  const std::string path_name = "journal " + j.uuid + " (pod " + j.pod_id + ")";
  if (!path_edges.empty()) {
    if (auto r = host.path_id(path_name, rep.path); !r) return fail(rep, MergeError::Write, r.message);
    if (rep.path == 0) {
      if (auto r = host.add_path(path_name, path_edges, rep.path); !r) return fail(rep, MergeError::Write, r.message);
    }
    rep.path_edges = int(path_edges.size());
  }
  const std::string record = now_utc() + " pod " + j.pod_id + ", " + std::to_string(j.experiences.size()) + " experiences, " +
                             std::to_string(path_edges.size()) + " path edges, " + std::to_string(rep.closures_along) +
                             " loop closures along them";
  if (auto r = host.set_meta(merged_journal_key(j.uuid), record); !r) return fail(rep, MergeError::Write, r.message);
  return rep;
}

}  // namespace dub4::mapstore
