#include "mapstore/map_db.h"

#include <sqlite3.h>

#include "mapstore/vocabulary_file.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <map>

#include "core/common/crc32.h"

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
    // 5: edge checksums (edge_crc). The migration computes those of the edges already there
    // (MapDb::fill_edge_crcs); their values are checked by verify and on every read like any other.
    R"sql(
ALTER TABLE edges ADD COLUMN crc INTEGER NOT NULL DEFAULT 0;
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
  return (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < kEdgeRotationTolerance &&
         R.determinant() > 0;
}

constexpr int kCovarianceBytes = 36 * int(sizeof(double));

// A prepared statement that finalises itself. A failed prepare leaves s null: step() then returns
// SQLITE_MISUSE, so a loop over it ends in an error, never in "no rows".
struct Stmt {
  sqlite3_stmt* s = nullptr;
  Stmt(sqlite3* db, const char* sql) { sqlite3_prepare_v2(db, sql, -1, &s, nullptr); }
  Stmt(sqlite3* db, const std::string& sql) : Stmt(db, sql.c_str()) {}
  ~Stmt() { sqlite3_finalize(s); }
  explicit operator bool() const { return s != nullptr; }
  int step() { return s ? sqlite3_step(s) : SQLITE_MISUSE; }
};

// A text column; NULL (or a failed conversion) reads as empty.
std::string column_text(sqlite3_stmt* s, int col) {
  const unsigned char* t = sqlite3_column_text(s, col);
  return t ? std::string(reinterpret_cast<const char*>(t), std::size_t(sqlite3_column_bytes(s, col))) : std::string();
}

bool column_null(sqlite3_stmt* s, int col) { return sqlite3_column_type(s, col) == SQLITE_NULL; }

enum OpenMode { kReadOnly, kReadWrite, kCreate };

// Each table's columns ("name type notnull pk; ..."), by table name: a file's schema compared with
// the one its version's migrations make. Tables of SQLite's own (sqlite_*) are left out.
bool describe_schema(sqlite3* db, std::map<std::string, std::string>& out, std::string& err) {
  out.clear();
  std::vector<std::string> names;
  {
    Stmt t(db, "SELECT name FROM sqlite_master WHERE type = 'table' AND substr(name, 1, 7) != 'sqlite_' ORDER BY name");
    int rc;
    while ((rc = t.step()) == SQLITE_ROW) names.push_back(column_text(t.s, 0));
    if (rc != SQLITE_DONE) return err = sqlite3_errmsg(db), false;
  }
  for (const std::string& name : names) {
    Stmt c(db, "SELECT name, type, \"notnull\", pk FROM pragma_table_info(?1)");
    sqlite3_bind_text(c.s, 1, name.c_str(), -1, SQLITE_TRANSIENT);
    std::string cols;
    int rc;
    while ((rc = c.step()) == SQLITE_ROW)
      cols += (cols.empty() ? "" : ", ") + column_text(c.s, 0) + " " + column_text(c.s, 1) +
              (sqlite3_column_int(c.s, 2) ? " NOT NULL" : "") + (sqlite3_column_int(c.s, 3) ? " PRIMARY KEY" : "");
    if (rc != SQLITE_DONE) return err = sqlite3_errmsg(db), false;
    out[name] = cols;
  }
  return true;
}

// The schema kMigrations[0 .. version) make, in memory.
bool reference_schema(int version, std::map<std::string, std::string>& out, std::string& err) {
  sqlite3* ref = nullptr;
  bool ok = sqlite3_open_v2(":memory:", &ref, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr) == SQLITE_OK;
  for (int step = 0; ok && step < version; ++step) ok = sqlite3_exec(ref, kMigrations[step], nullptr, nullptr, nullptr) == SQLITE_OK;
  ok = ok && describe_schema(ref, out, err);
  if (!ok && err.empty()) err = ref ? sqlite3_errmsg(ref) : "out of memory";
  sqlite3_close(ref);
  return ok;
}

// An edge row as read: its values are checked by read_edge.
struct EdgeRow {
  std::int64_t id = 0, src = 0, dst = 0;
  int kind = 0;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
};

// SELECT id, src, dst, kind, transform, covariance, crc (0 before schema 5): the row's blob sizes,
// kind, checksum (with_crc) and values (edge_fault). Empty when good, else what is wrong.
std::string read_edge(sqlite3_stmt* s, bool with_crc, EdgeRow& e) {
  e.id = sqlite3_column_int64(s, 0);
  e.src = sqlite3_column_int64(s, 1);
  e.dst = sqlite3_column_int64(s, 2);
  e.kind = sqlite3_column_int(s, 3);
  const std::string which = "edge " + std::to_string(e.id) + " (node " + std::to_string(e.src) + " -> " + std::to_string(e.dst) + ")";
  if (sqlite3_column_type(s, 3) != SQLITE_INTEGER || (e.kind != int(EdgeKind::Odometry) && e.kind != int(EdgeKind::LoopClosure)))
    return which + ": unknown kind";
  if (sqlite3_column_bytes(s, 4) != kTransformBytes || sqlite3_column_bytes(s, 5) != kCovarianceBytes)
    return which + ": malformed transform or covariance";
  double tf[12], cv[36];
  std::memcpy(tf, sqlite3_column_blob(s, 4), sizeof tf);
  std::memcpy(cv, sqlite3_column_blob(s, 5), sizeof cv);
  if (with_crc && std::uint64_t(sqlite3_column_int64(s, 6)) != edge_crc(e.src, e.dst, e.kind, tf, cv))
    return which + ": checksum mismatch";
  e.T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) e.T.matrix()(r, c) = tf[r * 4 + c];
  for (int i = 0; i < 36; ++i) e.covariance(i / 6, i % 6) = cv[i];
  if (const char* why = edge_fault(e.T, e.covariance)) return which + ": " + why;
  return {};
}

const char* edges_select(int version) {
  return version >= 5 ? "SELECT id, src, dst, kind, transform, covariance, crc FROM edges ORDER BY id"
                      : "SELECT id, src, dst, kind, transform, covariance, 0 FROM edges ORDER BY id";
}

}  // namespace

const char* edge_fault(const Eigen::Isometry3d& T, const Eigen::Matrix<double, 6, 6>& C) {
  if (!T.matrix().allFinite()) return "transform is not finite";
  const Eigen::Matrix3d R = T.linear();
  if (!((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < kEdgeRotationTolerance) ||
      !(R.determinant() > 0))
    return "rotation is not orthonormal and right-handed";
  if (!(T.translation().norm() <= kMaxEdgeTranslationM)) return "translation is longer than kMaxEdgeTranslationM (10 km)";
  if (!C.allFinite()) return "covariance is not finite";
  const double scale = C.cwiseAbs().maxCoeff();
  if ((C - C.transpose()).cwiseAbs().maxCoeff() > kCovarianceTolerance * scale) return "covariance is not symmetric";
  if (scale > 0) {
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(0.5 * (C + C.transpose()), Eigen::EigenvaluesOnly);
    if (eig.info() != Eigen::Success || eig.eigenvalues().minCoeff() < -kCovarianceTolerance * scale)
      return "covariance is not positive semi-definite";
  }
  return nullptr;
}

std::uint32_t edge_crc(std::int64_t src, std::int64_t dst, int kind, const double (&tf)[12], const double (&cv)[36]) {
  const std::int32_t k = kind;
  std::uint32_t crc = crc32(&src, sizeof src);
  crc = crc32(&dst, sizeof dst, crc);
  crc = crc32(&k, sizeof k, crc);
  crc = crc32(tf, sizeof tf, crc);
  return crc32(cv, sizeof cv, crc);
}

Result verify_map_file(const std::string& path, std::vector<std::string>* notes) {
  MapDb db;
  if (auto r = db.open_read_only(path); !r) return r;
  return db.verify(notes);
}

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

Result MapDb::step_error(const char* what) const {
  return Result::error(path_ + ": " + what + ": " + (db_ ? sqlite3_errmsg(db_) : "not open"));
}

Result MapDb::open(const std::string& path, bool create) { return open_mode(path, create ? kCreate : kReadWrite); }

Result MapDb::open_read_only(const std::string& path) { return open_mode(path, kReadOnly); }

Result MapDb::open_mode(const std::string& path, int mode) {
  if (db_) return Result::error(path_ + ": already open");
  path_ = path;
  read_only_ = mode == kReadOnly;
  version_ = 0;
  // The file is looked at before SQLite: SQLite takes any file shorter than its header for an empty
  // database, and a write open would make it a map.
  bool empty = false;
  if (std::FILE* f = std::fopen(path.c_str(), "rb")) {
    char head[16] = {};
    const std::size_t got = std::fread(head, 1, sizeof head, f);
    const bool failed = std::ferror(f) != 0;
    const int err = errno;
    std::fclose(f);
    if (failed) return Result::error(path + ": cannot read: " + std::strerror(err));
    if (got == 0) empty = true;
    else if (got < sizeof head || std::memcmp(head, "SQLite format 3", sizeof head) != 0)
      return Result::error(path + ": not a dub4 map (not an SQLite database)");
  } else if (errno != ENOENT || mode != kCreate) {
    return Result::error(path + ": cannot open: " + std::strerror(errno));
  } else {
    empty = true;
  }
  if (empty && mode != kCreate) return Result::error(path + ": not a dub4 map (an empty file)");
  const int flags = mode == kReadOnly ? SQLITE_OPEN_READONLY
                                      : SQLITE_OPEN_READWRITE | (mode == kCreate ? SQLITE_OPEN_CREATE : 0);
  const auto failed = [this](Result r) {
    // close_v2: a statement of the caller's scope may still be open (the schema probe below); the
    // connection is then freed when that statement is finalised, instead of sqlite3_close failing
    // with SQLITE_BUSY and leaking it (found by fuzz_map_db under LeakSanitizer).
    sqlite3_close_v2(db_);
    db_ = nullptr;
    return r;
  };
  if (sqlite3_open_v2(path.c_str(), &db_, flags, nullptr) != SQLITE_OK)
    return failed(Result::error(path + ": cannot open: " + (db_ ? sqlite3_errmsg(db_) : "out of memory")));
  sqlite3_busy_timeout(db_, 5000);
  if (auto r = exec(read_only_ ? "PRAGMA query_only = ON; PRAGMA foreign_keys = ON;" : "PRAGMA foreign_keys = ON;"); !r)
    return failed(Result::error(path + ": not a usable SQLite database (" + r.message + ")"));
  version_ = schema_version();
  if (version_ < 0) return failed(step_error("not a usable SQLite database: cannot read the schema version"));
  if (version_ > kSchemaVersion)
    return failed(Result::error(path_ + ": map schema version " + std::to_string(version_) + " is newer than this build (" +
                                std::to_string(kSchemaVersion) + ")"));
  if (version_ == 0) {  // an empty database, or someone else's
    Stmt st(db_, "SELECT count(*) FROM sqlite_master");
    if (st.step() != SQLITE_ROW) return failed(step_error("not a usable SQLite database: cannot read the schema"));
    if (sqlite3_column_int(st.s, 0) != 0) return failed(Result::error(path_ + ": not a dub4 map (foreign tables, no schema version)"));
    if (mode != kCreate) return failed(Result::error(path_ + ": not a dub4 map (an empty database)"));
  } else if (auto r = check_schema(version_); !r) {
    return failed(r);
  }
  if (read_only_) return {};
  // Only a dub4 map (or a new one) gets here: WAL and synchronous=NORMAL are its journal settings.
  if (auto r = exec("PRAGMA journal_mode = WAL; PRAGMA synchronous = NORMAL;"); !r) return failed(r);
  if (auto r = migrate(); !r) return failed(r);
  return {};
}

int MapDb::schema_version() const {
  Stmt st(db_, "PRAGMA user_version");
  return st.step() == SQLITE_ROW ? sqlite3_column_int(st.s, 0) : -1;
}

Result MapDb::check_schema(int version) const {
  const std::string what = path_ + ": not a dub4 map of schema " + std::to_string(version);
  std::map<std::string, std::string> have, want;
  std::string err;
  if (!describe_schema(db_, have, err)) return Result::error(path_ + ": cannot read the schema: " + err);
  if (!reference_schema(version, want, err)) return Result::error(path_ + ": schema " + std::to_string(version) + ": " + err);
  for (const auto& [name, cols] : want) {
    const auto it = have.find(name);
    if (it == have.end()) return Result::error(what + ": table " + name + " is missing");
    if (it->second != cols) return Result::error(what + ": table " + name + " has (" + it->second + "), not (" + cols + ")");
  }
  for (const auto& [name, cols] : have)
    if (!want.count(name)) return Result::error(what + ": a table of its own, " + name);
  Stmt st(db_, "SELECT value FROM map_meta WHERE key = 'format'");
  const int rc = st.step();
  if (rc != SQLITE_ROW && rc != SQLITE_DONE) return step_error("map metadata");
  if (rc != SQLITE_ROW || column_text(st.s, 0) != "dub4-map") return Result::error(what + ": map_meta has no format 'dub4-map'");
  return {};
}

Result MapDb::migrate() {
  for (int step = version_; step < kSchemaVersion; ++step) {
    if (auto r = exec("BEGIN IMMEDIATE"); !r) return r;
    Result r = exec(kMigrations[step]);
    if (r && step + 1 == 5) r = fill_edge_crcs();
    if (r) r = exec(("PRAGMA user_version = " + std::to_string(step + 1)).c_str());
    if (!r) {
      exec("ROLLBACK");
      return r;
    }
    if (auto c = exec("COMMIT"); !c) return c;
    version_ = step + 1;
  }
  return {};
}

Result MapDb::fill_edge_crcs() {
  Stmt get(db_, "SELECT id, src, dst, kind, transform, covariance FROM edges ORDER BY id");
  Stmt put(db_, "UPDATE edges SET crc = ? WHERE id = ?");
  if (!get || !put) return step_error("edge checksums");
  int rc;
  while ((rc = get.step()) == SQLITE_ROW) {
    double tf[12] = {}, cv[36] = {};  // a malformed blob (the schema's CHECKs forbid one) keeps zeros: verify names it
    if (sqlite3_column_bytes(get.s, 4) == kTransformBytes) std::memcpy(tf, sqlite3_column_blob(get.s, 4), sizeof tf);
    if (sqlite3_column_bytes(get.s, 5) == kCovarianceBytes) std::memcpy(cv, sqlite3_column_blob(get.s, 5), sizeof cv);
    sqlite3_reset(put.s);
    sqlite3_bind_int64(put.s, 1, std::int64_t(edge_crc(sqlite3_column_int64(get.s, 1), sqlite3_column_int64(get.s, 2),
                                                       sqlite3_column_int(get.s, 3), tf, cv)));
    sqlite3_bind_int64(put.s, 2, sqlite3_column_int64(get.s, 0));
    if (put.step() != SQLITE_DONE) return step_error("edge checksums");
  }
  if (rc != SQLITE_DONE) return step_error("edge checksums");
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
  // A bad edge never enters the map: verify and every reader would refuse it.
  if (const char* why = edge_fault(T, cov))
    return Result::error(path_ + ": edge node " + std::to_string(src) + " -> " + std::to_string(dst) + ": " + why);
  double tf[12], cv[36];
  transform_to_blob(T, tf);
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c) cv[r * 6 + c] = cov(r, c);
  Stmt st(db_, "INSERT INTO edges (src, dst, kind, transform, covariance, crc) VALUES (?, ?, ?, ?, ?, ?)");
  sqlite3_bind_int64(st.s, 1, src);
  sqlite3_bind_int64(st.s, 2, dst);
  sqlite3_bind_int(st.s, 3, int(kind));
  sqlite3_bind_blob(st.s, 4, tf, sizeof tf, SQLITE_TRANSIENT);
  sqlite3_bind_blob(st.s, 5, cv, sizeof cv, SQLITE_TRANSIENT);
  sqlite3_bind_int64(st.s, 6, std::int64_t(edge_crc(src, dst, int(kind), tf, cv)));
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
  if (version_ < 4) return {};  // an older map, opened read-only
  Stmt st(db_, "SELECT blob FROM vocabulary WHERE id = 1");
  const int rc = st.step();
  if (rc == SQLITE_DONE) return {};
  if (rc != SQLITE_ROW) return step_error("vocabulary");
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
  sqlite3_bind_text(st.s, 1, key.c_str(), -1, SQLITE_TRANSIENT);
  const int rc = st.step();
  if (rc == SQLITE_ROW) value = column_text(st.s, 0);  // NULL reads as empty, as a missing key does
  else if (rc != SQLITE_DONE) return step_error(("map metadata " + key).c_str());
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
  // Before schema 2 every experience was BRIEF on the grayscale image (what migration 2 records).
  Stmt st(db_, version_ >= 2 ? "SELECT id, uuid, created, conditions, source, cues FROM experiences ORDER BY id"
                             : "SELECT id, uuid, created, conditions, source, 'brief-gray' FROM experiences ORDER BY id");
  int rc;
  while ((rc = st.step()) == SQLITE_ROW) {
    ExperienceInfo e;
    e.id = sqlite3_column_int64(st.s, 0);
    // The uuid names an experience (a journal merge finds its own by it): NULL is an error. The
    // other columns are descriptions: NULL reads as empty.
    if (column_null(st.s, 1)) return Result::error(path_ + ": experience " + std::to_string(e.id) + " has no uuid (NULL)");
    e.uuid = column_text(st.s, 1);
    e.created = column_text(st.s, 2);
    e.conditions = column_text(st.s, 3);
    e.source = column_text(st.s, 4);
    e.cues = column_text(st.s, 5);
    out.push_back(e);
  }
  if (rc != SQLITE_DONE) return step_error("experiences");
  return {};
}

Result MapDb::landmarks(std::int64_t node, std::vector<StoredLandmark>& out) const {
  Stmt st(db_, "SELECT blob FROM landmarks WHERE node = ?");
  sqlite3_bind_int64(st.s, 1, node);
  const int rc = st.step();
  if (rc == SQLITE_DONE) return Result::error(path_ + ": node " + std::to_string(node) + " has no landmarks");
  if (rc != SQLITE_ROW) return step_error(("landmarks of node " + std::to_string(node)).c_str());
  const auto* p = static_cast<const std::uint8_t*>(sqlite3_column_blob(st.s, 0));
  const std::string err = decode_landmarks(p, std::size_t(sqlite3_column_bytes(st.s, 0)), out);
  if (!err.empty()) return Result::error(path_ + ": node " + std::to_string(node) + ": " + err);
  return {};
}

Result MapDb::patch_bank(std::int64_t node, std::vector<PatchLandmark>& out) const {
  out.clear();
  if (version_ < 3) return {};  // an older map, opened read-only
  Stmt st(db_, "SELECT blob FROM patch_banks WHERE node = ?");
  sqlite3_bind_int64(st.s, 1, node);
  const int rc = st.step();
  if (rc == SQLITE_DONE) return {};
  if (rc != SQLITE_ROW) return step_error(("patch bank of node " + std::to_string(node)).c_str());
  const auto* p = static_cast<const std::uint8_t*>(sqlite3_column_blob(st.s, 0));
  const std::string err = decode_patch_bank(p, std::size_t(sqlite3_column_bytes(st.s, 0)), out);
  if (!err.empty()) return Result::error(path_ + ": node " + std::to_string(node) + ": " + err);
  return {};
}

Result MapDb::patch_ref(std::int64_t node, std::int64_t& place, Eigen::Isometry3d& T, bool& found) const {
  found = false;
  place = 0;
  T = Eigen::Isometry3d::Identity();
  if (version_ < 3) return {};
  Stmt st(db_, "SELECT place, transform FROM patch_refs WHERE node = ?");
  sqlite3_bind_int64(st.s, 1, node);
  const int rc = st.step();
  if (rc == SQLITE_DONE) return {};
  if (rc != SQLITE_ROW) return step_error(("patch reference of node " + std::to_string(node)).c_str());
  if (sqlite3_column_bytes(st.s, 1) != kTransformBytes)
    return Result::error(path_ + ": node " + std::to_string(node) + ": malformed patch reference");
  place = sqlite3_column_int64(st.s, 0);
  T = transform_from_blob(sqlite3_column_blob(st.s, 1));
  found = true;
  return {};
}

Result MapDb::patch_places(std::vector<std::int64_t>& out) const {
  out.clear();
  if (version_ < 3) return {};
  Stmt st(db_, "SELECT node FROM patch_banks ORDER BY node");
  int rc;
  while ((rc = st.step()) == SQLITE_ROW) out.push_back(sqlite3_column_int64(st.s, 0));
  if (rc != SQLITE_DONE) return step_error("patch places");
  return {};
}

Result MapDb::patch_detector_count(std::int64_t& n) const {
  n = 0;
  if (version_ < 3) return {};
  Stmt st(db_, "SELECT node, blob FROM patch_banks");
  std::vector<PatchLandmark> bank;
  int rc;
  while ((rc = st.step()) == SQLITE_ROW) {
    const std::string err = decode_patch_bank(static_cast<const std::uint8_t*>(sqlite3_column_blob(st.s, 1)),
                                              std::size_t(sqlite3_column_bytes(st.s, 1)), bank);
    if (!err.empty()) return Result::error(path_ + ": node " + std::to_string(sqlite3_column_int64(st.s, 0)) + ": " + err);
    n += std::int64_t(bank.size());
  }
  if (rc != SQLITE_DONE) return step_error("patch banks");
  return {};
}

Result MapDb::load_graph(GraphArrays& g) const {
  g = GraphArrays{};
  std::vector<std::vector<GraphEdge>> adj;
  {
    Stmt st(db_, "SELECT id FROM nodes ORDER BY id");
    int rc;
    while ((rc = st.step()) == SQLITE_ROW) g.node_ids.push_back(sqlite3_column_int64(st.s, 0));
    if (rc != SQLITE_DONE) return step_error("nodes");
  }
  adj.resize(g.node_ids.size());
  const auto index = [&](std::int64_t id) -> long {
    auto it = std::lower_bound(g.node_ids.begin(), g.node_ids.end(), id);
    return it != g.node_ids.end() && *it == id ? long(it - g.node_ids.begin()) : -1;
  };
  // Every edge is checked as verify checks it (checksum, values): export, build and merge read the
  // graph here, so a bad edge stops them with its name.
  Stmt st(db_, edges_select(version_));
  EdgeRow e;
  int rc;
  while ((rc = st.step()) == SQLITE_ROW) {
    if (const std::string why = read_edge(st.s, version_ >= 5, e); !why.empty()) return Result::error(path_ + ": " + why);
    const long a = index(e.src), b = index(e.dst);
    if (a < 0 || b < 0) return Result::error(path_ + ": edge " + std::to_string(e.id) + " names a missing node");
    adj[std::size_t(a)].push_back(GraphEdge::make(std::uint32_t(b), EdgeKind(e.kind), e.T));
    adj[std::size_t(b)].push_back(GraphEdge::make(std::uint32_t(a), EdgeKind(e.kind), e.T.inverse()));
  }
  if (rc != SQLITE_DONE) return step_error("edges");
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
  int rc;
  while ((rc = st.step()) == SQLITE_ROW)
    out.push_back({sqlite3_column_int64(st.s, 0), sqlite3_column_int64(st.s, 1), sqlite3_column_int(st.s, 2),
                   sqlite3_column_double(st.s, 3)});
  if (rc != SQLITE_DONE) return step_error("nodes");
  return {};
}

Result MapDb::edges(std::vector<EdgeRecord>& out) const {
  out.clear();
  Stmt st(db_, edges_select(version_));
  EdgeRow e;
  int rc;
  while ((rc = st.step()) == SQLITE_ROW) {  // checked as load_graph and verify check them
    if (const std::string why = read_edge(st.s, version_ >= 5, e); !why.empty()) return Result::error(path_ + ": " + why);
    out.push_back({e.id, e.src, e.dst, EdgeKind(e.kind), e.T, e.covariance});
  }
  if (rc != SQLITE_DONE) return step_error("edges");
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
  int rc;
  while ((rc = st.step()) == SQLITE_ROW)
    out.push_back({sqlite3_column_int64(st.s, 0), sqlite3_column_int64(st.s, 1), sqlite3_column_int64(st.s, 2),
                   sqlite3_column_double(st.s, 3)});
  if (rc != SQLITE_DONE) return step_error("path edges");
  return {};
}

Result MapDb::path_id(const std::string& name, std::int64_t& id) const {
  id = 0;
  Stmt st(db_, "SELECT id FROM paths WHERE name = ? ORDER BY id LIMIT 1");
  sqlite3_bind_text(st.s, 1, name.c_str(), -1, SQLITE_TRANSIENT);
  const int rc = st.step();
  if (rc == SQLITE_ROW) id = sqlite3_column_int64(st.s, 0);
  else if (rc != SQLITE_DONE) return step_error("paths");
  return {};
}

Result MapDb::bytes_by_table(std::vector<std::pair<std::string, std::int64_t>>& out) const {
  out.clear();
  Stmt st(db_, "SELECT name, SUM(pgsize) FROM dbstat GROUP BY name ORDER BY 2 DESC, 1");
  if (!st) return Result::error(path_ + ": table sizes unavailable: " + sqlite3_errmsg(db_));
  int rc;
  while ((rc = st.step()) == SQLITE_ROW) out.push_back({column_text(st.s, 0), sqlite3_column_int64(st.s, 1)});
  if (rc != SQLITE_DONE) return step_error("table sizes");
  return {};
}

Result MapDb::verify(std::vector<std::string>* notes) const {
  if (!db_) return Result::error(path_ + ": not open");
  {
    Stmt st(db_, "PRAGMA integrity_check");
    const int rc = st.step();
    if (rc != SQLITE_ROW) return step_error("SQLite integrity check");
    if (const std::string first = column_text(st.s, 0); first != "ok")
      return Result::error(path_ + ": SQLite integrity check failed: " + first);
  }
  const int v = schema_version();
  if (v != version_ || v < 1 || v > kSchemaVersion || (v < kSchemaVersion && !read_only_))
    return Result::error(path_ + ": unexpected schema version " + std::to_string(v));
  if (auto r = check_schema(v); !r) return r;
  if (v < kSchemaVersion && notes)
    notes->push_back("schema " + std::to_string(v) + ", older than this build's " + std::to_string(kSchemaVersion) +
                     ": verified read-only as it is (its edges carry no checksum; the next write, dub4-map build or "
                     "merge, migrates it)");
  {
    Stmt st(db_, "PRAGMA foreign_key_check");
    const int rc = st.step();
    if (rc == SQLITE_ROW) return Result::error(path_ + ": foreign key violation in table " + column_text(st.s, 0));
    if (rc != SQLITE_DONE) return step_error("foreign key check");
  }
  {  // text columns a NOT NULL the file's records can still break
    Stmt st(db_, v >= 2 ? "SELECT id FROM experiences WHERE uuid IS NULL OR created IS NULL OR conditions IS NULL OR "
                          "source IS NULL OR cues IS NULL ORDER BY id LIMIT 1"
                        : "SELECT id FROM experiences WHERE uuid IS NULL OR created IS NULL OR conditions IS NULL OR "
                          "source IS NULL ORDER BY id LIMIT 1");
    int rc = st.step();
    if (rc == SQLITE_ROW)
      return Result::error(path_ + ": experience " + std::to_string(sqlite3_column_int64(st.s, 0)) + ": a NULL text column");
    if (rc != SQLITE_DONE) return step_error("experiences");
    Stmt meta(db_, "SELECT key FROM map_meta WHERE key IS NULL OR value IS NULL LIMIT 1");
    rc = meta.step();
    if (rc == SQLITE_ROW) return Result::error(path_ + ": map metadata " + column_text(meta.s, 0) + ": NULL");
    if (rc != SQLITE_DONE) return step_error("map metadata");
  }
  {  // every edge: checksum (schema 5 on), values, both nodes present
    Stmt st(db_, std::string("SELECT d.id, d.src, d.dst, d.kind, d.transform, d.covariance, ") +
                     (v >= 5 ? "d.crc" : "0") +
                     ", a.id IS NOT NULL AND b.id IS NOT NULL FROM edges d LEFT JOIN nodes a ON a.id = d.src "
                     "LEFT JOIN nodes b ON b.id = d.dst ORDER BY d.id");
    EdgeRow e;
    int rc;
    while ((rc = st.step()) == SQLITE_ROW) {
      if (const std::string why = read_edge(st.s, v >= 5, e); !why.empty()) return Result::error(path_ + ": " + why);
      if (!sqlite3_column_int(st.s, 7)) return Result::error(path_ + ": edge " + std::to_string(e.id) + " names a missing node");
    }
    if (rc != SQLITE_DONE) return step_error("edges");
  }
  {
    Stmt st(db_, "SELECT node, blob FROM landmarks");
    std::vector<StoredLandmark> tmp;
    int rc;
    while ((rc = st.step()) == SQLITE_ROW) {
      const std::string err = decode_landmarks(static_cast<const std::uint8_t*>(sqlite3_column_blob(st.s, 1)),
                                               std::size_t(sqlite3_column_bytes(st.s, 1)), tmp);
      if (!err.empty()) return Result::error(path_ + ": node " + std::to_string(sqlite3_column_int64(st.s, 0)) + ": " + err);
    }
    if (rc != SQLITE_DONE) return step_error("landmarks");
  }
  if (v >= 3) {
    Stmt banks(db_, "SELECT node, blob FROM patch_banks");
    std::vector<PatchLandmark> bank;
    int rc;
    while ((rc = banks.step()) == SQLITE_ROW) {
      const std::string err = decode_patch_bank(static_cast<const std::uint8_t*>(sqlite3_column_blob(banks.s, 1)),
                                                std::size_t(sqlite3_column_bytes(banks.s, 1)), bank);
      if (!err.empty())
        return Result::error(path_ + ": node " + std::to_string(sqlite3_column_int64(banks.s, 0)) + ": " + err);
    }
    if (rc != SQLITE_DONE) return step_error("patch banks");
    Stmt refs(db_, "SELECT r.node, r.place, r.transform, b.node IS NOT NULL FROM patch_refs r "
                   "LEFT JOIN patch_banks b ON b.node = r.place ORDER BY r.node");
    while ((rc = refs.step()) == SQLITE_ROW) {
      const std::string which = path_ + ": node " + std::to_string(sqlite3_column_int64(refs.s, 0)) + ": patch reference";
      if (!sqlite3_column_int(refs.s, 3))
        return Result::error(which + " to node " + std::to_string(sqlite3_column_int64(refs.s, 1)) +
                             ", which holds no patch bank");
      if (sqlite3_column_bytes(refs.s, 2) != kTransformBytes || !rigid(transform_from_blob(sqlite3_column_blob(refs.s, 2))))
        return Result::error(which + ": T_node_place is not a rigid transform");
    }
    if (rc != SQLITE_DONE) return step_error("patch references");
  }
  {
    PlaceVocabulary voc;
    bool found = false;
    if (auto r = vocabulary(voc, found); !r) return r;
  }
  // Graph connectivity: every experience is one chain, each node joined to the next by odometry.
  Stmt chain(db_, R"sql(
    SELECT e.id,
      (SELECT count(*) FROM nodes WHERE experience = e.id),
      (SELECT count(DISTINCT min(a.sequence, b.sequence)) FROM edges d
         JOIN nodes a ON a.id = d.src JOIN nodes b ON b.id = d.dst
        WHERE d.kind = 0 AND a.experience = e.id AND b.experience = e.id AND abs(a.sequence - b.sequence) = 1)
    FROM experiences e ORDER BY e.id)sql");
  int rc;
  while ((rc = chain.step()) == SQLITE_ROW) {
    const std::int64_t n = sqlite3_column_int64(chain.s, 1), linked = sqlite3_column_int64(chain.s, 2);
    if (n > 0 && linked < n - 1)
      return Result::error(path_ + ": experience " + std::to_string(sqlite3_column_int64(chain.s, 0)) +
                           " is broken: " + std::to_string(n - 1 - linked) + " of its " + std::to_string(n) +
                           " nodes are not joined to the next by odometry");
  }
  if (rc != SQLITE_DONE) return step_error("experience chains");
  return {};
}

}  // namespace dub4::mapstore
