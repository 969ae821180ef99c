#include "mapstore/map_db.h"

#include <sqlite3.h>

#include "mapstore/vocabulary_file.h"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <ctime>

namespace dub4::mapstore {
namespace {

// Schema version 1. Forward migrations append to this list; never edit a released step.
const char* const kMigrations[] = {
    R"sql(
CREATE TABLE map_meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE experiences (
  id INTEGER PRIMARY KEY, uuid TEXT NOT NULL UNIQUE, created TEXT NOT NULL,
  conditions TEXT NOT NULL DEFAULT '', source TEXT NOT NULL DEFAULT '');
CREATE TABLE nodes (
  id INTEGER PRIMARY KEY, experience INTEGER NOT NULL REFERENCES experiences(id) ON DELETE CASCADE,
  sequence INTEGER NOT NULL, timestamp REAL NOT NULL, thumbnail BLOB, UNIQUE (experience, sequence));
CREATE TABLE edges (
  id INTEGER PRIMARY KEY, src INTEGER NOT NULL REFERENCES nodes(id) ON DELETE CASCADE,
  dst INTEGER NOT NULL REFERENCES nodes(id) ON DELETE CASCADE, kind INTEGER NOT NULL CHECK (kind IN (0, 1)),
  transform BLOB NOT NULL CHECK (length(transform) = 96), covariance BLOB NOT NULL CHECK (length(covariance) = 288));
CREATE INDEX edges_src ON edges(src);
CREATE INDEX edges_dst ON edges(dst);
CREATE TABLE landmarks (node INTEGER PRIMARY KEY REFERENCES nodes(id) ON DELETE CASCADE, blob BLOB NOT NULL);
CREATE TABLE paths (id INTEGER PRIMARY KEY, name TEXT NOT NULL DEFAULT '');
CREATE TABLE path_edges (
  path INTEGER NOT NULL REFERENCES paths(id) ON DELETE CASCADE, src INTEGER NOT NULL REFERENCES nodes(id),
  dst INTEGER NOT NULL REFERENCES nodes(id), timestamp REAL NOT NULL);
INSERT INTO map_meta VALUES ('format', 'dub4-map');
)sql",
    // 2: the point cues. Each experience records which cues its landmarks hold; every experience of a
    // version-1 map was built with BRIEF on the grayscale image only (its landmark BLOBs still decode).
    R"sql(
ALTER TABLE experiences ADD COLUMN cues TEXT NOT NULL DEFAULT '';
UPDATE experiences SET cues = 'brief-gray';
)sql",
    // 3: the patch detectors. A place node's bank (patch_blob.h), and each node's reference to a place
    // with T_node_place (3x4 [R | t] row-major, doubles, as edges). Maps before it have none.
    R"sql(
CREATE TABLE patch_banks (node INTEGER PRIMARY KEY REFERENCES nodes(id) ON DELETE CASCADE, blob BLOB NOT NULL);
CREATE TABLE patch_refs (
  node INTEGER PRIMARY KEY REFERENCES nodes(id) ON DELETE CASCADE,
  place INTEGER NOT NULL REFERENCES nodes(id) ON DELETE CASCADE, transform BLOB NOT NULL CHECK (length(transform) = 96));
CREATE INDEX patch_refs_place ON patch_refs(place);
)sql",
    // 4: the place-recognition vocabulary (vocabulary_file.h's bytes), at most one. Maps before it have
    // none: `dub4-map build --vocab` gives them one.
    R"sql(
CREATE TABLE vocabulary (id INTEGER PRIMARY KEY CHECK (id = 1), blob BLOB NOT NULL);
)sql",
};
constexpr int kMigrationCount = int(sizeof(kMigrations) / sizeof(kMigrations[0]));
static_assert(kMigrationCount == kSchemaVersion, "one migration per schema version");

std::string now_utc() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::tm tm{};
  gmtime_r(&t, &tm);
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// Transforms as the 3x4 [R | t] row-major; doubles in host order, which is little-endian on every
// target we build for (checked at compile time).
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "map blobs are little-endian");
constexpr int kTransformBytes = 12 * int(sizeof(double));

void transform_to_blob(const Eigen::Isometry3d& T, double (&tf)[12]) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) tf[r * 4 + c] = T.matrix()(r, c);
}

Eigen::Isometry3d transform_from_blob(const void* blob) {
  double tf[12];
  std::memcpy(tf, blob, sizeof tf);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) T.matrix()(r, c) = tf[r * 4 + c];
  return T;
}

// Finite, with an orthonormal, right-handed rotation.
bool rigid(const Eigen::Isometry3d& T) {
  if (!T.matrix().allFinite()) return false;
  const Eigen::Matrix3d R = T.linear();
  return (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-6 && R.determinant() > 0;
}

// A prepared statement that finalises itself.
struct Stmt {
  sqlite3_stmt* s = nullptr;
  Stmt(sqlite3* db, const char* sql) { sqlite3_prepare_v2(db, sql, -1, &s, nullptr); }
  ~Stmt() { sqlite3_finalize(s); }
  explicit operator bool() const { return s != nullptr; }
};

}  // namespace

MapDb::~MapDb() {
  if (in_txn_) rollback();
  if (db_) sqlite3_close(db_);
}

Result MapDb::exec(const char* sql) const {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    Result r = Result::error(path_ + ": " + (err ? err : sqlite3_errmsg(db_)));
    sqlite3_free(err);
    return r;
  }
  return {};
}

Result MapDb::open(const std::string& path, bool create) {
  path_ = path;
  const int flags = SQLITE_OPEN_READWRITE | (create ? SQLITE_OPEN_CREATE : 0);
  if (sqlite3_open_v2(path.c_str(), &db_, flags, nullptr) != SQLITE_OK) {
    Result r = Result::error(path + ": cannot open: " + (db_ ? sqlite3_errmsg(db_) : "out of memory"));
    sqlite3_close(db_);
    db_ = nullptr;
    return r;
  }
  sqlite3_busy_timeout(db_, 5000);
  // Reading the schema first fails cleanly on a file that is not a database at all.
  if (auto r = exec("PRAGMA foreign_keys = ON; PRAGMA journal_mode = WAL; PRAGMA synchronous = NORMAL;"); !r)
    return Result::error(path + ": not a usable SQLite database (" + r.message + ")");
  return migrate();
}

int MapDb::schema_version() const {
  Stmt st(db_, "PRAGMA user_version");
  return st && sqlite3_step(st.s) == SQLITE_ROW ? sqlite3_column_int(st.s, 0) : -1;
}

Result MapDb::migrate() {
  const int v = schema_version();
  if (v < 0) return Result::error(path_ + ": cannot read the schema version");
  if (v > kSchemaVersion)
    return Result::error(path_ + ": map schema version " + std::to_string(v) + " is newer than this build (" +
                         std::to_string(kSchemaVersion) + ")");
  if (v == 0) {  // empty file, or someone else's database
    Stmt st(db_, "SELECT count(*) FROM sqlite_master");
    if (!st || sqlite3_step(st.s) != SQLITE_ROW) return Result::error(path_ + ": cannot read the schema");
    if (sqlite3_column_int(st.s, 0) != 0) return Result::error(path_ + ": not a dub4 map (foreign tables, no version)");
  }
  for (int step = v; step < kSchemaVersion; ++step) {
    if (auto r = exec("BEGIN IMMEDIATE"); !r) return r;
    Result r = exec(kMigrations[step]);
    if (r) r = exec(("PRAGMA user_version = " + std::to_string(step + 1)).c_str());
    if (!r) {
      exec("ROLLBACK");
      return r;
    }
    if (auto c = exec("COMMIT"); !c) return c;
  }
  return {};
}

Result MapDb::begin_experience(const std::string& uuid, const std::string& conditions, const std::string& source,
                               std::int64_t& id) {
  if (in_txn_) return Result::error(path_ + ": an experience is already being written");
  if (auto r = exec("BEGIN IMMEDIATE"); !r) return r;
  in_txn_ = true;
  Stmt st(db_, "INSERT INTO experiences (uuid, created, conditions, source) VALUES (?, ?, ?, ?)");
  const std::string created = now_utc();
  sqlite3_bind_text(st.s, 1, uuid.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st.s, 2, created.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st.s, 3, conditions.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st.s, 4, source.c_str(), -1, SQLITE_TRANSIENT);
  if (sqlite3_step(st.s) != SQLITE_DONE) return Result::error(path_ + ": new experience: " + sqlite3_errmsg(db_));
  id = sqlite3_last_insert_rowid(db_);
  txn_experience_ = id;
  txn_cues_ = 0;
  return {};
}

Result MapDb::add_node(std::int64_t experience, int sequence, double timestamp, std::int64_t& node_id) {
  Stmt st(db_, "INSERT INTO nodes (experience, sequence, timestamp) VALUES (?, ?, ?)");
  sqlite3_bind_int64(st.s, 1, experience);
  sqlite3_bind_int(st.s, 2, sequence);
  sqlite3_bind_double(st.s, 3, timestamp);
  if (sqlite3_step(st.s) != SQLITE_DONE) return Result::error(path_ + ": add node: " + sqlite3_errmsg(db_));
  node_id = sqlite3_last_insert_rowid(db_);
  return {};
}

Result MapDb::add_edge(std::int64_t src, std::int64_t dst, EdgeKind kind, const Eigen::Isometry3d& T,
                       const Eigen::Matrix<double, 6, 6>& cov) {
  // Transform as the 3x4 [R | t] row-major, covariance 6x6 row-major.
  double tf[12], cv[36];
  transform_to_blob(T, tf);
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c) cv[r * 6 + c] = cov(r, c);
  Stmt st(db_, "INSERT INTO edges (src, dst, kind, transform, covariance) VALUES (?, ?, ?, ?, ?)");
  sqlite3_bind_int64(st.s, 1, src);
  sqlite3_bind_int64(st.s, 2, dst);
  sqlite3_bind_int(st.s, 3, int(kind));
  sqlite3_bind_blob(st.s, 4, tf, sizeof tf, SQLITE_TRANSIENT);
  sqlite3_bind_blob(st.s, 5, cv, sizeof cv, SQLITE_TRANSIENT);
  if (sqlite3_step(st.s) != SQLITE_DONE) return Result::error(path_ + ": add edge: " + sqlite3_errmsg(db_));
  return {};
}

Result MapDb::put_landmarks(std::int64_t node, const std::vector<StoredLandmark>& lms) {
  const std::vector<std::uint8_t> blob = encode_landmarks(lms);
  if (blob.empty()) return Result::error(path_ + ": landmarks of node " + std::to_string(node) + ": a type without a point descriptor");
  for (const StoredLandmark& l : lms) txn_cues_ |= 1u << unsigned(l.type);
  Stmt st(db_, "INSERT OR REPLACE INTO landmarks (node, blob) VALUES (?, ?)");
  sqlite3_bind_int64(st.s, 1, node);
  sqlite3_bind_blob(st.s, 2, blob.data(), int(blob.size()), SQLITE_TRANSIENT);
  if (sqlite3_step(st.s) != SQLITE_DONE) return Result::error(path_ + ": landmarks: " + sqlite3_errmsg(db_));
  return {};
}

Result MapDb::put_patch_bank(std::int64_t node, const std::vector<PatchLandmark>& bank) {
  std::vector<std::uint8_t> blob;
  if (const std::string err = encode_patch_bank(bank, blob); !err.empty())
    return Result::error(path_ + ": patch bank of node " + std::to_string(node) + ": " + err);
  Stmt st(db_, "INSERT OR REPLACE INTO patch_banks (node, blob) VALUES (?, ?)");
  sqlite3_bind_int64(st.s, 1, node);
  sqlite3_bind_blob(st.s, 2, blob.data(), int(blob.size()), SQLITE_TRANSIENT);
  if (sqlite3_step(st.s) != SQLITE_DONE) return Result::error(path_ + ": patch bank: " + sqlite3_errmsg(db_));
  return {};
}

Result MapDb::put_patch_ref(std::int64_t node, std::int64_t place, const Eigen::Isometry3d& T) {
  if (!rigid(T))
    return Result::error(path_ + ": patch reference of node " + std::to_string(node) +
                         ": T_node_place is not a rigid transform (not finite, or its rotation is not orthonormal)");
  double tf[12];
  transform_to_blob(T, tf);
  Stmt st(db_, "INSERT OR REPLACE INTO patch_refs (node, place, transform) VALUES (?, ?, ?)");
  sqlite3_bind_int64(st.s, 1, node);
  sqlite3_bind_int64(st.s, 2, place);
  sqlite3_bind_blob(st.s, 3, tf, sizeof tf, SQLITE_TRANSIENT);
  if (sqlite3_step(st.s) != SQLITE_DONE) return Result::error(path_ + ": patch reference: " + sqlite3_errmsg(db_));
  return {};
}

Result MapDb::put_vocabulary(const PlaceVocabulary& v) {
  std::vector<std::uint8_t> blob;
  if (auto r = encode_vocabulary(v, blob); !r) return Result::error(path_ + ": " + r.message);
  Stmt st(db_, "INSERT OR REPLACE INTO vocabulary (id, blob) VALUES (1, ?)");
  sqlite3_bind_blob(st.s, 1, blob.data(), int(blob.size()), SQLITE_TRANSIENT);
  if (sqlite3_step(st.s) != SQLITE_DONE) return Result::error(path_ + ": vocabulary: " + sqlite3_errmsg(db_));
  return {};
}

Result MapDb::vocabulary(PlaceVocabulary& out, bool& found) const {
  out = PlaceVocabulary{};
  found = false;
  Stmt st(db_, "SELECT blob FROM vocabulary WHERE id = 1");
  if (!st) return Result::error(path_ + ": " + sqlite3_errmsg(db_));
  if (sqlite3_step(st.s) != SQLITE_ROW) return {};
  if (auto r = decode_vocabulary(static_cast<const std::uint8_t*>(sqlite3_column_blob(st.s, 0)),
                                 std::size_t(sqlite3_column_bytes(st.s, 0)), path_ + ": map vocabulary", out);
      !r)
    return r;
  found = true;
  return {};
}

Result MapDb::set_meta(const std::string& key, const std::string& value) {
  Stmt st(db_, "INSERT INTO map_meta (key, value) VALUES (?, ?) ON CONFLICT(key) DO UPDATE SET value = excluded.value");
  sqlite3_bind_text(st.s, 1, key.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st.s, 2, value.c_str(), -1, SQLITE_TRANSIENT);
  if (sqlite3_step(st.s) != SQLITE_DONE) return Result::error(path_ + ": map metadata: " + sqlite3_errmsg(db_));
  return {};
}

Result MapDb::get_meta(const std::string& key, std::string& value) const {
  value.clear();
  Stmt st(db_, "SELECT value FROM map_meta WHERE key = ?");
  if (!st) return Result::error(path_ + ": map metadata: " + sqlite3_errmsg(db_));
  sqlite3_bind_text(st.s, 1, key.c_str(), -1, SQLITE_TRANSIENT);
  if (sqlite3_step(st.s) == SQLITE_ROW) value = reinterpret_cast<const char*>(sqlite3_column_text(st.s, 0));
  return {};
}

std::int64_t MapDb::revision() const {
  std::string v;
  return get_meta("revision", v) ? std::strtoll(v.c_str(), nullptr, 10) : 0;  // absent or garbage: 0
}

Result MapDb::commit_experience() {
  if (!in_txn_) return Result::error(path_ + ": no experience is being written");
  {
    std::string cues;
    for (int t = 0; t < kFeatureTypeCount; ++t)
      if (txn_cues_ >> t & 1u) cues += std::string(cues.empty() ? "" : ",") + feature_type_name(FeatureType(t));
    Stmt st(db_, "UPDATE experiences SET cues = ? WHERE id = ?");
    sqlite3_bind_text(st.s, 1, cues.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_int64(st.s, 2, txn_experience_);
    if (sqlite3_step(st.s) != SQLITE_DONE) {
      const Result r = Result::error(path_ + ": experience cues: " + sqlite3_errmsg(db_));
      rollback();
      return r;
    }
  }
  if (auto r = set_meta("revision", std::to_string(revision() + 1)); !r) {
    rollback();
    return r;
  }
  in_txn_ = false;
  if (auto r = exec("COMMIT"); !r) {
    exec("ROLLBACK");
    return r;
  }
  return {};
}

void MapDb::rollback() {
  if (in_txn_) exec("ROLLBACK");
  in_txn_ = false;
}

Result MapDb::experiences(std::vector<ExperienceInfo>& out) const {
  out.clear();
  Stmt st(db_, "SELECT id, uuid, created, conditions, source, cues FROM experiences ORDER BY id");
  if (!st) return Result::error(path_ + ": " + sqlite3_errmsg(db_));
  while (sqlite3_step(st.s) == SQLITE_ROW) {
    ExperienceInfo e;
    e.id = sqlite3_column_int64(st.s, 0);
    e.uuid = reinterpret_cast<const char*>(sqlite3_column_text(st.s, 1));
    e.created = reinterpret_cast<const char*>(sqlite3_column_text(st.s, 2));
    e.conditions = reinterpret_cast<const char*>(sqlite3_column_text(st.s, 3));
    e.source = reinterpret_cast<const char*>(sqlite3_column_text(st.s, 4));
    e.cues = reinterpret_cast<const char*>(sqlite3_column_text(st.s, 5));
    out.push_back(e);
  }
  return {};
}

Result MapDb::landmarks(std::int64_t node, std::vector<StoredLandmark>& out) const {
  Stmt st(db_, "SELECT blob FROM landmarks WHERE node = ?");
  sqlite3_bind_int64(st.s, 1, node);
  if (sqlite3_step(st.s) != SQLITE_ROW) return Result::error(path_ + ": node " + std::to_string(node) + " has no landmarks");
  const auto* p = static_cast<const std::uint8_t*>(sqlite3_column_blob(st.s, 0));
  const std::string err = decode_landmarks(p, std::size_t(sqlite3_column_bytes(st.s, 0)), out);
  if (!err.empty()) return Result::error(path_ + ": node " + std::to_string(node) + ": " + err);
  return {};
}

Result MapDb::patch_bank(std::int64_t node, std::vector<PatchLandmark>& out) const {
  out.clear();
  Stmt st(db_, "SELECT blob FROM patch_banks WHERE node = ?");
  if (!st) return Result::error(path_ + ": " + sqlite3_errmsg(db_));
  sqlite3_bind_int64(st.s, 1, node);
  if (sqlite3_step(st.s) != SQLITE_ROW) return {};
  const auto* p = static_cast<const std::uint8_t*>(sqlite3_column_blob(st.s, 0));
  const std::string err = decode_patch_bank(p, std::size_t(sqlite3_column_bytes(st.s, 0)), out);
  if (!err.empty()) return Result::error(path_ + ": node " + std::to_string(node) + ": " + err);
  return {};
}

Result MapDb::patch_ref(std::int64_t node, std::int64_t& place, Eigen::Isometry3d& T, bool& found) const {
  found = false;
  place = 0;
  T = Eigen::Isometry3d::Identity();
  Stmt st(db_, "SELECT place, transform FROM patch_refs WHERE node = ?");
  if (!st) return Result::error(path_ + ": " + sqlite3_errmsg(db_));
  sqlite3_bind_int64(st.s, 1, node);
  if (sqlite3_step(st.s) != SQLITE_ROW) return {};
  if (sqlite3_column_bytes(st.s, 1) != kTransformBytes)
    return Result::error(path_ + ": node " + std::to_string(node) + ": malformed patch reference");
  place = sqlite3_column_int64(st.s, 0);
  T = transform_from_blob(sqlite3_column_blob(st.s, 1));
  found = true;
  return {};
}

Result MapDb::patch_places(std::vector<std::int64_t>& out) const {
  out.clear();
  Stmt st(db_, "SELECT node FROM patch_banks ORDER BY node");
  if (!st) return Result::error(path_ + ": " + sqlite3_errmsg(db_));
  while (sqlite3_step(st.s) == SQLITE_ROW) out.push_back(sqlite3_column_int64(st.s, 0));
  return {};
}

Result MapDb::patch_detector_count(std::int64_t& n) const {
  n = 0;
  Stmt st(db_, "SELECT node, blob FROM patch_banks");
  if (!st) return Result::error(path_ + ": " + sqlite3_errmsg(db_));
  std::vector<PatchLandmark> bank;
  while (sqlite3_step(st.s) == SQLITE_ROW) {
    const std::string err = decode_patch_bank(static_cast<const std::uint8_t*>(sqlite3_column_blob(st.s, 1)),
                                              std::size_t(sqlite3_column_bytes(st.s, 1)), bank);
    if (!err.empty()) return Result::error(path_ + ": node " + std::to_string(sqlite3_column_int64(st.s, 0)) + ": " + err);
    n += std::int64_t(bank.size());
  }
  return {};
}

Result MapDb::load_graph(GraphArrays& g) const {
  g = GraphArrays{};
  std::vector<std::vector<GraphEdge>> adj;
  {
    Stmt st(db_, "SELECT id FROM nodes ORDER BY id");
    while (st && sqlite3_step(st.s) == SQLITE_ROW) g.node_ids.push_back(sqlite3_column_int64(st.s, 0));
  }
  adj.resize(g.node_ids.size());
  const auto index = [&](std::int64_t id) -> long {
    auto it = std::lower_bound(g.node_ids.begin(), g.node_ids.end(), id);
    return it != g.node_ids.end() && *it == id ? long(it - g.node_ids.begin()) : -1;
  };
  Stmt st(db_, "SELECT src, dst, kind, transform FROM edges ORDER BY id");
  if (!st) return Result::error(path_ + ": " + sqlite3_errmsg(db_));
  while (sqlite3_step(st.s) == SQLITE_ROW) {
    const long a = index(sqlite3_column_int64(st.s, 0)), b = index(sqlite3_column_int64(st.s, 1));
    if (a < 0 || b < 0 || sqlite3_column_bytes(st.s, 3) != kTransformBytes) return Result::error(path_ + ": malformed edge");
    const EdgeKind kind = EdgeKind(sqlite3_column_int(st.s, 2));
    const Eigen::Isometry3d T = transform_from_blob(sqlite3_column_blob(st.s, 3));
    adj[std::size_t(a)].push_back(GraphEdge::make(std::uint32_t(b), kind, T));
    adj[std::size_t(b)].push_back(GraphEdge::make(std::uint32_t(a), kind, T.inverse()));
  }
  g.offsets.push_back(0);
  for (const auto& list : adj) {
    g.edges.insert(g.edges.end(), list.begin(), list.end());
    g.offsets.push_back(std::uint32_t(g.edges.size()));
  }
  return {};
}

Result MapDb::nodes(std::vector<NodeInfo>& out) const {
  out.clear();
  Stmt st(db_, "SELECT id, experience, sequence, timestamp FROM nodes ORDER BY id");
  if (!st) return Result::error(path_ + ": " + sqlite3_errmsg(db_));
  while (sqlite3_step(st.s) == SQLITE_ROW)
    out.push_back({sqlite3_column_int64(st.s, 0), sqlite3_column_int64(st.s, 1), sqlite3_column_int(st.s, 2),
                   sqlite3_column_double(st.s, 3)});
  return {};
}

Result MapDb::add_path(const std::string& name, const std::vector<PathEdgeInfo>& edges, std::int64_t& path_id) {
  if (in_txn_) return Result::error(path_ + ": an experience is being written");
  if (auto r = exec("BEGIN IMMEDIATE"); !r) return r;
  const auto fail = [&](const char* what) {
    Result r = Result::error(path_ + ": " + what + ": " + sqlite3_errmsg(db_));
    exec("ROLLBACK");
    return r;
  };
  {
    Stmt st(db_, "INSERT INTO paths (name) VALUES (?)");
    sqlite3_bind_text(st.s, 1, name.c_str(), -1, SQLITE_TRANSIENT);
    if (sqlite3_step(st.s) != SQLITE_DONE) return fail("new path");
  }
  path_id = sqlite3_last_insert_rowid(db_);
  Stmt st(db_, "INSERT INTO path_edges (path, src, dst, timestamp) VALUES (?, ?, ?, ?)");
  for (const PathEdgeInfo& e : edges) {
    sqlite3_reset(st.s);
    sqlite3_bind_int64(st.s, 1, path_id);
    sqlite3_bind_int64(st.s, 2, e.src);
    sqlite3_bind_int64(st.s, 3, e.dst);
    sqlite3_bind_double(st.s, 4, e.timestamp);
    if (sqlite3_step(st.s) != SQLITE_DONE) return fail("path edge");
  }
  if (auto r = set_meta("revision", std::to_string(revision() + 1)); !r) {
    exec("ROLLBACK");
    return r;
  }
  return exec("COMMIT");
}

Result MapDb::path_edges(std::vector<PathEdgeInfo>& out) const {
  out.clear();
  Stmt st(db_, "SELECT path, src, dst, timestamp FROM path_edges ORDER BY rowid");
  if (!st) return Result::error(path_ + ": " + sqlite3_errmsg(db_));
  while (sqlite3_step(st.s) == SQLITE_ROW)
    out.push_back({sqlite3_column_int64(st.s, 0), sqlite3_column_int64(st.s, 1), sqlite3_column_int64(st.s, 2),
                   sqlite3_column_double(st.s, 3)});
  return {};
}

Result MapDb::path_id(const std::string& name, std::int64_t& id) const {
  id = 0;
  Stmt st(db_, "SELECT id FROM paths WHERE name = ? ORDER BY id LIMIT 1");
  if (!st) return Result::error(path_ + ": " + sqlite3_errmsg(db_));
  sqlite3_bind_text(st.s, 1, name.c_str(), -1, SQLITE_TRANSIENT);
  if (sqlite3_step(st.s) == SQLITE_ROW) id = sqlite3_column_int64(st.s, 0);
  return {};
}

Result MapDb::bytes_by_table(std::vector<std::pair<std::string, std::int64_t>>& out) const {
  out.clear();
  Stmt st(db_, "SELECT name, SUM(pgsize) FROM dbstat GROUP BY name ORDER BY 2 DESC, 1");
  if (!st) return Result::error(path_ + ": table sizes unavailable: " + sqlite3_errmsg(db_));
  while (sqlite3_step(st.s) == SQLITE_ROW)
    out.push_back({reinterpret_cast<const char*>(sqlite3_column_text(st.s, 0)), sqlite3_column_int64(st.s, 1)});
  return {};
}

Result MapDb::verify() const {
  {
    Stmt st(db_, "PRAGMA integrity_check");
    if (!st || sqlite3_step(st.s) != SQLITE_ROW ||
        std::strcmp(reinterpret_cast<const char*>(sqlite3_column_text(st.s, 0)), "ok") != 0)
      return Result::error(path_ + ": SQLite integrity check failed");
  }
  if (schema_version() != kSchemaVersion) return Result::error(path_ + ": unexpected schema version");
  {
    Stmt st(db_, "PRAGMA foreign_key_check");
    if (st && sqlite3_step(st.s) == SQLITE_ROW) return Result::error(path_ + ": foreign key violation");
  }
  Stmt st(db_, "SELECT node, blob FROM landmarks");
  std::vector<StoredLandmark> tmp;
  while (st && sqlite3_step(st.s) == SQLITE_ROW) {
    const std::string err = decode_landmarks(static_cast<const std::uint8_t*>(sqlite3_column_blob(st.s, 1)),
                                             std::size_t(sqlite3_column_bytes(st.s, 1)), tmp);
    if (!err.empty()) return Result::error(path_ + ": node " + std::to_string(sqlite3_column_int64(st.s, 0)) + ": " + err);
  }
  {
    Stmt banks(db_, "SELECT node, blob FROM patch_banks");
    std::vector<PatchLandmark> bank;
    while (banks && sqlite3_step(banks.s) == SQLITE_ROW) {
      const std::string err = decode_patch_bank(static_cast<const std::uint8_t*>(sqlite3_column_blob(banks.s, 1)),
                                                std::size_t(sqlite3_column_bytes(banks.s, 1)), bank);
      if (!err.empty())
        return Result::error(path_ + ": node " + std::to_string(sqlite3_column_int64(banks.s, 0)) + ": " + err);
    }
  }
  {
    Stmt refs(db_, "SELECT r.node, r.place, r.transform, b.node IS NOT NULL FROM patch_refs r "
                   "LEFT JOIN patch_banks b ON b.node = r.place ORDER BY r.node");
    while (refs && sqlite3_step(refs.s) == SQLITE_ROW) {
      const std::string which = path_ + ": node " + std::to_string(sqlite3_column_int64(refs.s, 0)) + ": patch reference";
      if (!sqlite3_column_int(refs.s, 3))
        return Result::error(which + " to node " + std::to_string(sqlite3_column_int64(refs.s, 1)) +
                             ", which holds no patch bank");
      if (sqlite3_column_bytes(refs.s, 2) != kTransformBytes || !rigid(transform_from_blob(sqlite3_column_blob(refs.s, 2))))
        return Result::error(which + ": T_node_place is not a rigid transform");
    }
  }
  {
    PlaceVocabulary v;
    bool found = false;
    if (auto r = vocabulary(v, found); !r) return r;
  }
  // Graph connectivity: every experience is one chain, each node joined to the next by odometry.
  Stmt chain(db_, R"sql(
    SELECT e.id,
      (SELECT count(*) FROM nodes WHERE experience = e.id),
      (SELECT count(DISTINCT min(a.sequence, b.sequence)) FROM edges d
         JOIN nodes a ON a.id = d.src JOIN nodes b ON b.id = d.dst
        WHERE d.kind = 0 AND a.experience = e.id AND b.experience = e.id AND abs(a.sequence - b.sequence) = 1)
    FROM experiences e ORDER BY e.id)sql");
  while (chain && sqlite3_step(chain.s) == SQLITE_ROW) {
    const std::int64_t n = sqlite3_column_int64(chain.s, 1), linked = sqlite3_column_int64(chain.s, 2);
    if (n > 0 && linked < n - 1)
      return Result::error(path_ + ": experience " + std::to_string(sqlite3_column_int64(chain.s, 0)) +
                           " is broken: " + std::to_string(n - 1 - linked) + " of its " + std::to_string(n) +
                           " nodes are not joined to the next by odometry");
  }
  return {};
}

}  // namespace dub4::mapstore
