// The SQLite experience map: schema and version, transactional experiences, landmark BLOB checksums,
// graph loading into core's search, and refusing files it must not touch.
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "core/common/crc32.h"
#include "core/graph/graph_search.h"
#include "mapstore/map_db.h"

using namespace dub4;
using namespace dub4::mapstore;

namespace {

std::string temp_db(const std::string& name) {
  const auto p = std::filesystem::temp_directory_path() / ("dub4_mapdb_" + name + "_" + std::to_string(::getpid()) + ".db");
  std::filesystem::remove(p);
  std::filesystem::remove(p.string() + "-wal");
  std::filesystem::remove(p.string() + "-shm");
  return p.string();
}

Eigen::Isometry3d forward(double metres) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation().x() = metres;
  return T;
}

std::vector<StoredLandmark> some_landmarks(int n, int seed) {
  std::vector<StoredLandmark> v(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    v[std::size_t(i)].X = Eigen::Vector4f(float(i), float(seed), 1.5f, i % 5 ? 1.0f : 0.0f);
    v[std::size_t(i)].descriptor.brief.bits = {std::uint64_t(i) * 77 + std::uint64_t(seed), 1, 2, 3};
  }
  return v;
}

// The same, of every point cue in turn (SURF with int8 values).
std::vector<StoredLandmark> mixed_landmarks(int n, int seed) {
  std::vector<StoredLandmark> v = some_landmarks(n, seed);
  for (int i = 0; i < n; ++i) {
    StoredLandmark& l = v[std::size_t(i)];
    l.type = FeatureType(i % kPointCueCount);
    if (is_surf(l.type))
      for (std::size_t k = 0; k < l.descriptor.surf.v.size(); ++k) l.descriptor.surf.v[k] = std::int8_t((i * 7 + int(k) * 13 + seed) % 255 - 127);
  }
  return v;
}

// One experience: a chain of n nodes 1 m apart.
std::vector<std::int64_t> write_chain(MapDb& db, const std::string& uuid, int n) {
  std::int64_t exp = 0;
  EXPECT_TRUE(db.begin_experience(uuid, "overcast", "test", exp).ok);
  std::vector<std::int64_t> ids;
  for (int i = 0; i < n; ++i) {
    std::int64_t id = 0;
    EXPECT_TRUE(db.add_node(exp, i, i * 0.1, id).ok);
    EXPECT_TRUE(db.put_landmarks(id, some_landmarks(20, i)).ok);
    if (!ids.empty()) {
      EXPECT_TRUE(db.add_edge(ids.back(), id, EdgeKind::Odometry, forward(1.0), Eigen::Matrix<double, 6, 6>::Identity()).ok);
    }
    ids.push_back(id);
  }
  return ids;
}

}  // namespace

TEST(LandmarkBlob, RoundTripsAndDetectsCorruption) {
  const auto lms = some_landmarks(50, 3);
  auto blob = encode_landmarks(lms);
  std::vector<StoredLandmark> back;
  ASSERT_EQ(decode_landmarks(blob.data(), blob.size(), back), "");
  ASSERT_EQ(back.size(), lms.size());
  for (std::size_t i = 0; i < lms.size(); ++i) {
    EXPECT_EQ(back[i].X, lms[i].X);
    EXPECT_EQ(back[i].descriptor.brief.bits, lms[i].descriptor.brief.bits);
  }
  blob[40] ^= 0x10;
  EXPECT_NE(decode_landmarks(blob.data(), blob.size(), back).find("checksum"), std::string::npos);
  EXPECT_NE(decode_landmarks(blob.data(), blob.size() - 3, back).find("size"), std::string::npos);
  blob[0] = 'X';
  EXPECT_NE(decode_landmarks(blob.data(), blob.size(), back).find("magic"), std::string::npos);
}

TEST(LandmarkBlob, EveryPointCueRoundTripsAndAVersionOneBlobStillDecodes) {
  const auto lms = mixed_landmarks(41, 5);
  const auto blob = encode_landmarks(lms);
  EXPECT_EQ(blob.size(), landmark_blob_size(lms.data(), lms.size()));
  std::vector<StoredLandmark> back;
  ASSERT_EQ(decode_landmarks(blob.data(), blob.size(), back), "");
  ASSERT_EQ(back.size(), lms.size());
  for (std::size_t i = 0; i < lms.size(); ++i) {
    ASSERT_EQ(back[i].type, lms[i].type) << i;
    EXPECT_EQ(back[i].X, lms[i].X);
    if (is_surf(lms[i].type)) EXPECT_EQ(back[i].descriptor.surf.v, lms[i].descriptor.surf.v) << i;
    else EXPECT_EQ(back[i].descriptor.brief.bits, lms[i].descriptor.brief.bits) << i;
  }
  // A type without a point descriptor is refused, not written.
  std::vector<StoredLandmark> patch = lms;
  patch[3].type = FeatureType::Patch;
  EXPECT_TRUE(encode_landmarks(patch).empty());
  // Version 1 (before the point cues): BRIEF only, every entry 52 bytes. Maps built then still read.
  const auto gray = some_landmarks(9, 2);
  std::vector<std::uint8_t> v1 = {'D', 'L', 'M', 'K', 1, 0, 0, 0, 9, 0, 0, 0};
  for (const StoredLandmark& l : gray) {
    const auto* x = reinterpret_cast<const std::uint8_t*>(l.X.data());
    v1.insert(v1.end(), x, x + 16);
    v1.insert(v1.end(), {0, 0, 0, 0});
    for (std::uint64_t w : l.descriptor.brief.bits)
      for (int b = 0; b < 8; ++b) v1.push_back(std::uint8_t(w >> (8 * b)));
  }
  const std::uint32_t crc = crc32(v1.data(), v1.size());
  for (int b = 0; b < 4; ++b) v1.push_back(std::uint8_t(crc >> (8 * b)));
  ASSERT_EQ(decode_landmarks(v1.data(), v1.size(), back), "");
  ASSERT_EQ(back.size(), gray.size());
  for (std::size_t i = 0; i < gray.size(); ++i) {
    EXPECT_EQ(back[i].type, FeatureType::BriefGray);
    EXPECT_EQ(back[i].X, gray[i].X);
    EXPECT_EQ(back[i].descriptor.brief.bits, gray[i].descriptor.brief.bits);
  }
}

TEST(MapDb, ASchemaOneMapIsMigratedAndItsExperiencesSayBriefGray) {
  const std::string path = temp_db("migrate");
  {
    MapDb db;
    ASSERT_TRUE(db.open(path, true).ok);
    write_chain(db, "old", 3);
    ASSERT_TRUE(db.commit_experience().ok);
  }
  {  // back to what a version-1 build wrote: no cues column, user_version 1
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &raw), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(raw, "ALTER TABLE experiences DROP COLUMN cues; PRAGMA user_version = 1;", nullptr, nullptr, nullptr),
              SQLITE_OK);
    sqlite3_close(raw);
  }
  MapDb db;
  ASSERT_TRUE(db.open(path, false).ok);
  EXPECT_EQ(db.schema_version(), kSchemaVersion);
  std::vector<ExperienceInfo> exps;
  ASSERT_TRUE(db.experiences(exps).ok);
  ASSERT_EQ(exps.size(), 1u);
  EXPECT_EQ(exps[0].cues, "brief-gray");
  // A new experience records the cues its landmarks hold.
  std::int64_t exp = 0, node = 0;
  ASSERT_TRUE(db.begin_experience("new", "night", "test", exp).ok);
  ASSERT_TRUE(db.add_node(exp, 0, 0, node).ok);
  ASSERT_TRUE(db.put_landmarks(node, mixed_landmarks(8, 1)).ok);
  ASSERT_TRUE(db.commit_experience().ok);
  ASSERT_TRUE(db.experiences(exps).ok);
  EXPECT_EQ(exps[1].cues, "brief-gray,brief-inv,surf-gray,surf-inv");
}

TEST(MapDb, ExperiencesPersistAndLoadIntoGraphSearch) {
  const std::string path = temp_db("persist");
  {
    MapDb db;
    ASSERT_TRUE(db.open(path, true).ok);
    EXPECT_EQ(db.schema_version(), kSchemaVersion);
    const auto a = write_chain(db, "exp-a", 30);
    ASSERT_TRUE(db.commit_experience().ok);
    const auto b = write_chain(db, "exp-b", 30);
    // A loop closure between the experiences at node 10 (b runs 0.5 m to the right of a).
    Eigen::Isometry3d side = Eigen::Isometry3d::Identity();
    side.translation().y() = 0.5;
    ASSERT_TRUE(db.add_edge(a[10], b[10], EdgeKind::LoopClosure, side, Eigen::Matrix<double, 6, 6>::Identity()).ok);
    ASSERT_TRUE(db.commit_experience().ok);
  }
  MapDb db;
  ASSERT_TRUE(db.open(path, false).ok);
  std::vector<ExperienceInfo> exps;
  ASSERT_TRUE(db.experiences(exps).ok);
  ASSERT_EQ(exps.size(), 2u);
  EXPECT_EQ(exps[1].uuid, "exp-b");
  GraphArrays g;
  ASSERT_TRUE(db.load_graph(g).ok);
  ASSERT_EQ(g.node_ids.size(), 60u);
  GraphSearch search(1000);
  BoundedVector<NodePose> out(1000);
  ASSERT_TRUE(search.nodes_within(g.view(), 12, Eigen::Isometry3d::Identity(), 5.0, out));  // a[12]
  // a[7..17] (11 nodes) and, through the closure at 10, b[8..16] within 5 m of a[12].
  EXPECT_EQ(out.size(), 11u + 9u);
  std::vector<StoredLandmark> lms;
  ASSERT_TRUE(db.landmarks(g.node_ids[5], lms).ok);
  EXPECT_EQ(lms.size(), 20u);
  EXPECT_TRUE(db.verify().ok);
  std::filesystem::remove(path);
}

TEST(MapDb, AnUncommittedExperienceLeavesNoTrace) {
  const std::string path = temp_db("rollback");
  {
    MapDb db;
    ASSERT_TRUE(db.open(path, true).ok);
    write_chain(db, "kept", 5);
    ASSERT_TRUE(db.commit_experience().ok);
    write_chain(db, "lost", 5);  // destroyed mid-experience, as a crash would
  }
  MapDb db;
  ASSERT_TRUE(db.open(path, false).ok);
  std::vector<ExperienceInfo> exps;
  ASSERT_TRUE(db.experiences(exps).ok);
  ASSERT_EQ(exps.size(), 1u);
  EXPECT_EQ(exps[0].uuid, "kept");
  GraphArrays g;
  ASSERT_TRUE(db.load_graph(g).ok);
  EXPECT_EQ(g.node_ids.size(), 5u);
  EXPECT_TRUE(db.verify().ok);
  std::filesystem::remove(path);
}

TEST(MapDb, ForeignKeysAreEnforced) {
  const std::string path = temp_db("fk");
  MapDb db;
  ASSERT_TRUE(db.open(path, true).ok);
  std::int64_t exp = 0, n = 0;
  ASSERT_TRUE(db.begin_experience("e", "", "", exp).ok);
  ASSERT_TRUE(db.add_node(exp, 0, 0, n).ok);
  EXPECT_FALSE(db.add_edge(n, n + 999, EdgeKind::Odometry, forward(1), Eigen::Matrix<double, 6, 6>::Identity()).ok);
  EXPECT_FALSE(db.add_node(exp + 5, 0, 0, n).ok);
  db.rollback();
  std::filesystem::remove(path);
}

TEST(MapDb, RefusesNewerSchemasAndForeignFilesWithoutTouchingThem) {
  const std::string newer = temp_db("newer");
  {
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open(newer.c_str(), &raw), SQLITE_OK);
    sqlite3_exec(raw, "CREATE TABLE x(a); PRAGMA user_version = 99;", nullptr, nullptr, nullptr);
    sqlite3_close(raw);
  }
  const auto size_before = std::filesystem::file_size(newer);
  MapDb db;
  const Result r = db.open(newer, false);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("newer than this build"), std::string::npos) << r.message;
  EXPECT_EQ(std::filesystem::file_size(newer), size_before);

  const std::string junk = temp_db("junk");
  std::ofstream(junk) << "this is not a database, just text that is long enough to have a header";
  MapDb db2;
  const Result r2 = db2.open(junk, false);
  EXPECT_FALSE(r2.ok);
  EXPECT_NE(r2.message.find(junk), std::string::npos) << r2.message;
  MapDb db3;
  EXPECT_FALSE(db3.open(temp_db("missing"), false).ok);
  std::filesystem::remove(newer);
  std::filesystem::remove(junk);
}

TEST(MapDb, VerifyFindsACorruptLandmarkBlob) {
  const std::string path = temp_db("corrupt");
  {
    MapDb db;
    ASSERT_TRUE(db.open(path, true).ok);
    write_chain(db, "e", 3);
    ASSERT_TRUE(db.commit_experience().ok);
  }
  {
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &raw), SQLITE_OK);
    // Flip one byte inside a stored blob, leaving SQLite's own structure intact.
    sqlite3_exec(raw, "UPDATE landmarks SET blob = substr(blob, 1, 30) || X'FF' || substr(blob, 32) WHERE node = "
                      "(SELECT min(node) FROM landmarks)", nullptr, nullptr, nullptr);
    sqlite3_close(raw);
  }
  MapDb db;
  ASSERT_TRUE(db.open(path, false).ok);
  const Result v = db.verify();
  EXPECT_FALSE(v.ok);
  EXPECT_NE(v.message.find("checksum"), std::string::npos) << v.message;
  std::filesystem::remove(path);
}

TEST(MapDb, VerifyFindsABrokenExperienceChain) {
  const std::string path = temp_db("chain");
  {
    MapDb db;
    ASSERT_TRUE(db.open(path, true).ok);
    write_chain(db, "e", 6);
    ASSERT_TRUE(db.commit_experience().ok);
    EXPECT_TRUE(db.verify().ok);
  }
  {
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &raw), SQLITE_OK);
    // Remove the odometry edge into the fourth node: the chain falls in two.
    sqlite3_exec(raw, "DELETE FROM edges WHERE dst = (SELECT id FROM nodes WHERE sequence = 3)", nullptr, nullptr, nullptr);
    sqlite3_close(raw);
  }
  MapDb db;
  ASSERT_TRUE(db.open(path, false).ok);
  const Result v = db.verify();
  EXPECT_FALSE(v.ok);
  EXPECT_NE(v.message.find("broken"), std::string::npos) << v.message;
  std::filesystem::remove(path);
}
