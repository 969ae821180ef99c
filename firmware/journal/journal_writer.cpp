#include "firmware/journal/journal_writer.h"

#include <sqlite3.h>

#include <algorithm>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <random>

#include "mapstore/journal_merge.h"
#include "mapstore/landmark_blob.h"

namespace dub4::journal {
namespace {

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "journal blobs are little-endian doubles");

// Schema version 3 (mapstore::kJournalSchemaVersion). Nodes are named by journal row ids inside the
// journal; links name map nodes by NodeRef (bundle experience index, sequence) and carry the pod's
// covariance of their transform; path edges name either kind of node, map or journal (experiences.id,
// which the frame path assigns, and sequence). journal_meta may hold the pod's calibration, so the
// merge can match the journal's nodes against the map (loop closures along new experiences).
const char* const kSchema = R"sql(
CREATE TABLE journal_meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE experiences (
  id INTEGER PRIMARY KEY, started REAL NOT NULL, condition TEXT NOT NULL DEFAULT '', written TEXT NOT NULL);
CREATE TABLE nodes (
  id INTEGER PRIMARY KEY, experience INTEGER NOT NULL REFERENCES experiences(id) ON DELETE CASCADE,
  sequence INTEGER NOT NULL, timestamp REAL NOT NULL, landmarks BLOB NOT NULL, UNIQUE (experience, sequence));
CREATE TABLE odometry (
  src INTEGER NOT NULL REFERENCES nodes(id) ON DELETE CASCADE,
  dst INTEGER PRIMARY KEY REFERENCES nodes(id) ON DELETE CASCADE,
  transform BLOB NOT NULL CHECK (length(transform) = 96), covariance BLOB NOT NULL CHECK (length(covariance) = 288));
CREATE TABLE links (
  experience INTEGER NOT NULL REFERENCES experiences(id) ON DELETE CASCADE,
  kind TEXT NOT NULL CHECK (kind IN ('anchor', 'resume')),
  map_experience INTEGER NOT NULL, map_sequence INTEGER NOT NULL,
  transform BLOB NOT NULL CHECK (length(transform) = 96), covariance BLOB NOT NULL CHECK (length(covariance) = 288),
  PRIMARY KEY (experience, kind));
CREATE TABLE path_edges (
  id INTEGER PRIMARY KEY,
  src_kind TEXT NOT NULL CHECK (src_kind IN ('map', 'journal')), src_experience INTEGER NOT NULL, src_sequence INTEGER NOT NULL,
  dst_kind TEXT NOT NULL CHECK (dst_kind IN ('map', 'journal')), dst_experience INTEGER NOT NULL, dst_sequence INTEGER NOT NULL,
  timestamp REAL NOT NULL);
)sql";

// No foreign key from path_edges to experiences: an edge may name an experience whose write failed
// (disk full) after the edge was queued; the merge skips such edges.
const char* kind_name(NodeKind k) { return k == NodeKind::Journal ? "journal" : "map"; }

// Into the caller's buffer: the writer thread builds no strings.
void now_utc(char (&b)[32]) {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  if (!std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%SZ", &tm)) b[0] = 0;
}

// RFC 4122 version 4: the journal's identity, by which the host remembers it was merged.
std::string random_uuid() {
  std::random_device rd;
  std::uint8_t b[16];
  for (int i = 0; i < 16; i += 4) {
    const std::uint32_t v = rd();
    std::memcpy(b + i, &v, 4);
  }
  b[6] = std::uint8_t((b[6] & 0x0F) | 0x40);
  b[8] = std::uint8_t((b[8] & 0x3F) | 0x80);
  char s[37];
  std::snprintf(s, sizeof s, "%02x%02x%02x%02x-%02x%02x-%02x%02x-%02x%02x-%02x%02x%02x%02x%02x%02x", b[0], b[1], b[2],
                b[3], b[4], b[5], b[6], b[7], b[8], b[9], b[10], b[11], b[12], b[13], b[14], b[15]);
  return s;
}

std::string hex64(std::uint64_t v) {
  char b[17];
  std::snprintf(b, sizeof b, "%016" PRIx64, v);
  return b;
}

// The host map's layout: [R | t] 3x4 row-major, then the 6x6 covariance row-major.
void pack(const Eigen::Isometry3d& T, double out[12]) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) out[r * 4 + c] = T.matrix()(r, c);
}
void pack(const Eigen::Matrix<double, 6, 6>& C, double out[36]) {
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c) out[r * 6 + c] = C(r, c);
}

bool exec(sqlite3* db, const char* sql) { return sqlite3_exec(db, sql, nullptr, nullptr, nullptr) == SQLITE_OK; }

// The calibration as journal_meta stores it: every value in full precision (%.17g), so the merge reads
// back exactly the camera the pod had (mapstore/journal_merge.cpp parses it and checks its hash).
std::string calibration_text(const StereoCalib& c) {
  std::string s;
  char b[40];
  const auto put = [&](double v) {
    std::snprintf(b, sizeof b, s.empty() ? "%.17g" : " %.17g", v);
    s += b;
  };
  put(c.width), put(c.height), put(c.fx), put(c.fy), put(c.cx), put(c.cy), put(c.baseline);
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 4; ++k) put(c.T_vehicle_camera.matrix()(r, k));
  return s;
}

int pragma_int(sqlite3* db, const char* sql) {  // -1 when it cannot be read
  sqlite3_stmt* st = nullptr;
  int v = -1;
  if (sqlite3_prepare_v2(db, sql, -1, &st, nullptr) == SQLITE_OK && sqlite3_step(st) == SQLITE_ROW) v = sqlite3_column_int(st, 0);
  sqlite3_finalize(st);
  return v;
}

}  // namespace

JournalWriter::~JournalWriter() { close(); }

void JournalWriter::close() {
  for (sqlite3_stmt** st : {&insert_experience_, &insert_node_, &insert_odometry_, &insert_link_, &insert_path_edge_,
                            &begin_, &commit_, &rollback_}) {
    sqlite3_finalize(*st);
    *st = nullptr;
  }
  if (db_) sqlite3_close(db_);  // the last connection checkpoints the WAL into the file and removes it
  db_ = nullptr;
}

hal::Status JournalWriter::open(const std::string& path, const JournalIdentity& id, long long max_file_bytes,
                                std::size_t max_landmarks_per_node) {
  close();
  path_ = path;
  if (sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr) != SQLITE_OK) {
    hal::Status s = hal::Status::error("%s: cannot open journal: %s", path.c_str(), db_ ? sqlite3_errmsg(db_) : "out of memory");
    close();
    return s;
  }
  sqlite3_extended_result_codes(db_, 1);
  // WAL: a crash loses at most the transaction being written, never a committed experience;
  // NORMAL: no fsync per commit on the pod's flash, still consistent after power loss.
  if (!exec(db_, "PRAGMA foreign_keys = ON; PRAGMA journal_mode = WAL; PRAGMA synchronous = NORMAL;")) {
    hal::Status s = hal::Status::error("%s: not a usable SQLite file: %s", path.c_str(), sqlite3_errmsg(db_));
    close();
    return s;
  }
  // The page cache SQLite may hold (negative: KiB), so the writer's SQLite memory has a bound.
  {
    char sql[64];
    std::snprintf(sql, sizeof sql, "PRAGMA cache_size = -%d", std::max(1, int(kCacheBytes / 1024)));
    exec(db_, sql);
  }
  if (max_file_bytes > 0) {  // SQLite then fails writes with SQLITE_FULL, exactly like a full flash
    const long long pages = max_file_bytes / pragma_int(db_, "PRAGMA page_size");
    char sql[64];
    std::snprintf(sql, sizeof sql, "PRAGMA max_page_count = %lld", pages > 0 ? pages : 1);
    exec(db_, sql);
  }
  const int version = pragma_int(db_, "PRAGMA user_version");
  hal::Status s;
  if (version == 0) s = create_schema(id);
  else s = check_identity(id);  // first: is it a journal at all (a host map has a user_version too)
  // Another version is never appended to: an older journal is still mergeable, a newer one needs a newer build.
  if (s && version != 0 && version != mapstore::kJournalSchemaVersion)
    s = hal::Status::error("%s: journal schema version %d, this build writes %d: merge it and start a new one",
                           path.c_str(), version, mapstore::kJournalSchemaVersion);
  if (s) s = read_next_experience_id();
  if (!s) {
    close();
    return s;
  }
  const char* sql[] = {
      "INSERT INTO experiences (id, started, condition, written) VALUES (?, ?, ?, ?)",
      "INSERT INTO nodes (experience, sequence, timestamp, landmarks) VALUES (?, ?, ?, ?)",
      "INSERT INTO odometry (src, dst, transform, covariance) VALUES (?, ?, ?, ?)",
      "INSERT INTO links (experience, kind, map_experience, map_sequence, transform, covariance) VALUES (?, ?, ?, ?, ?, ?)",
      ("INSERT INTO path_edges (src_kind, src_experience, src_sequence, dst_kind, dst_experience, dst_sequence, timestamp) "
       "VALUES (?, ?, ?, ?, ?, ?, ?)"),
      "BEGIN IMMEDIATE", "COMMIT", "ROLLBACK"};
  sqlite3_stmt** out[] = {&insert_experience_, &insert_node_, &insert_odometry_, &insert_link_, &insert_path_edge_,
                          &begin_, &commit_, &rollback_};
  for (int i = 0; i < 8; ++i)
    if (sqlite3_prepare_v2(db_, sql[i], -1, out[i], nullptr) != SQLITE_OK) {
      s = hal::Status::error("%s: journal statements: %s", path.c_str(), sqlite3_errmsg(db_));
      close();
      return s;
    }
  blob_.assign(mapstore::max_landmark_blob_size(max_landmarks_per_node), 0);
  return s;
}

hal::Status JournalWriter::create_schema(const JournalIdentity& id) {
  {
    sqlite3_stmt* st = nullptr;
    const bool empty = sqlite3_prepare_v2(db_, "SELECT count(*) FROM sqlite_master", -1, &st, nullptr) == SQLITE_OK &&
                       sqlite3_step(st) == SQLITE_ROW && sqlite3_column_int(st, 0) == 0;
    sqlite3_finalize(st);
    if (!empty) return hal::Status::error("%s: not a dub4 journal (foreign tables, no version): left untouched", path_.c_str());
  }
  uuid_ = random_uuid();
  char created[32];
  now_utc(created);
  const std::pair<const char*, std::string> meta[] = {
      {"format", mapstore::kJournalFormat}, {"uuid", uuid_},     {"map_revision", std::to_string(id.map_revision)},
      {"calib_hash", hex64(id.calib_hash)}, {"pod_id", id.pod_id}, {"created", created}};
  bool ok = exec(db_, "BEGIN IMMEDIATE") && exec(db_, kSchema);
  sqlite3_stmt* st = nullptr;
  ok = ok && sqlite3_prepare_v2(db_, "INSERT INTO journal_meta (key, value) VALUES (?, ?)", -1, &st, nullptr) == SQLITE_OK;
  const auto put = [&](const char* key, const std::string& value) {
    sqlite3_reset(st);
    sqlite3_bind_text(st, 1, key, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 2, value.c_str(), -1, SQLITE_TRANSIENT);
    return sqlite3_step(st) == SQLITE_DONE;
  };
  for (const auto& [key, value] : meta) ok = ok && put(key, value);
  if (id.calibration) ok = ok && put("calibration", calibration_text(*id.calibration));
  sqlite3_finalize(st);
  ok = ok && exec(db_, ("PRAGMA user_version = " + std::to_string(mapstore::kJournalSchemaVersion)).c_str()) &&
       exec(db_, "COMMIT");
  if (ok) return {};
  hal::Status s = hal::Status::error("%s: cannot create the journal: %s", path_.c_str(), sqlite3_errmsg(db_));
  if (!sqlite3_get_autocommit(db_)) exec(db_, "ROLLBACK");
  return s;
}

hal::Status JournalWriter::check_identity(const JournalIdentity& id) {
  std::string format, revision, calib, pod;
  sqlite3_stmt* st = nullptr;
  if (sqlite3_prepare_v2(db_, "SELECT key, value FROM journal_meta", -1, &st, nullptr) != SQLITE_OK)
    return hal::Status::error("%s: not a dub4 journal (%s)", path_.c_str(), sqlite3_errmsg(db_));
  while (sqlite3_step(st) == SQLITE_ROW) {
    const std::string key = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
    const std::string value = reinterpret_cast<const char*>(sqlite3_column_text(st, 1));
    if (key == "format") format = value;
    else if (key == "uuid") uuid_ = value;
    else if (key == "map_revision") revision = value;
    else if (key == "calib_hash") calib = value;
    else if (key == "pod_id") pod = value;
  }
  sqlite3_finalize(st);
  if (format != mapstore::kJournalFormat || uuid_.empty())
    return hal::Status::error("%s: not a dub4 journal (format '%s')", path_.c_str(), format.c_str());
  // NodeRefs and merges assume one map and one camera per journal: a changed one needs a new journal.
  if (revision != std::to_string(id.map_revision) || calib != hex64(id.calib_hash) || pod != id.pod_id)
    return hal::Status::error(
        "%s: journal was recorded by pod '%s' against map revision %s, calibration %s (now '%s', %llu, %s): merge "
        "it and start a new one",
        path_.c_str(), pod.c_str(), revision.c_str(), calib.c_str(), id.pod_id.c_str(),
        (unsigned long long)id.map_revision, hex64(id.calib_hash).c_str());
  return {};
}

// Past every id the journal has used, written or named by a path edge (its experience may have been
// lost): a reopened journal must never give a new experience an id an old path edge names.
hal::Status JournalWriter::read_next_experience_id() {
  const int v = pragma_int(db_,
                           "SELECT 1 + max((SELECT coalesce(max(id), 0) FROM experiences),"
                           " (SELECT coalesce(max(src_experience), 0) FROM path_edges WHERE src_kind = 'journal'),"
                           " (SELECT coalesce(max(dst_experience), 0) FROM path_edges WHERE dst_kind = 'journal'))");
  if (v < 1) return hal::Status::error("%s: cannot read the journal's experience ids: %s", path_.c_str(), sqlite3_errmsg(db_));
  next_experience_id_ = std::uint32_t(v);
  return {};
}

bool JournalWriter::step_done(sqlite3_stmt* st) {
  const bool ok = sqlite3_step(st) == SQLITE_DONE;
  sqlite3_reset(st);
  return ok;
}

bool JournalWriter::fail(const char* what, char* err, std::size_t n) {
  std::snprintf(err, n, "%s: %s: %s", path_.c_str(), what, sqlite3_errmsg(db_));
  if (!sqlite3_get_autocommit(db_)) step_done(rollback_);  // SQLite may already have rolled back (SQLITE_FULL)
  return false;
}

bool JournalWriter::write_experience(const ExperienceSlot& s, char* err, std::size_t n) {
  if (!db_) return std::snprintf(err, n, "journal not open"), false;
  if (!step_done(begin_)) return fail("begin experience", err, n);
  char written[32];
  now_utc(written);
  const sqlite3_int64 experience = s.id;
  sqlite3_bind_int64(insert_experience_, 1, experience);
  sqlite3_bind_double(insert_experience_, 2, s.start_time);
  sqlite3_bind_text(insert_experience_, 3, s.condition, -1, SQLITE_STATIC);
  sqlite3_bind_text(insert_experience_, 4, written, -1, SQLITE_STATIC);
  if (!step_done(insert_experience_)) return fail("new experience", err, n);
  double tf[12], cv[36];
  sqlite3_int64 prev = -1;
  for (std::size_t i = 0; i < s.nodes.size(); ++i) {
    const JournalNode& node = s.nodes[i];
    // Into the buffer sized at open for the largest node the frame path keeps.
    const std::size_t bytes = mapstore::encode_landmarks(s.landmarks.data() + node.first_landmark, node.landmark_count,
                                                         blob_.data(), blob_.size());
    if (!bytes) {
      std::snprintf(err, n, "%s: node of %u landmarks: more than the journal's node capacity", path_.c_str(),
                    unsigned(node.landmark_count));
      step_done(rollback_);
      return false;
    }
    sqlite3_bind_int64(insert_node_, 1, experience);
    sqlite3_bind_int64(insert_node_, 2, sqlite3_int64(i));
    sqlite3_bind_double(insert_node_, 3, node.time);
    sqlite3_bind_blob(insert_node_, 4, blob_.data(), int(bytes), SQLITE_STATIC);
    if (!step_done(insert_node_)) return fail("node", err, n);
    const sqlite3_int64 id = sqlite3_last_insert_rowid(db_);
    if (prev >= 0) {
      pack(node.T_prev_this, tf);
      pack(node.covariance, cv);
      sqlite3_bind_int64(insert_odometry_, 1, prev);
      sqlite3_bind_int64(insert_odometry_, 2, id);
      sqlite3_bind_blob(insert_odometry_, 3, tf, sizeof tf, SQLITE_STATIC);
      sqlite3_bind_blob(insert_odometry_, 4, cv, sizeof cv, SQLITE_STATIC);
      if (!step_done(insert_odometry_)) return fail("odometry edge", err, n);
    }
    prev = id;
  }
  const auto link = [&](const char* kind, NodeRef ref, const Eigen::Isometry3d& T, const Eigen::Matrix<double, 6, 6>& C) {
    pack(T, tf);
    pack(C, cv);
    sqlite3_bind_int64(insert_link_, 1, experience);
    sqlite3_bind_text(insert_link_, 2, kind, -1, SQLITE_STATIC);
    sqlite3_bind_int64(insert_link_, 3, ref.experience);
    sqlite3_bind_int64(insert_link_, 4, ref.sequence);
    sqlite3_bind_blob(insert_link_, 5, tf, sizeof tf, SQLITE_STATIC);
    sqlite3_bind_blob(insert_link_, 6, cv, sizeof cv, SQLITE_STATIC);
    return step_done(insert_link_);
  };
  if (!link("anchor", s.anchor, s.T_anchor_first, s.cov_anchor_first)) return fail("anchor link", err, n);
  if (s.resumed && !link("resume", s.resume, s.T_last_resume, s.cov_last_resume)) return fail("resume link", err, n);
  if (!step_done(commit_)) return fail("commit experience", err, n);
  return true;
}

bool JournalWriter::write_path_edges(const PathEdgeRecord* e, std::size_t count, char* err, std::size_t n) {
  if (!db_) return std::snprintf(err, n, "journal not open"), false;
  if (!step_done(begin_)) return fail("begin path edges", err, n);
  for (std::size_t i = 0; i < count; ++i) {
    sqlite3_bind_text(insert_path_edge_, 1, kind_name(e[i].from.kind), -1, SQLITE_STATIC);
    sqlite3_bind_int64(insert_path_edge_, 2, e[i].from.experience);
    sqlite3_bind_int64(insert_path_edge_, 3, e[i].from.sequence);
    sqlite3_bind_text(insert_path_edge_, 4, kind_name(e[i].to.kind), -1, SQLITE_STATIC);
    sqlite3_bind_int64(insert_path_edge_, 5, e[i].to.experience);
    sqlite3_bind_int64(insert_path_edge_, 6, e[i].to.sequence);
    sqlite3_bind_double(insert_path_edge_, 7, e[i].time);
    if (!step_done(insert_path_edge_)) return fail("path edge", err, n);
  }
  if (!step_done(commit_)) return fail("commit path edges", err, n);
  return true;
}

}  // namespace dub4::journal
