// The place-recognition vocabulary as the host stores it: the file and the map's copy come back
// exactly, every kind of damage is refused with a message that names it, and a node's words are those
// of its SURF landmarks only.
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>

#include "core/common/crc32.h"
#include "mapstore/map_db.h"
#include "mapstore/vocabulary_file.h"
#include "synthetic_vocabulary.h"

using namespace dub4;
using namespace dub4::mapstore;

namespace {

std::string temp_path(const std::string& name) {
  const auto p = std::filesystem::temp_directory_path() / ("dub4_vocab_" + name + "_" + std::to_string(::getpid()));
  for (const char* suffix : {"", "-wal", "-shm", ".partial"}) std::filesystem::remove(p.string() + suffix);
  return p.string();
}

std::uint32_t u32_at(const std::vector<std::uint8_t>& b, std::size_t at) {
  std::uint32_t v;
  std::memcpy(&v, b.data() + at, 4);
  return v;
}
std::uint64_t u64_at(const std::vector<std::uint8_t>& b, std::size_t at) {
  std::uint64_t v;
  std::memcpy(&v, b.data() + at, 8);
  return v;
}
void put_u32(std::vector<std::uint8_t>& b, std::size_t at, std::uint32_t v) { std::memcpy(b.data() + at, &v, 4); }

// Recomputes every section CRC and the header's (the header layout of vocabulary_file.h), as a buggy
// writer that stored bad contents consistently would.
std::vector<std::uint8_t> with_crcs(std::vector<std::uint8_t> b) {
  const std::uint32_t nodes = u32_at(b, 12), words = u32_at(b, 16), prov = u32_at(b, 20);
  put_u32(b, 48, crc32(b.data() + u64_at(b, 24), std::size_t(nodes) * sizeof(VocabNode)));
  put_u32(b, 52, crc32(b.data() + u64_at(b, 32), std::size_t(words) * sizeof(ChowLiuNode)));
  put_u32(b, 56, crc32(b.data() + u64_at(b, 40), prov));
  put_u32(b, 60, crc32(b.data(), 60));
  return b;
}

std::string refusal(const std::vector<std::uint8_t>& bytes) {
  PlaceVocabulary out;
  const Result r = decode_vocabulary(bytes.data(), bytes.size(), "test.d4voc", out);
  return r ? "accepted" : r.message;
}

}  // namespace

TEST(VocabularyFile, RoundTripsExactlyAndDeterministically) {
  const PlaceVocabulary v = test::synthetic_vocabulary(4, 3, 7);
  ASSERT_GT(v.vocabulary.word_count, 16u);
  ASSERT_EQ(v.tree.size(), v.vocabulary.word_count);
  std::vector<std::uint8_t> bytes, again;
  ASSERT_TRUE(encode_vocabulary(v, bytes).ok);
  EXPECT_EQ(bytes.size(), kVocabularyHeaderBytes + v.vocabulary.nodes.size() * 80 + v.tree.size() * 16 + v.provenance.size());
  ASSERT_TRUE(encode_vocabulary(test::synthetic_vocabulary(4, 3, 7), again).ok);
  EXPECT_EQ(bytes, again) << "same training, same bytes";
  PlaceVocabulary back;
  const Result d = decode_vocabulary(bytes.data(), bytes.size(), "mem", back);
  ASSERT_TRUE(d.ok) << d.message;
  EXPECT_TRUE(test::same_vocabulary(v, back));

  const std::string path = temp_path("file");
  ASSERT_TRUE(write_vocabulary_file(path, v).ok);
  EXPECT_FALSE(std::filesystem::exists(path + ".partial"));
  PlaceVocabulary read;
  const Result r = read_vocabulary_file(path, read);
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_TRUE(test::same_vocabulary(v, read));
  // Quantising through the decoded copy gives the same words.
  std::mt19937 rng(3);
  for (int i = 0; i < 200; ++i) {
    const SurfDescriptor s = test::random_surf(rng);
    EXPECT_EQ(read.view().quantise(s), v.view().quantise(s));
  }
  std::filesystem::remove(path);
}

TEST(VocabularyFile, DamagedFilesAreRefusedWithAReason) {
  const PlaceVocabulary v = test::synthetic_vocabulary(4, 2, 11);
  std::vector<std::uint8_t> good;
  ASSERT_TRUE(encode_vocabulary(v, good).ok);
  ASSERT_EQ(refusal(good), "accepted");
  const std::size_t nodes_at = u64_at(good, 24), tree_at = u64_at(good, 32), prov_at = u64_at(good, 40);
  const auto flipped = [&](std::size_t at) {
    auto b = good;
    b[at] ^= 0x20;
    return b;
  };
  EXPECT_NE(refusal(flipped(nodes_at + 5)).find("vocabulary nodes checksum mismatch"), std::string::npos);
  EXPECT_NE(refusal(flipped(tree_at + 17)).find("Chow-Liu tree checksum mismatch"), std::string::npos);
  EXPECT_NE(refusal(flipped(prov_at + 2)).find("provenance checksum mismatch"), std::string::npos);
  EXPECT_NE(refusal(flipped(13)).find("header checksum mismatch"), std::string::npos);
  EXPECT_NE(refusal(flipped(1)).find("not a dub4 vocabulary (bad magic)"), std::string::npos);
  EXPECT_NE(refusal({}).find("too short"), std::string::npos);
  for (std::size_t cut : {std::size_t(12), std::size_t(63), nodes_at + 80, tree_at + 3, good.size() - 1}) {
    const std::string why = refusal({good.begin(), good.begin() + long(cut)});
    EXPECT_NE(why.find("truncated"), std::string::npos) << cut << ": " << why;
    EXPECT_EQ(why.rfind("test.d4voc: ", 0), 0u) << "the message names the file: " << why;
  }
  {
    auto b = good;
    b.push_back(0);
    EXPECT_NE(refusal(b).find("its sections end at"), std::string::npos);
  }
  {  // another format version: refused as such, with what to do
    auto b = good;
    b[8] = 2;
    const std::string why = refusal(b);
    EXPECT_NE(why.find("version 2"), std::string::npos) << why;
    EXPECT_NE(why.find("dub4-map vocab"), std::string::npos) << why;
  }
  {  // consistent checksums over bad contents: the core checks name the fault
    auto b = good;
    put_u32(b, std::size_t(tree_at), 9999);  // word 0's parent outside the tree
    EXPECT_EQ(refusal(with_crcs(b)).rfind("test.d4voc: Chow-Liu tree: ", 0), 0u) << refusal(with_crcs(b));
    b = good;
    put_u32(b, nodes_at + 64, 1u << 20);  // the root's first child outside the array
    EXPECT_EQ(refusal(with_crcs(b)).rfind("test.d4voc: vocabulary: ", 0), 0u) << refusal(with_crcs(b));
    b = good;
    put_u32(b, 16, u32_at(b, 12) + 1);  // more words than nodes
    EXPECT_NE(refusal(with_crcs(b)).find("header sizes out of range"), std::string::npos) << refusal(with_crcs(b));
  }
  PlaceVocabulary out;
  const Result missing = read_vocabulary_file(temp_path("missing"), out);
  EXPECT_FALSE(missing.ok);
  EXPECT_NE(missing.message.find("cannot open"), std::string::npos) << missing.message;
}

TEST(VocabularyFile, WhatCannotBeReadBackIsNotWritten) {
  PlaceVocabulary v = test::synthetic_vocabulary(4, 2, 5);
  std::vector<std::uint8_t> bytes;
  PlaceVocabulary short_tree = v;
  short_tree.tree.pop_back();
  Result r = encode_vocabulary(short_tree, bytes);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("Chow-Liu tree has"), std::string::npos) << r.message;
  EXPECT_TRUE(bytes.empty());
  PlaceVocabulary bad_tree = v;
  bad_tree.tree[1].p = 0;  // a probability of 0
  EXPECT_FALSE(encode_vocabulary(bad_tree, bytes).ok);
  EXPECT_FALSE(encode_vocabulary(PlaceVocabulary{}, bytes).ok);
  // A failed write leaves the file that was there.
  const std::string path = temp_path("keep");
  ASSERT_TRUE(write_vocabulary_file(path, v).ok);
  EXPECT_FALSE(write_vocabulary_file(path, short_tree).ok);
  PlaceVocabulary back;
  ASSERT_TRUE(read_vocabulary_file(path, back).ok);
  EXPECT_TRUE(test::same_vocabulary(v, back));
  EXPECT_FALSE(write_vocabulary_file("/nonexistent-dir/x.d4voc", v).ok);
  std::filesystem::remove(path);
}

TEST(MapDb, KeepsOneVocabularyAndVerifyChecksIt) {
  const std::string path = temp_path("map") + ".db";
  const PlaceVocabulary a = test::synthetic_vocabulary(4, 2, 1), b = test::synthetic_vocabulary(3, 2, 2);
  {
    MapDb db;
    ASSERT_TRUE(db.open(path, true).ok);
    PlaceVocabulary got;
    bool found = true;
    ASSERT_TRUE(db.vocabulary(got, found).ok);
    EXPECT_FALSE(found);
    ASSERT_TRUE(db.put_vocabulary(a).ok);
    ASSERT_TRUE(db.put_vocabulary(b).ok);  // replaces
    EXPECT_EQ(db.revision(), 0) << "a vocabulary is not an experience";
    PlaceVocabulary bad = a;
    bad.tree.clear();
    EXPECT_FALSE(db.put_vocabulary(bad).ok);
  }
  {
    MapDb db;
    ASSERT_TRUE(db.open(path, false).ok);
    PlaceVocabulary got;
    bool found = false;
    ASSERT_TRUE(db.vocabulary(got, found).ok);
    ASSERT_TRUE(found);
    EXPECT_TRUE(test::same_vocabulary(got, b));
    EXPECT_TRUE(db.verify().ok) << db.verify().message;
  }
  {  // one byte of the stored tree flipped behind MapDb's back
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &raw), SQLITE_OK);
    const std::size_t at = kVocabularyHeaderBytes + b.vocabulary.nodes.size() * sizeof(VocabNode) + 5;
    const std::string sql = "UPDATE vocabulary SET blob = substr(blob, 1, " + std::to_string(at) + ") || X'EE' || substr(blob, " +
                            std::to_string(at + 2) + ")";
    ASSERT_EQ(sqlite3_exec(raw, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(raw);
  }
  MapDb db;
  ASSERT_TRUE(db.open(path, false).ok);
  const Result v = db.verify();
  EXPECT_FALSE(v.ok);
  EXPECT_NE(v.message.find("map vocabulary: Chow-Liu tree checksum mismatch"), std::string::npos) << v.message;
  PlaceVocabulary got;
  bool found = false;
  EXPECT_FALSE(db.vocabulary(got, found).ok);
  for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(path + suffix);
}

TEST(MapDb, ASchemaThreeMapIsMigratedWithoutAVocabulary) {
  const std::string path = temp_path("migrate3") + ".db";
  {
    MapDb db;
    ASSERT_TRUE(db.open(path, true).ok);
    std::int64_t exp = 0, node = 0;
    ASSERT_TRUE(db.begin_experience("old", "overcast", "test", exp).ok);
    ASSERT_TRUE(db.add_node(exp, 0, 0, node).ok);
    ASSERT_TRUE(db.put_landmarks(node, std::vector<StoredLandmark>(3)).ok);
    ASSERT_TRUE(db.commit_experience().ok);
  }
  {  // back to what a schema-3 build wrote
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &raw), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(raw, "DROP TABLE vocabulary; ALTER TABLE edges DROP COLUMN crc; PRAGMA user_version = 3;", nullptr,
                           nullptr, nullptr),
              SQLITE_OK);
    sqlite3_close(raw);
  }
  MapDb db;
  ASSERT_TRUE(db.open(path, false).ok);
  EXPECT_EQ(db.schema_version(), kSchemaVersion);
  EXPECT_TRUE(db.verify().ok) << db.verify().message;
  PlaceVocabulary got;
  bool found = true;
  ASSERT_TRUE(db.vocabulary(got, found).ok);
  EXPECT_FALSE(found);
  ASSERT_TRUE(db.put_vocabulary(test::synthetic_vocabulary(4, 2, 3)).ok);
  ASSERT_TRUE(db.vocabulary(got, found).ok);
  EXPECT_TRUE(found);
  std::vector<ExperienceInfo> exps;
  ASSERT_TRUE(db.experiences(exps).ok);
  EXPECT_EQ(exps.size(), 1u);
  for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(path + suffix);
}

TEST(LandmarkWords, AreTheWordsOfTheSurfLandmarksOfBothCuesOnly) {
  const PlaceVocabulary v = test::synthetic_vocabulary(4, 3, 9);
  std::mt19937 rng(5);
  std::vector<MapLandmark> lms(120);
  std::set<std::uint32_t> expected;
  for (std::size_t i = 0; i < lms.size(); ++i) {
    lms[i].type = FeatureType(i % kPointCueCount);
    lms[i].descriptor.surf = test::random_surf(rng);  // BRIEF landmarks carry the same bytes: they must not count
    if (is_surf(lms[i].type)) expected.insert(v.view().quantise(lms[i].descriptor.surf));
  }
  std::vector<SurfDescriptor> scratch;
  std::vector<std::uint32_t> words;
  landmark_words(v.view(), lms.data(), lms.size(), scratch, words);
  EXPECT_EQ(std::vector<std::uint32_t>(expected.begin(), expected.end()), words);
  EXPECT_LT(words.size(), 60u) << "60 SURF landmarks fall into fewer distinct words";
  landmark_words(v.view(), lms.data(), 0, scratch, words);
  EXPECT_TRUE(words.empty());
}
