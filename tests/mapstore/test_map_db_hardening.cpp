// Issue 14, "the host map can lie to verify": each case the probe found, as a regression test. The
// adversarial databases are made here with sqlite3 directly. verify and the readers must refuse them
// by name, never crash, never report "ok", and a read-only open must never change the file.
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>

#include "mapstore/bundle_writer.h"
#include "mapstore/map_bundle.h"
#include "mapstore/map_db.h"

using namespace dub4;
using namespace dub4::mapstore;

namespace {

std::string temp_db(const std::string& name) {
  const auto p = std::filesystem::temp_directory_path() / ("dub4_hardening_" + name + "_" + std::to_string(::getpid()) + ".db");
  for (const char* s : {"", "-wal", "-shm", "-journal"}) std::filesystem::remove(p.string() + s);
  return p.string();
}

void remove_db(const std::string& p) {
  for (const char* s : {"", "-wal", "-shm", "-journal"}) std::filesystem::remove(p + s);
}

std::string read_bytes(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}

// Runs SQL on the file with sqlite3 itself, as whoever made the adversarial file would.
void raw_exec(const std::string& path, const std::string& sql) {
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &raw), SQLITE_OK);
  char* err = nullptr;
  EXPECT_EQ(sqlite3_exec(raw, sql.c_str(), nullptr, nullptr, &err), SQLITE_OK) << (err ? err : "") << " in " << sql;
  sqlite3_free(err);
  sqlite3_close(raw);
}

std::vector<StoredLandmark> some_landmarks(int n, int seed) {
  std::vector<StoredLandmark> v(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    v[std::size_t(i)].X = Eigen::Vector4f(float(i), float(seed), 1.5f, 1.0f);
    v[std::size_t(i)].descriptor.brief.bits = {std::uint64_t(i) * 77 + std::uint64_t(seed), 1, 2, 3};
  }
  return v;
}

Eigen::Isometry3d forward(double metres) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation().x() = metres;
  return T;
}

// A good map of one experience: a chain of n nodes 1 m apart, with a calibration hash (exportable).
void make_map(const std::string& path, int n, int landmarks = 20) {
  MapDb db;
  ASSERT_TRUE(db.open(path, true).ok);
  ASSERT_TRUE(db.set_meta("calib_hash", "1234abcd5678ef00").ok);
  std::int64_t exp = 0, prev = 0;
  ASSERT_TRUE(db.begin_experience("e1", "overcast", "test", exp).ok);
  for (int i = 0; i < n; ++i) {
    std::int64_t id = 0;
    ASSERT_TRUE(db.add_node(exp, i, i * 0.1, id).ok);
    ASSERT_TRUE(db.put_landmarks(id, some_landmarks(landmarks, i)).ok);
    if (i) {
      ASSERT_TRUE(db.add_edge(prev, id, EdgeKind::Odometry, forward(1.0), Eigen::Matrix<double, 6, 6>::Identity() * 0.01).ok);
    }
    prev = id;
  }
  ASSERT_TRUE(db.commit_experience().ok);
}

std::string blob_hex(const double* v, int n) {
  static const char* hex = "0123456789ABCDEF";
  std::string s = "X'";
  const auto* p = reinterpret_cast<const unsigned char*>(v);
  for (int i = 0; i < n * 8; ++i) s += hex[p[i] >> 4], s += hex[p[i] & 15];
  return s + "'";
}

// Rewrites the first edge's transform and covariance with sqlite3, with its checksum recomputed (as a
// buggy writer would write it, so only the value checks can tell).
void rewrite_first_edge(const std::string& path, const double (&tf)[12], const double (&cv)[36], bool fix_crc = true) {
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &raw), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(raw, "SELECT id, src, dst, kind FROM edges ORDER BY id LIMIT 1", -1, &st, nullptr), SQLITE_OK);
  ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
  const std::int64_t id = sqlite3_column_int64(st, 0), src = sqlite3_column_int64(st, 1), dst = sqlite3_column_int64(st, 2);
  const int kind = sqlite3_column_int(st, 3);
  sqlite3_finalize(st);
  sqlite3_close(raw);
  std::string sql = "UPDATE edges SET transform = " + blob_hex(tf, 12) + ", covariance = " + blob_hex(cv, 36);
  if (fix_crc) sql += ", crc = " + std::to_string(edge_crc(src, dst, kind, tf, cv));
  raw_exec(path, sql + " WHERE id = " + std::to_string(id));
}

void good_edge(double (&tf)[12], double (&cv)[36]) {
  for (int i = 0; i < 12; ++i) tf[i] = i % 5 == 0 ? 1.0 : 0.0;  // identity rotation
  tf[3] = 1.0;                                                  // 1 m forward
  for (int i = 0; i < 36; ++i) cv[i] = i % 7 == 0 ? 0.01 : 0.0;
}

// Every main file byte, and whether SQLite's side files exist: what "never modified" is checked on.
struct FileState {
  std::string bytes;
  bool journal = false;
  explicit FileState(const std::string& p) : bytes(read_bytes(p)), journal(std::filesystem::exists(p + "-journal")) {}
  bool operator==(const FileState& o) const { return bytes == o.bytes && journal == o.journal; }
};

}  // namespace

// Found: an empty or 1-byte file "verifies ok", and is rewritten into an empty map.
TEST(HostMapHardening, AnEmptyOrOneByteFileIsRefusedAndNeverRewritten) {
  for (const std::string& content : {std::string(), std::string("x"), std::string("SQLite format")}) {
    const std::string path = temp_db("short");
    std::ofstream(path, std::ios::binary) << content;
    const Result v = verify_map_file(path);
    EXPECT_FALSE(v.ok) << content.size() << " bytes verified ok";
    EXPECT_NE(v.message.find("not a dub4 map"), std::string::npos) << v.message;
    MapDb ro;
    EXPECT_FALSE(ro.open_read_only(path).ok);
    MapDb rw;  // a write open without create (export, merge) refuses it too
    EXPECT_FALSE(rw.open(path, false).ok);
    EXPECT_EQ(read_bytes(path), content) << "the file was rewritten";
    EXPECT_FALSE(std::filesystem::exists(path + "-wal"));
    remove_db(path);
  }
  // Only a create open makes a map, and only of a missing or empty file.
  const std::string path = temp_db("create");
  std::ofstream(path, std::ios::binary) << "";
  {
    MapDb db;
    ASSERT_TRUE(db.open(path, true).ok);
  }
  EXPECT_TRUE(verify_map_file(path).ok) << verify_map_file(path).message;
  remove_db(path);
  std::ofstream(path, std::ios::binary) << "x";
  MapDb db;
  EXPECT_FALSE(db.open(path, true).ok) << "a 1-byte file is not a map to create";
  EXPECT_EQ(read_bytes(path), "x");
  remove_db(path);
}

// Found: verify and info switch a foreign SQLite file to WAL.
TEST(HostMapHardening, AForeignSqliteFileIsRefusedAndNotSwitchedToWal) {
  const std::string path = temp_db("foreign");
  raw_exec(path, "CREATE TABLE people (name TEXT); INSERT INTO people VALUES ('someone');");
  const FileState before(path);
  ASSERT_EQ(before.bytes[18], 1) << "made in rollback-journal mode";
  const Result v = verify_map_file(path);
  EXPECT_FALSE(v.ok);
  EXPECT_NE(v.message.find("not a dub4 map"), std::string::npos) << v.message;
  MapDb rw;
  EXPECT_FALSE(rw.open(path, false).ok);
  MapDb create;
  EXPECT_FALSE(create.open(path, true).ok);
  EXPECT_TRUE(FileState(path) == before) << "the foreign file was modified";
  EXPECT_EQ(read_bytes(path)[18], 1) << "switched to WAL";
  EXPECT_FALSE(std::filesystem::exists(path + "-wal"));
  remove_db(path);
}

// Found: a DB with none of dub4's tables verifies ok.
TEST(HostMapHardening, ADatabaseWithoutDub4sSchemaIsRefused) {
  struct Case {
    const char* sql;
    const char* expect;
  };
  const Case foreign[] = {
      {"PRAGMA user_version = 5;", "table edges is missing"},         // no tables, but a version
      {"CREATE TABLE x (a); PRAGMA user_version = 4;", "is missing"},  // foreign tables and a version
  };
  for (const Case& c : foreign) {
    const std::string path = temp_db("schema");
    raw_exec(path, c.sql);
    const std::string before = read_bytes(path);
    const Result v = verify_map_file(path);
    EXPECT_FALSE(v.ok) << c.sql;
    EXPECT_NE(v.message.find(c.expect), std::string::npos) << c.sql << ": " << v.message;
    MapDb rw;
    EXPECT_FALSE(rw.open(path, false).ok) << c.sql;
    EXPECT_EQ(read_bytes(path), before) << c.sql;
    remove_db(path);
  }
  // A real map with one thing wrong in its schema.
  const Case edits[] = {
      {"ALTER TABLE edges DROP COLUMN covariance;", "table edges has"},
      {"ALTER TABLE nodes ADD COLUMN extra INTEGER;", "table nodes has"},
      {"CREATE TABLE mine (a);", "a table of its own, mine"},
      {"DROP TABLE landmarks;", "table landmarks is missing"},
      {"DELETE FROM map_meta WHERE key = 'format';", "no format 'dub4-map'"},
      {"UPDATE map_meta SET value = 'other' WHERE key = 'format';", "no format 'dub4-map'"},
  };
  for (const Case& c : edits) {
    const std::string path = temp_db("edited");
    make_map(path, 3);
    raw_exec(path, c.sql);
    const Result v = verify_map_file(path);
    EXPECT_FALSE(v.ok) << c.sql;
    EXPECT_NE(v.message.find(c.expect), std::string::npos) << c.sql << ": " << v.message;
    MapDb rw;
    EXPECT_FALSE(rw.open(path, false).ok) << c.sql;
    remove_db(path);
  }
}

// verify and info open read-only: a good map's file is not modified by them.
TEST(HostMapHardening, AReadOnlyOpenNeverModifiesAGoodMap) {
  const std::string path = temp_db("good");
  make_map(path, 5);
  ASSERT_FALSE(std::filesystem::exists(path + "-wal")) << "closed cleanly";
  const FileState before(path);
  std::vector<std::string> notes;
  const Result v = verify_map_file(path, &notes);
  EXPECT_TRUE(v.ok) << v.message;
  EXPECT_TRUE(notes.empty());
  {
    MapDb db;
    ASSERT_TRUE(db.open_read_only(path).ok);
    EXPECT_TRUE(db.read_only());
    std::vector<ExperienceInfo> exps;
    GraphArrays g;
    EXPECT_TRUE(db.experiences(exps).ok);
    EXPECT_TRUE(db.load_graph(g).ok);
    EXPECT_EQ(g.node_ids.size(), 5u);
    std::int64_t exp = 0;
    EXPECT_FALSE(db.begin_experience("x", "", "", exp).ok) << "a read-only map takes no writes";
  }
  EXPECT_TRUE(FileState(path) == before) << "a read-only open modified the map";
  remove_db(path);
}

// Found: edge records carry no checksum. Schema 5 gives them one: a changed byte is found.
TEST(HostMapHardening, EdgeRecordsCarryAChecksum) {
  const std::string path = temp_db("edge_crc");
  make_map(path, 4);
  double tf[12], cv[36];
  good_edge(tf, cv);
  tf[3] = 1.25;  // a plausible value, so only the checksum can tell
  rewrite_first_edge(path, tf, cv, /*fix_crc=*/false);
  const Result v = verify_map_file(path);
  EXPECT_FALSE(v.ok);
  EXPECT_NE(v.message.find("checksum mismatch"), std::string::npos) << v.message;
  MapDb db;
  ASSERT_TRUE(db.open_read_only(path).ok);
  GraphArrays g;
  EXPECT_FALSE(db.load_graph(g).ok) << "build, merge and export read the graph here";
  std::vector<EdgeRecord> edges;
  EXPECT_FALSE(db.edges(edges).ok);
  remove_db(path);
}

// Found: edge transforms with 1e300, NaN or non-rotation matrices pass verify and export.
TEST(HostMapHardening, EdgeValuesAreCheckedInVerifyAndEveryReaderAndWriter) {
  struct Case {
    const char* what;
    void (*edit)(double (&)[12], double (&)[36]);
    const char* expect;
  };
  const Case cases[] = {
      {"1e300 translation", [](double(&t)[12], double(&)[36]) { t[3] = 1e300; }, "translation"},
      {"NaN rotation", [](double(&t)[12], double(&)[36]) { t[5] = std::numeric_limits<double>::quiet_NaN(); }, "not finite"},
      {"inf translation", [](double(&t)[12], double(&)[36]) { t[7] = std::numeric_limits<double>::infinity(); }, "not finite"},
      {"scaled rotation", [](double(&t)[12], double(&)[36]) { t[0] = t[5] = t[10] = 2.0; }, "rotation"},
      {"reflection", [](double(&t)[12], double(&)[36]) { t[10] = -1.0; }, "rotation"},
      {"rotation off by 1e-5", [](double(&t)[12], double(&)[36]) { t[1] = 1e-5; }, "rotation"},
      {"NaN covariance", [](double(&)[12], double(&c)[36]) { c[8] = std::numeric_limits<double>::quiet_NaN(); }, "covariance is not finite"},
      {"asymmetric covariance", [](double(&)[12], double(&c)[36]) { c[1] = 0.005; }, "not symmetric"},
      {"negative covariance", [](double(&)[12], double(&c)[36]) { c[14] = -0.01; }, "positive semi-definite"},
      {"indefinite covariance", [](double(&)[12], double(&c)[36]) { c[1] = c[6] = 0.05; }, "positive semi-definite"},
  };
  for (const Case& c : cases) {
    const std::string path = temp_db("edge_values");
    make_map(path, 4);
    double tf[12], cv[36];
    good_edge(tf, cv);
    c.edit(tf, cv);
    rewrite_first_edge(path, tf, cv);
    const Result v = verify_map_file(path);
    EXPECT_FALSE(v.ok) << c.what;
    EXPECT_NE(v.message.find(c.expect), std::string::npos) << c.what << ": " << v.message;
    EXPECT_NE(v.message.find("edge "), std::string::npos) << c.what << ": names the edge: " << v.message;
    MapDb db;
    ASSERT_TRUE(db.open(path, false).ok) << c.what;
    GraphArrays g;
    const Result lg = db.load_graph(g);
    EXPECT_FALSE(lg.ok) << c.what;
    EXPECT_NE(lg.message.find(c.expect), std::string::npos) << c.what << ": " << lg.message;
    std::vector<EdgeRecord> edges;
    EXPECT_FALSE(db.edges(edges).ok) << c.what;
    // add_edge refuses the same values: no writer puts such an edge in a map.
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    Eigen::Matrix<double, 6, 6> C;
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 4; ++k) T.matrix()(r, k) = tf[r * 4 + k];
    for (int i = 0; i < 36; ++i) C(i / 6, i % 6) = cv[i];
    EXPECT_NE(edge_fault(T, C), nullptr) << c.what;
    std::int64_t exp = 0, a = 0, b = 0;
    ASSERT_TRUE(db.begin_experience("e2", "", "", exp).ok);
    ASSERT_TRUE(db.add_node(exp, 0, 0, a).ok);
    ASSERT_TRUE(db.add_node(exp, 1, 0, b).ok);
    const Result add = db.add_edge(a, b, EdgeKind::Odometry, T, C);
    EXPECT_FALSE(add.ok) << c.what;
    EXPECT_NE(add.message.find(c.expect), std::string::npos) << c.what << ": " << add.message;
    db.rollback();
    remove_db(path);
  }
  // Within tolerance: a rotation a float round trip away from orthonormal, a covariance with
  // rounding-level asymmetry and a zero one (a rigid prior) all pass.
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix().cast<float>().cast<double>();
  Eigen::Matrix<double, 6, 6> C = Eigen::Matrix<double, 6, 6>::Identity() * 1e-4;
  C(0, 1) = 1e-5, C(1, 0) = 1e-5 * (1 + 1e-12);
  EXPECT_EQ(edge_fault(T, C), nullptr);
  EXPECT_EQ(edge_fault(T, Eigen::Matrix<double, 6, 6>::Zero()), nullptr);
}

// The checksum is a schema migration (4 -> 5): an older map verifies read-only with a note and is
// left as it is; a write open migrates it, computing the checksums of the edges already there.
TEST(HostMapHardening, ASchemaFourMapVerifiesReadOnlyWithANoteAndGetsChecksumsOnAWriteOpen) {
  const std::string path = temp_db("schema4");
  make_map(path, 4);
  raw_exec(path, "ALTER TABLE edges DROP COLUMN crc; PRAGMA user_version = 4;");
  const FileState before(path);
  std::vector<std::string> notes;
  const Result v = verify_map_file(path, &notes);
  ASSERT_TRUE(v.ok) << v.message;
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_NE(notes[0].find("schema 4"), std::string::npos) << notes[0];
  EXPECT_NE(notes[0].find("no checksum"), std::string::npos) << notes[0];
  EXPECT_TRUE(FileState(path) == before) << "a read-only verify migrated the map";
  {
    MapDb ro;  // the readers handle the old schema as it is
    ASSERT_TRUE(ro.open_read_only(path).ok);
    EXPECT_EQ(ro.schema_version(), 4);
    GraphArrays g;
    ASSERT_TRUE(ro.load_graph(g).ok);
    EXPECT_EQ(g.edges.size(), 6u);
  }
  {
    MapDb rw;
    ASSERT_TRUE(rw.open(path, false).ok);
    EXPECT_EQ(rw.schema_version(), kSchemaVersion);
  }
  notes.clear();
  EXPECT_TRUE(verify_map_file(path, &notes).ok);
  EXPECT_TRUE(notes.empty());
  // The migrated checksums are real: a changed byte is found.
  double tf[12], cv[36];
  good_edge(tf, cv);
  tf[3] = 0.75;
  rewrite_first_edge(path, tf, cv, false);
  EXPECT_NE(verify_map_file(path).message.find("checksum mismatch"), std::string::npos);
  remove_db(path);
}

// Found: NULL text columns crash info, export, build and merge (strlen of NULL in
// MapDb::experiences and MapDb::get_meta). A file can hold NULLs in NOT NULL columns (the schema
// text edited after the rows were written): the descriptions read as empty, a NULL uuid is refused by
// name, and verify names the row.
TEST(HostMapHardening, NullTextColumnsReadAsEmptyOrAreRefusedNeverCrash) {
  const std::string path = temp_db("nulls");
  make_map(path, 3);
  // NULLs written while the columns were nullable, then the schema text put back as it was.
  const auto write_nulls = [&](const std::string& updates) {
    raw_exec(path,
             "CREATE TABLE saved AS SELECT name, sql FROM sqlite_master WHERE name IN ('experiences', 'map_meta');"
             "PRAGMA writable_schema = ON;"
             "UPDATE sqlite_master SET sql = replace(sql, 'NOT NULL', '') WHERE name IN ('experiences', 'map_meta');");
    raw_exec(path, updates);
    raw_exec(path,
             "PRAGMA writable_schema = ON;"
             "UPDATE sqlite_master SET sql = (SELECT sql FROM saved WHERE saved.name = sqlite_master.name) "
             "WHERE name IN ('experiences', 'map_meta');");
    raw_exec(path, "DROP TABLE saved;");
  };
  write_nulls("UPDATE experiences SET created = NULL, conditions = NULL, source = NULL, cues = NULL;"
              "UPDATE map_meta SET value = NULL WHERE key IN ('calib_hash', 'revision');");
  {
    MapDb db;
    ASSERT_TRUE(db.open_read_only(path).ok);
    std::vector<ExperienceInfo> exps;
    const Result r = db.experiences(exps);
    ASSERT_TRUE(r.ok) << r.message;
    ASSERT_EQ(exps.size(), 1u);
    EXPECT_EQ(exps[0].uuid, "e1");
    EXPECT_EQ(exps[0].created, "");
    EXPECT_EQ(exps[0].conditions, "");
    EXPECT_EQ(exps[0].cues, "");
    std::string value = "x";
    EXPECT_TRUE(db.get_meta("calib_hash", value).ok);
    EXPECT_EQ(value, "");
    EXPECT_EQ(db.revision(), 0);
    const Result v = db.verify();
    EXPECT_FALSE(v.ok);
    EXPECT_NE(v.message.find("NULL"), std::string::npos) << v.message;
  }
  write_nulls("UPDATE experiences SET uuid = NULL;");
  {
    MapDb db;
    ASSERT_TRUE(db.open_read_only(path).ok);
    std::vector<ExperienceInfo> exps;
    const Result r = db.experiences(exps);
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.message.find("experience 1 has no uuid"), std::string::npos) << r.message;
    EXPECT_FALSE(db.verify().ok);
  }
  remove_db(path);
}

// Found: failed SQLite steps are ignored, which then reports wrong counts. A damaged page of the
// nodes table makes the scan fail part way: an error, never a shorter list.
TEST(HostMapHardening, AFailedStepIsAnErrorNotAShortCount) {
  const std::string path = temp_db("corrupt_page");
  make_map(path, 600, 1);
  raw_exec(path, "PRAGMA journal_mode = DELETE;");  // every page in the main file
  std::int64_t page = 0, page_size = 0;
  {
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &raw), SQLITE_OK);
    sqlite3_stmt* st = nullptr;
    ASSERT_EQ(sqlite3_prepare_v2(raw, "SELECT pageno FROM dbstat WHERE name = 'nodes' AND pagetype = 'leaf' ORDER BY path DESC LIMIT 1",
                                 -1, &st, nullptr),
              SQLITE_OK);
    ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
    page = sqlite3_column_int64(st, 0);
    sqlite3_finalize(st);
    ASSERT_EQ(sqlite3_prepare_v2(raw, "PRAGMA page_size", -1, &st, nullptr), SQLITE_OK);
    ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
    page_size = sqlite3_column_int64(st, 0);
    sqlite3_finalize(st);
    sqlite3_close(raw);
  }
  ASSERT_GT(page, 2);
  {
    std::fstream f(path, std::ios::binary | std::ios::in | std::ios::out);
    f.seekp((page - 1) * page_size);
    const std::string garbage(std::size_t(page_size), '\xA5');
    f.write(garbage.data(), std::streamsize(garbage.size()));
  }
  MapDb db;
  ASSERT_TRUE(db.open_read_only(path).ok);
  std::vector<NodeInfo> nodes;
  const Result n = db.nodes(nodes);
  EXPECT_FALSE(n.ok) << nodes.size() << " nodes of 600 reported as the whole map";
  EXPECT_NE(n.message.find("malformed"), std::string::npos) << n.message;
  GraphArrays g;
  EXPECT_FALSE(db.load_graph(g).ok);
  EXPECT_FALSE(db.verify().ok);
  remove_db(path);
}

// Found: export replaced a good bundle with one the pod refuses. The writer opens and verifies what
// it wrote before the rename; a bundle that fails never takes the name.
TEST(HostMapHardening, ABundleThatFailsItsOwnVerifyNeverReplacesAGoodOne) {
  const std::string out = temp_db("bundle") + ".dub4map";
  const auto lms = [](int seed) {
    std::vector<MapLandmark> v(10);
    for (int i = 0; i < 10; ++i) {
      v[std::size_t(i)].X = Eigen::Vector4f(float(i), float(seed), 2.f, 1.f);
      v[std::size_t(i)].descriptor.brief.bits = {std::uint64_t(i + seed), 1, 2, 3};
    }
    return v;
  };
  const auto write = [&](float t) {
    BundleWriter w;
    EXPECT_TRUE(w.open(out, 3, 0x1234, 1, 2).ok);
    const auto a = lms(0), b = lms(1);
    EXPECT_TRUE(w.add_node(0, 0, a.data(), a.size()).ok);
    EXPECT_TRUE(w.add_node(0, 1, b.data(), b.size()).ok);
    GraphEdge e01 = GraphEdge::make(1, EdgeKind::Odometry, forward(1.0)), e10 = GraphEdge::make(0, EdgeKind::Odometry, forward(-1.0));
    e01.t[0] = t;
    return w.finish({0, 1, 2}, {e01, e10}, {});
  };
  ASSERT_TRUE(write(1.f).ok);
  const std::string good = read_bytes(out);
  const Result r = write(std::numeric_limits<float>::quiet_NaN());
  EXPECT_FALSE(r.ok) << "a bundle with a NaN edge took the name";
  EXPECT_NE(r.message.find("fails its verify"), std::string::npos) << r.message;
  EXPECT_EQ(read_bytes(out), good);
  EXPECT_FALSE(std::filesystem::exists(out + ".partial"));
  MapBundle b({4, 16, 16, 1, 1});
  EXPECT_TRUE(b.open(out.c_str(), 0x1234).ok());
  std::filesystem::remove(out);
}
