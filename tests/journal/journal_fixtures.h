#pragma once
// Shared by the journal tests: scratch files, a small host map with a calibration, and recognisable
// landmarks and poses, so every value can be traced from PodJournal to the merged host map.
#include <sqlite3.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "firmware/journal/pod_journal.h"
#include "mapstore/journal_merge.h"
#include "mapstore/map_db.h"

namespace dub4::journal_test {

constexpr std::uint64_t kCalib = 0x00c0ffee12345678ULL;
constexpr std::uint64_t kOtherCalib = 0x00c0ffee12345679ULL;

// Scratch files carry the process id; the last one out removes this process's files.
inline struct ScratchCleanup {
  ~ScratchCleanup() {
    std::error_code ec;
    char tag[32];
    std::snprintf(tag, sizeof tag, "_%d.db", int(::getpid()));
    for (const auto& f : std::filesystem::directory_iterator(std::filesystem::temp_directory_path(), ec)) {
      const std::string n = f.path().filename().string();
      if (n.rfind("dub4_journal_", 0) == 0 && n.find(tag) != std::string::npos) std::filesystem::remove(f.path(), ec);
    }
  }
} scratch_cleanup;

inline std::string scratch(const std::string& name) {
  const auto p = std::filesystem::temp_directory_path() / ("dub4_journal_" + name + "_" + std::to_string(::getpid()) + ".db");
  for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(p.string() + suffix);
  return p.string();
}

inline Eigen::Isometry3d pose(double x, double y, double yaw) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, y, 0.01 * x);
  return T;
}

inline Eigen::Matrix<double, 6, 6> covariance(double s) {
  Eigen::Matrix<double, 6, 6> C = Eigen::Matrix<double, 6, 6>::Identity() * s;
  C(0, 1) = C(1, 0) = 0.1 * s;  // off-diagonal terms must survive too
  return C;
}

// The covariance the tests give anchor and resume links (the merge must store it as given).
inline const Eigen::Matrix<double, 6, 6> kLinkCov = covariance(2e-3);

// n landmarks whose every field depends on seed and index; every fifth is at infinity.
inline std::vector<MapLandmark> landmarks(int n, int seed) {
  std::vector<MapLandmark> v(std::size_t(n > 0 ? n : 0));
  for (int i = 0; i < n; ++i) {
    MapLandmark& l = v[std::size_t(i)];
    l.X = Eigen::Vector4f(0.5f * float(i), float(seed), 2.0f + 0.25f * float(i % 7), i % 5 ? 1.0f : 0.0f);
    l.type = FeatureType(i % 3);
    l.descriptor.brief.bits = {std::uint64_t(seed) << 32 | std::uint64_t(i), ~std::uint64_t(i), std::uint64_t(seed) * 31, 7};
  }
  return v;
}

inline bool same(const MapLandmark& a, const MapLandmark& b) {
  return a.X == b.X && a.type == b.type && a.descriptor.brief.bits == b.descriptor.brief.bits;
}

// A host map of `experiences` chains of `nodes` nodes with kCalib (or `calib`); host node ids by
// [experience index][sequence].
inline std::vector<std::vector<std::int64_t>> make_host(const std::string& path, std::uint64_t calib = kCalib,
                                                        int experiences = 2, int nodes = 6) {
  mapstore::MapDb db;
  std::vector<std::vector<std::int64_t>> ids;
  if (!db.open(path, true)) return ids;
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", (unsigned long long)calib);
  db.set_meta("calib_hash", hex);
  for (int e = 0; e < experiences; ++e) {
    std::int64_t exp = 0;
    db.begin_experience("host-" + std::to_string(e), "overcast", "test", exp);
    ids.emplace_back();
    for (int s = 0; s < nodes; ++s) {
      std::int64_t id = 0;
      db.add_node(exp, s, 100.0 * e + s, id);
      db.put_landmarks(id, landmarks(5, 1000 * e + s));
      if (s > 0) db.add_edge(ids.back().back(), id, EdgeKind::Odometry, pose(1, 0, 0), covariance(0.01));
      ids.back().push_back(id);
    }
    db.commit_experience();
  }
  return ids;
}

// Rows of the host's edges table, read directly so transforms compare as the doubles written.
struct EdgeRow {
  std::int64_t src, dst;
  int kind;
  double transform[12], covariance[36];
};
inline std::vector<EdgeRow> host_edges(const std::string& path) {
  std::vector<EdgeRow> out;
  sqlite3* db = nullptr;
  sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(db, "SELECT src, dst, kind, transform, covariance FROM edges ORDER BY id", -1, &st, nullptr);
  while (st && sqlite3_step(st) == SQLITE_ROW) {
    EdgeRow r{sqlite3_column_int64(st, 0), sqlite3_column_int64(st, 1), sqlite3_column_int(st, 2), {}, {}};
    std::memcpy(r.transform, sqlite3_column_blob(st, 3), sizeof r.transform);
    std::memcpy(r.covariance, sqlite3_column_blob(st, 4), sizeof r.covariance);
    out.push_back(r);
  }
  sqlite3_finalize(st);
  sqlite3_close(db);
  return out;
}

inline const EdgeRow* find_edge(const std::vector<EdgeRow>& edges, std::int64_t src, std::int64_t dst) {
  for (const EdgeRow& e : edges)
    if (e.src == src && e.dst == dst) return &e;
  return nullptr;
}

// Transform as stored: exactly the [R | t] rows of T, and covariance exactly C.
inline bool stores(const EdgeRow& e, const Eigen::Isometry3d& T, double tol = 0) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c)
      if (std::abs(e.transform[r * 4 + c] - T.matrix()(r, c)) > tol) return false;
  return true;
}
inline bool stores(const EdgeRow& e, const Eigen::Matrix<double, 6, 6>& C, double tol = 0) {
  for (int i = 0; i < 36; ++i)
    if (std::abs(e.covariance[i] - C(i / 6, i % 6)) > tol) return false;
  return true;
}

// Everything the host map holds, to show a refused merge wrote nothing.
struct HostCounts {
  std::size_t experiences = 0, nodes = 0, edges = 0, path_edges = 0;
  std::int64_t revision = 0;
  bool operator==(const HostCounts&) const = default;
};
inline HostCounts counts(const std::string& path) {
  mapstore::MapDb db;
  HostCounts c;
  if (!db.open(path, false)) return c;
  std::vector<mapstore::ExperienceInfo> e;
  std::vector<mapstore::NodeInfo> n;
  std::vector<mapstore::PathEdgeInfo> p;
  db.experiences(e);
  db.nodes(n);
  db.path_edges(p);
  c.experiences = e.size();
  c.nodes = n.size();
  c.path_edges = p.size();
  c.edges = host_edges(path).size();
  c.revision = db.revision();
  return c;
}

}  // namespace dub4::journal_test
