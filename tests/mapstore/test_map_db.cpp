// The SQLite experience map: schema and version, transactional experiences, landmark and patch bank
// BLOB checksums, patch references, graph loading into core's search, and refusing files it must not touch.
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>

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

// Patch landmarks of both window shapes (16x16 and 8x32 cells), every weight value, points at infinity.
std::vector<PatchLandmark> some_patches(int n, int seed) {
  std::vector<PatchLandmark> v(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    PatchLandmark& l = v[std::size_t(i)];
    l.X = Eigen::Vector4f(5.f + float(i), float(seed) * 0.25f, -1.5f, i % 7 ? 1.f : 0.f);
    l.detector.cells_w = i % 2 ? 8 : 16;
    l.detector.cells_h = i % 2 ? 32 : 16;
    l.detector.scale = 1e-4f * float(i + 1);
    l.detector.bias = -0.5f + 0.01f * float(seed + i);
    for (int k = 0; k < l.detector.weight_count(); ++k) l.detector.w[std::size_t(k)] = std::int8_t((k * 31 + i * 7 + seed) % 256 - 128);
  }
  return v;
}

void expect_same_patches(const std::vector<PatchLandmark>& a, const std::vector<PatchLandmark>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].X, b[i].X) << i;
    EXPECT_EQ(a[i].detector.cells_w, b[i].detector.cells_w) << i;
    EXPECT_EQ(a[i].detector.cells_h, b[i].detector.cells_h) << i;
    EXPECT_EQ(a[i].detector.scale, b[i].detector.scale) << i;
    EXPECT_EQ(a[i].detector.bias, b[i].detector.bias) << i;
    EXPECT_EQ(a[i].detector.w, b[i].detector.w) << i;
  }
}

Eigen::Isometry3d some_rigid(double yaw, double x) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
               Eigen::AngleAxisd(0.01, Eigen::Vector3d::UnitX()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, 0.1, -0.02);
  return T;
}

// Rewrites one patch blob's header or entry bytes and its CRC, as a buggy writer would.
std::vector<std::uint8_t> with_crc(std::vector<std::uint8_t> blob) {
  const std::uint32_t crc = crc32(blob.data(), blob.size() - 4);
  std::memcpy(blob.data() + blob.size() - 4, &crc, 4);
  return blob;
}

int count_rows(const std::string& path, const char* table) {
  sqlite3* raw = nullptr;
  EXPECT_EQ(sqlite3_open(path.c_str(), &raw), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(raw, (std::string("SELECT count(*) FROM ") + table).c_str(), -1, &st, nullptr);
  const int n = st && sqlite3_step(st) == SQLITE_ROW ? sqlite3_column_int(st, 0) : -1;
  sqlite3_finalize(st);
  sqlite3_close(raw);
  return n;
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
    ASSERT_EQ(sqlite3_exec(raw, "DROP TABLE vocabulary; DROP TABLE patch_refs; DROP TABLE patch_banks; "
                                "ALTER TABLE experiences DROP COLUMN cues; ALTER TABLE edges DROP COLUMN crc; "
                                "PRAGMA user_version = 1;",
                           nullptr, nullptr, nullptr),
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

TEST(PatchBlob, RoundTripsExactlyAndRefusesBadBlobsWithANamedReason) {
  const auto bank = some_patches(9, 4);
  std::vector<std::uint8_t> blob;
  ASSERT_EQ(encode_patch_bank(bank, blob), "");
  EXPECT_EQ(blob.size(), 12 + 9 * patch_entry_bytes(256) + 4);
  std::vector<PatchLandmark> back;
  ASSERT_EQ(decode_patch_bank(blob.data(), blob.size(), back), "");
  expect_same_patches(back, bank);
  {  // an empty bank is a valid blob
    std::vector<std::uint8_t> empty;
    ASSERT_EQ(encode_patch_bank({}, empty), "");
    EXPECT_EQ(decode_patch_bank(empty.data(), empty.size(), back), "");
    EXPECT_TRUE(back.empty());
  }
  {  // other window shapes within 256 cells are accepted, larger ones refused when encoding
    std::vector<PatchLandmark> odd = some_patches(2, 1);
    odd[0].detector.cells_w = 3, odd[0].detector.cells_h = 5;
    ASSERT_EQ(encode_patch_bank(odd, blob), "");
    ASSERT_EQ(decode_patch_bank(blob.data(), blob.size(), back), "");
    ASSERT_EQ(back.size(), 2u);
    EXPECT_EQ(back[0].detector.weight_count(), 150);
    EXPECT_EQ(back[0].detector.w[149], odd[0].detector.w[149]);
    EXPECT_EQ(back[0].detector.w[150], 0) << "weights past the window are zero";
    odd[1].detector.cells_w = 17;
    EXPECT_NE(encode_patch_bank(odd, blob).find("larger than 256 cells"), std::string::npos);
    odd[1].detector.cells_w = 8;
    odd[1].detector.bias = std::numeric_limits<float>::quiet_NaN();
    EXPECT_NE(encode_patch_bank(odd, blob).find("patch landmark 1: a patch detector scale or bias"), std::string::npos);
  }
  ASSERT_EQ(encode_patch_bank(bank, blob), "");
  const auto decode = [&](const std::vector<std::uint8_t>& b) { return decode_patch_bank(b.data(), b.size(), back); };
  {
    auto b = blob;
    b[40] ^= 0x10;
    EXPECT_NE(decode(b).find("checksum"), std::string::npos);
    EXPECT_TRUE(back.empty());
  }
  EXPECT_NE(decode_patch_bank(blob.data(), blob.size() - 3, back).find("checksum"), std::string::npos);
  EXPECT_NE(decode_patch_bank(blob.data(), 10, back).find("too short"), std::string::npos);
  {
    auto b = blob;
    b[0] = 'X';
    EXPECT_NE(decode(b).find("magic"), std::string::npos);
    b = blob;
    b[4] = 2;
    EXPECT_NE(decode(with_crc(b)).find("unsupported version 2"), std::string::npos);
    b = blob;
    b[8] = 0xff, b[9] = 0xff, b[10] = 0xff;  // a count far beyond the blob: refused before allocating
    EXPECT_NE(decode(with_crc(b)).find("does not match"), std::string::npos);
  }
  // Entry k starts at 12 + k * 2588 (every shape here has 256 cells): a well-checksummed blob with a
  // bad entry is refused naming the detector and the fault.
  const std::size_t second = 12 + patch_entry_bytes(256);
  {
    auto b = blob;
    b[second + 16] = 0;  // cells_w = 0
    EXPECT_NE(decode(with_crc(b)).find("detector 1: patch entry: bad cell counts"), std::string::npos) << decode(with_crc(b));
    b = blob;
    b[second + 16] = 32;  // 32 x 32 cells
    EXPECT_NE(decode(with_crc(b)).find("bad cell counts"), std::string::npos);
    b = blob;
    b[12 + 8 * patch_entry_bytes(256) + 17] = 8;  // the last one 16 x 8: a valid shape, but short of the blob's end
    EXPECT_NE(decode(with_crc(b)).find("does not match 9 detectors"), std::string::npos) << decode(with_crc(b));
    b = blob;
    b[second + 18] = 1;
    EXPECT_NE(decode(with_crc(b)).find("reserved"), std::string::npos);
    b = blob;
    const float inf = std::numeric_limits<float>::infinity();
    std::memcpy(b.data() + second + 20, &inf, 4);  // scale
    EXPECT_NE(decode(with_crc(b)).find("detector 1: a patch detector scale or bias that is not finite"), std::string::npos);
    b = blob;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    std::memcpy(b.data() + second + 4, &nan, 4);  // y
    EXPECT_NE(decode(with_crc(b)).find("position that is not finite"), std::string::npos);
  }
}

TEST(MapDb, PatchBanksAndReferencesRoundTripAndVerify) {
  const std::string path = temp_db("patches");
  std::vector<std::int64_t> ids;
  const auto bank0 = some_patches(12, 0), bank10 = some_patches(7, 10);
  {
    MapDb db;
    ASSERT_TRUE(db.open(path, true).ok);
    ids = write_chain(db, "e", 14);
    ASSERT_TRUE(db.put_patch_bank(ids[0], bank0).ok);
    ASSERT_TRUE(db.put_patch_bank(ids[10], bank10).ok);
    for (int i = 1; i < 13; ++i) {  // node 13 references no place; the places not themselves
      if (i == 10) continue;
      ASSERT_TRUE(db.put_patch_ref(ids[std::size_t(i)], ids[i < 5 ? 0 : 10], some_rigid(0.01 * i, 10.0 - i)).ok);
    }
    // Not rigid: refused, naming the node.
    Eigen::Isometry3d skew = some_rigid(0.1, 1);
    skew.matrix()(0, 1) += 0.01;
    const Result r = db.put_patch_ref(ids[13], ids[10], skew);
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.message.find("node " + std::to_string(ids[13])), std::string::npos) << r.message;
    EXPECT_NE(r.message.find("rigid"), std::string::npos) << r.message;
    Eigen::Isometry3d nan = Eigen::Isometry3d::Identity();
    nan.translation().x() = std::numeric_limits<double>::quiet_NaN();
    EXPECT_FALSE(db.put_patch_ref(ids[13], ids[10], nan).ok);
    // A bank that cannot be stored is refused, naming the landmark.
    auto bad = some_patches(3, 1);
    bad[2].detector.cells_h = 0;
    const Result rb = db.put_patch_bank(ids[5], bad);
    EXPECT_FALSE(rb.ok);
    EXPECT_NE(rb.message.find("patch landmark 2"), std::string::npos) << rb.message;
    ASSERT_TRUE(db.commit_experience().ok);
  }
  MapDb db;
  ASSERT_TRUE(db.open(path, false).ok);
  EXPECT_TRUE(db.verify().ok) << db.verify().message;
  std::vector<PatchLandmark> back;
  ASSERT_TRUE(db.patch_bank(ids[0], back).ok);
  expect_same_patches(back, bank0);
  ASSERT_TRUE(db.patch_bank(ids[10], back).ok);
  expect_same_patches(back, bank10);
  ASSERT_TRUE(db.patch_bank(ids[3], back).ok);
  EXPECT_TRUE(back.empty());
  std::vector<std::int64_t> places;
  ASSERT_TRUE(db.patch_places(places).ok);
  EXPECT_EQ(places, (std::vector<std::int64_t>{ids[0], ids[10]}));
  std::int64_t count = 0;
  ASSERT_TRUE(db.patch_detector_count(count).ok);
  EXPECT_EQ(count, 19);
  for (int i = 0; i < 14; ++i) {
    std::int64_t place = -1;
    Eigen::Isometry3d T;
    bool found = true;
    ASSERT_TRUE(db.patch_ref(ids[std::size_t(i)], place, T, found).ok);
    EXPECT_EQ(found, i >= 1 && i < 13 && i != 10) << i;
    if (!found) continue;
    EXPECT_EQ(place, ids[i < 5 ? 0 : 10]);
    EXPECT_TRUE(T.isApprox(some_rigid(0.01 * i, 10.0 - i), 0)) << i;  // bit for bit
  }
  // Replacing a bank replaces it.
  ASSERT_TRUE(db.put_patch_bank(ids[10], bank0).ok);
  ASSERT_TRUE(db.patch_bank(ids[10], back).ok);
  expect_same_patches(back, bank0);
  std::filesystem::remove(path);
}

TEST(MapDb, VerifyFindsBadPatchBanksAndReferences) {
  const std::string path = temp_db("patch_verify");
  std::vector<std::int64_t> ids;
  {
    MapDb db;
    ASSERT_TRUE(db.open(path, true).ok);
    ids = write_chain(db, "e", 4);
    ASSERT_TRUE(db.put_patch_bank(ids[0], some_patches(5, 0)).ok);
    ASSERT_TRUE(db.put_patch_ref(ids[1], ids[0], some_rigid(0.1, -1)).ok);
    ASSERT_TRUE(db.commit_experience().ok);
    ASSERT_TRUE(db.verify().ok);
  }
  const auto corrupt_then_verify = [&](const std::string& sql) {
    sqlite3* raw = nullptr;
    EXPECT_EQ(sqlite3_open(path.c_str(), &raw), SQLITE_OK);
    EXPECT_EQ(sqlite3_exec(raw, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK) << sql;
    sqlite3_close(raw);
    MapDb db;
    EXPECT_TRUE(db.open(path, false).ok);
    return db.verify();
  };
  // A reference to a node that holds no bank.
  Result v = corrupt_then_verify("UPDATE patch_refs SET place = " + std::to_string(ids[2]));
  EXPECT_FALSE(v.ok);
  EXPECT_NE(v.message.find("which holds no patch bank"), std::string::npos) << v.message;
  // A transform that is not rigid (one rotation entry scaled).
  {
    Eigen::Isometry3d T = some_rigid(0.1, -1);
    T.matrix()(0, 0) *= 1.01;
    double tf[12];
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) tf[r * 4 + c] = T.matrix()(r, c);
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &raw), SQLITE_OK);
    sqlite3_stmt* st = nullptr;
    ASSERT_EQ(sqlite3_prepare_v2(raw, "UPDATE patch_refs SET place = ?, transform = ?", -1, &st, nullptr), SQLITE_OK);
    sqlite3_bind_int64(st, 1, ids[0]);
    sqlite3_bind_blob(st, 2, tf, sizeof tf, SQLITE_TRANSIENT);
    EXPECT_EQ(sqlite3_step(st), SQLITE_DONE);
    sqlite3_finalize(st);
    sqlite3_close(raw);
  }
  v = corrupt_then_verify("SELECT 1");
  EXPECT_FALSE(v.ok);
  EXPECT_NE(v.message.find("not a rigid transform"), std::string::npos) << v.message;
  // A flipped byte in a bank.
  v = corrupt_then_verify("DELETE FROM patch_refs; UPDATE patch_banks SET blob = substr(blob, 1, 30) || X'FF' || substr(blob, 32)");
  EXPECT_FALSE(v.ok);
  EXPECT_NE(v.message.find("patch blob: checksum mismatch"), std::string::npos) << v.message;
  EXPECT_NE(v.message.find("node " + std::to_string(ids[0])), std::string::npos) << v.message;
  std::filesystem::remove(path);
}

TEST(MapDb, PatchesGoWithTheirExperienceWhenRolledBackOrDeleted) {
  const std::string path = temp_db("patch_txn");
  {
    MapDb db;
    ASSERT_TRUE(db.open(path, true).ok);
    const auto kept = write_chain(db, "kept", 3);
    ASSERT_TRUE(db.put_patch_bank(kept[0], some_patches(4, 0)).ok);
    ASSERT_TRUE(db.put_patch_ref(kept[2], kept[0], some_rigid(0, -2)).ok);
    ASSERT_TRUE(db.commit_experience().ok);
    const auto lost = write_chain(db, "lost", 3);  // destroyed mid-experience, as a crash would
    ASSERT_TRUE(db.put_patch_bank(lost[1], some_patches(4, 1)).ok);
    ASSERT_TRUE(db.put_patch_ref(lost[0], lost[1], some_rigid(0, 1)).ok);
    ASSERT_TRUE(db.put_patch_ref(lost[2], kept[0], some_rigid(0, 5)).ok);
  }
  EXPECT_EQ(count_rows(path, "patch_banks"), 1);
  EXPECT_EQ(count_rows(path, "patch_refs"), 1);
  {
    MapDb db;
    ASSERT_TRUE(db.open(path, false).ok);
    std::vector<ExperienceInfo> exps;
    ASSERT_TRUE(db.experiences(exps).ok);
    ASSERT_EQ(exps.size(), 1u);
    // A second experience whose node references the first's place.
    const auto other = write_chain(db, "other", 2);
    ASSERT_TRUE(db.put_patch_bank(other[0], some_patches(2, 3)).ok);
    std::vector<std::int64_t> places;
    ASSERT_TRUE(db.patch_places(places).ok);
    ASSERT_TRUE(db.put_patch_ref(other[1], places[0], some_rigid(0, 7)).ok);
    ASSERT_TRUE(db.commit_experience().ok);
    EXPECT_TRUE(db.verify().ok) << db.verify().message;
  }
  EXPECT_EQ(count_rows(path, "patch_banks"), 2);
  EXPECT_EQ(count_rows(path, "patch_refs"), 2);
  {  // deleting the first experience takes its bank, its references and the references to its place
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &raw), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(raw, "PRAGMA foreign_keys = ON; DELETE FROM experiences WHERE uuid = 'kept'", nullptr, nullptr, nullptr),
              SQLITE_OK);
    sqlite3_close(raw);
  }
  EXPECT_EQ(count_rows(path, "patch_banks"), 1);
  EXPECT_EQ(count_rows(path, "patch_refs"), 0);
  MapDb db;
  ASSERT_TRUE(db.open(path, false).ok);
  EXPECT_TRUE(db.verify().ok) << db.verify().message;
  std::filesystem::remove(path);
}

TEST(MapDb, ASchemaTwoMapIsMigratedWithoutPatches) {
  const std::string path = temp_db("migrate2");
  {
    MapDb db;
    ASSERT_TRUE(db.open(path, true).ok);
    write_chain(db, "old", 3);
    ASSERT_TRUE(db.commit_experience().ok);
  }
  {  // back to what a version-2 build wrote: no patch tables, user_version 2
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &raw), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(raw, "DROP TABLE vocabulary; DROP TABLE patch_refs; DROP TABLE patch_banks; ALTER TABLE edges DROP COLUMN crc; "
                           "PRAGMA user_version = 2;",
                           nullptr, nullptr, nullptr),
              SQLITE_OK);
    sqlite3_close(raw);
  }
  MapDb db;
  ASSERT_TRUE(db.open(path, false).ok);
  EXPECT_EQ(db.schema_version(), kSchemaVersion);
  EXPECT_TRUE(db.verify().ok) << db.verify().message;
  std::int64_t count = -1;
  ASSERT_TRUE(db.patch_detector_count(count).ok);
  EXPECT_EQ(count, 0);
  std::vector<ExperienceInfo> exps;
  ASSERT_TRUE(db.experiences(exps).ok);
  ASSERT_EQ(exps.size(), 1u);
  EXPECT_EQ(exps[0].cues, "brief-gray");  // the version-2 data is untouched
  GraphArrays g;
  ASSERT_TRUE(db.load_graph(g).ok);
  ASSERT_EQ(g.node_ids.size(), 3u);
  // Patches can be added to the migrated map.
  ASSERT_TRUE(db.put_patch_bank(g.node_ids[1], some_patches(3, 2)).ok);
  ASSERT_TRUE(db.put_patch_ref(g.node_ids[0], g.node_ids[1], some_rigid(0, 1)).ok);
  ASSERT_TRUE(db.patch_detector_count(count).ok);
  EXPECT_EQ(count, 3);
  EXPECT_TRUE(db.verify().ok) << db.verify().message;
  std::filesystem::remove(path);
}
