// What `merge_journal` refuses, each with its named error and without writing anything: a second
// merge of the same journal, another camera's journal, a journal naming map nodes the map lacks, a
// damaged landmark BLOB, files that are not journals. And an interrupted merge can be completed.
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <vector>

#include "tests/journal/journal_fixtures.h"

using namespace dub4;
using namespace dub4::journal_test;
using journal::NodeRef;

namespace {

// A journal of two experiences (the second resumed) and three path edges against make_host's map.
std::string write_journal(const std::string& name, NodeRef anchor = {0, 1}, std::uint64_t revision = 2) {
  const std::string path = scratch(name);
  journal::PodJournal j({});
  EXPECT_TRUE(j.open(path, revision, kCalib, "pod-3").ok);
  const auto lms = landmarks(20, 5);
  for (int x = 0; x < 2; ++x) {
    EXPECT_TRUE(j.begin_experience(anchor, pose(0.5, 0, 0), kLinkCov, 1.0 + x, "dusk"));
    for (int k = 0; k < 3; ++k) EXPECT_TRUE(j.add_node(1.0 + x + 0.1 * k, pose(1, 0, 0), covariance(0.01), lms.data(), 20));
    EXPECT_TRUE(j.end_experience(x == 1, {1, 3}, pose(0.2, 0, 0), kLinkCov));
  }
  for (std::uint32_t s = 0; s < 3; ++s) EXPECT_TRUE(j.add_path_edge({0, s}, {0, s + 1}, 10.0 + s));
  return path;
}

mapstore::MergeReport merge(const std::string& host_path, const std::string& journal_path) {
  mapstore::MapDb db;
  EXPECT_TRUE(db.open(host_path, false).ok);
  return mapstore::merge_journal(db, journal_path);
}

bool exec(const std::string& path, const char* sql) {
  sqlite3* db = nullptr;
  sqlite3_open(path.c_str(), &db);
  const bool ok = sqlite3_exec(db, sql, nullptr, nullptr, nullptr) == SQLITE_OK;
  sqlite3_close(db);
  return ok;
}

}  // namespace

TEST(JournalMerge, MergingTheSameJournalTwiceIsRefused) {
  const std::string host = scratch("twice_host"), j = write_journal("twice");
  make_host(host);
  const auto first = merge(host, j);
  ASSERT_TRUE(first.ok()) << first.message;
  const HostCounts after_first = counts(host);
  EXPECT_EQ(after_first.experiences, 4u);
  const auto second = merge(host, j);
  EXPECT_EQ(second.error, mapstore::MergeError::AlreadyMerged);
  EXPECT_NE(second.message.find("already merged"), std::string::npos) << second.message;
  EXPECT_NE(second.message.find(first.uuid), std::string::npos) << "names the journal";
  EXPECT_EQ(counts(host), after_first);
}

TEST(JournalMerge, AnotherCamerasJournalIsRefusedAndNothingWritten) {
  const std::string host = scratch("calib_host"), j = write_journal("calib");
  make_host(host, kOtherCalib);
  const HostCounts before = counts(host);
  const auto rep = merge(host, j);
  EXPECT_EQ(rep.error, mapstore::MergeError::CalibrationMismatch);
  EXPECT_STREQ(mapstore::merge_error_name(rep.error), "calibration mismatch");
  EXPECT_NE(rep.message.find("00c0ffee12345678"), std::string::npos) << rep.message;
  EXPECT_EQ(counts(host), before);
  mapstore::MapDb db;
  ASSERT_TRUE(db.open(host, false).ok);
  std::string merged;
  db.get_meta(mapstore::merged_journal_key(rep.uuid), merged);
  EXPECT_EQ(merged, "") << "a refused journal is not recorded as merged";
}

TEST(JournalMerge, AJournalNamingNodesTheMapLacksOrANewerMapIsRefused) {
  const std::string host = scratch("lacks_host"), j = write_journal("lacks", {5, 0});
  make_host(host);
  const HostCounts before = counts(host);
  const auto rep = merge(host, j);
  EXPECT_EQ(rep.error, mapstore::MergeError::MapMismatch);
  EXPECT_NE(rep.message.find("experience 5, sequence 0"), std::string::npos) << rep.message;
  EXPECT_EQ(counts(host), before);
  const auto newer = merge(host, write_journal("newer", {0, 1}, 9));
  EXPECT_EQ(newer.error, mapstore::MergeError::MapMismatch);
  EXPECT_NE(newer.message.find("revision 9"), std::string::npos) << newer.message;
  EXPECT_EQ(counts(host), before);
}

TEST(JournalMerge, ADamagedLandmarkBlobIsRefusedAndNothingWritten) {
  const std::string host = scratch("blob_host"), j = write_journal("blob");
  make_host(host);
  const HostCounts before = counts(host);
  // One flipped byte inside the last node's descriptors: only the BLOB's CRC can notice.
  ASSERT_TRUE(exec(j, "UPDATE nodes SET landmarks = substr(landmarks, 1, 100) || x'5a' || substr(landmarks, 102) "
                      "WHERE id = (SELECT max(id) FROM nodes)"));
  const auto rep = merge(host, j);
  EXPECT_EQ(rep.error, mapstore::MergeError::Corrupt);
  EXPECT_NE(rep.message.find("checksum"), std::string::npos) << rep.message;
  EXPECT_EQ(counts(host), before) << "the first experience is intact, yet nothing is merged";
}

TEST(JournalMerge, FilesThatAreNotJournalsAreRefusedByName) {
  const std::string host = scratch("foreign_host");
  make_host(host);
  const HostCounts before = counts(host);
  const std::string text = scratch("text");
  std::ofstream(text) << "this is not a database, it is a shopping list\n";
  std::string damaged = write_journal("damaged");
  {
    std::fstream f(damaged, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(0);
    f << "garbage header!!";  // SQLite's 16-byte magic
  }
  const std::string missing = scratch("missing");
  for (const auto& [path, error, words] :
       {std::tuple{text, mapstore::MergeError::NotAJournal, "not a dub4 journal"},
        std::tuple{host, mapstore::MergeError::NotAJournal, "no journal_meta"},
        std::tuple{damaged, mapstore::MergeError::NotAJournal, "not a dub4 journal"},
        std::tuple{missing, mapstore::MergeError::NotAJournal, "cannot open"}}) {
    const auto rep = merge(host, path);
    EXPECT_EQ(rep.error, error) << path << ": " << rep.message;
    EXPECT_NE(rep.message.find(words), std::string::npos) << rep.message;
    EXPECT_NE(rep.message.find(path), std::string::npos) << "names the file: " << rep.message;
  }
  EXPECT_EQ(counts(host), before);
}

TEST(JournalMerge, AnInterruptedMergeIsCompletedWithoutDuplicates) {
  const std::string host = scratch("resume_host"), j = write_journal("resume");
  make_host(host);
  const auto first = merge(host, j);
  ASSERT_TRUE(first.ok()) << first.message;
  const HostCounts full = counts(host);
  // A crash after the last experience but before the path and the merge record.
  ASSERT_TRUE(exec(host, ("PRAGMA foreign_keys = ON; DELETE FROM paths; DELETE FROM map_meta WHERE key = '" +
                          mapstore::merged_journal_key(first.uuid) + "'")
                             .c_str()));
  const auto again = merge(host, j);
  ASSERT_TRUE(again.ok()) << again.message;
  EXPECT_EQ(again.already_present, 2);
  EXPECT_EQ(again.experiences, 0);
  const HostCounts now = counts(host);
  EXPECT_EQ(now.experiences, full.experiences);
  EXPECT_EQ(now.nodes, full.nodes);
  EXPECT_EQ(now.edges, full.edges);
  EXPECT_EQ(now.path_edges, full.path_edges);
  EXPECT_EQ(merge(host, j).error, mapstore::MergeError::AlreadyMerged);
}

// Schema version 1 (path edges name map nodes only, no kind columns) is still merged; a newer schema
// is refused by name, and the pod does not append to a version-1 journal.
// Versions 1 and 2 recorded no covariance on anchor and resume links: they merge with the documented
// conservative default (mapstore::unrecorded_link_covariance), never the tight 1e-4 I of old.
TEST(JournalMerge, OlderVersionsStillMergeAndANewerOneIsRefused) {
  const std::string host = scratch("v1_host"), j = write_journal("v1"), j2 = write_journal("v2"),
                    future = write_journal("v4");
  const auto ids = make_host(host);
  // The version-2 links table, exactly as that schema made it (no covariance).
  const char* v2_links =
      "CREATE TABLE v2 (experience INTEGER NOT NULL REFERENCES experiences(id) ON DELETE CASCADE, kind TEXT NOT NULL "
      "CHECK (kind IN ('anchor', 'resume')), map_experience INTEGER NOT NULL, map_sequence INTEGER NOT NULL, transform "
      "BLOB NOT NULL CHECK (length(transform) = 96), PRIMARY KEY (experience, kind));"
      "INSERT INTO v2 SELECT experience, kind, map_experience, map_sequence, transform FROM links; DROP TABLE links;"
      "ALTER TABLE v2 RENAME TO links;";
  ASSERT_TRUE(exec(j2, (std::string(v2_links) + "PRAGMA user_version = 2").c_str()));
  // Version 1: the same links, and path_edges without node kinds.
  ASSERT_TRUE(exec(j, (std::string(v2_links) +
                       "CREATE TABLE v1 (id INTEGER PRIMARY KEY, src_experience INTEGER NOT NULL, src_sequence INTEGER NOT "
                       "NULL, dst_experience INTEGER NOT NULL, dst_sequence INTEGER NOT NULL, timestamp REAL NOT NULL);"
                       "INSERT INTO v1 SELECT id, src_experience, src_sequence, dst_experience, dst_sequence, timestamp "
                       "FROM path_edges; DROP TABLE path_edges; ALTER TABLE v1 RENAME TO path_edges; PRAGMA user_version = 1")
                          .c_str()));
  journal::PodJournal pod({});
  const hal::Status append = pod.open(j, 2, kCalib, "pod-3");
  EXPECT_FALSE(append.ok);
  EXPECT_NE(std::string(append.message).find("version 1"), std::string::npos) << append.message;
  EXPECT_NE(std::string(append.message).find("merge it and start a new one"), std::string::npos) << append.message;
  const auto rep = merge(host, j);
  ASSERT_TRUE(rep.ok()) << rep.message;
  EXPECT_EQ(rep.experiences, 2);
  EXPECT_EQ(rep.path_edges, 3);
  {
    mapstore::MapDb db;
    ASSERT_TRUE(db.open(host, false).ok);
    std::vector<mapstore::PathEdgeInfo> pe;
    ASSERT_TRUE(db.path_edges(pe).ok);
    ASSERT_EQ(pe.size(), 3u);
    for (std::size_t s = 0; s < 3; ++s) {
      EXPECT_EQ(pe[s].src, ids[0][s]);
      EXPECT_EQ(pe[s].dst, ids[0][s + 1]);
    }
  }
  const auto rep2 = merge(host, j2);
  ASSERT_TRUE(rep2.ok()) << rep2.message;
  EXPECT_EQ(rep2.experiences, 2);
  int links = 0;
  for (const EdgeRow& e : host_edges(host))
    if (e.kind == int(EdgeKind::LoopClosure)) {
      ++links;
      EXPECT_TRUE(stores(e, mapstore::unrecorded_link_covariance())) << "edge " << e.src << " -> " << e.dst;
    }
  EXPECT_EQ(links, 2 * (2 + 1)) << "two journals, each two anchors and one resume";
  const Eigen::Matrix<double, 6, 6> C = mapstore::unrecorded_link_covariance();
  EXPECT_NEAR(std::sqrt(C(0, 0)), 0.25, 1e-12);
  EXPECT_NEAR(std::sqrt(C(5, 5)) * 180 / M_PI, 1.0, 1e-12);

  ASSERT_TRUE(exec(future, "PRAGMA user_version = 4"));
  const HostCounts before = counts(host);
  const auto newer = merge(host, future);
  EXPECT_EQ(newer.error, mapstore::MergeError::Version);
  EXPECT_NE(newer.message.find("version 4"), std::string::npos) << newer.message;
  EXPECT_EQ(counts(host), before);
}

// A path edge naming a node past the end of a journal experience the journal has is damage, not a
// lost write: the pod only names nodes it kept.
TEST(JournalMerge, APathEdgeNamingANodeAnExperienceLacksIsRefused) {
  const std::string host = scratch("badref_host"), j = write_journal("badref");
  make_host(host);
  ASSERT_TRUE(exec(j, "INSERT INTO path_edges (src_kind, src_experience, src_sequence, dst_kind, dst_experience, "
                      "dst_sequence, timestamp) SELECT 'map', 0, 1, 'journal', min(id), 3, 20.0 FROM experiences"));
  const HostCounts before = counts(host);
  const auto rep = merge(host, j);
  EXPECT_EQ(rep.error, mapstore::MergeError::Corrupt);
  EXPECT_NE(rep.message.find("names node 3 of journal experience"), std::string::npos) << rep.message;
  EXPECT_EQ(counts(host), before);
}

// Issue 14: an edge the host map would refuse (edge_fault: here a covariance that is not positive
// semi-definite, or a 1e300 translation) is refused with the journal's other checks, before anything
// is written; add_edge would otherwise stop the merge part way, after the first experience.
TEST(JournalMerge, AnEdgeTheHostMapWouldRefuseIsRefusedAndNothingWritten) {
  const struct {
    const char* table;
    const char* column;
    int index;
    double value;
    const char* expect;
  } cases[] = {{"odometry", "covariance", 14, -0.5, "positive semi-definite"},
               {"odometry", "transform", 3, 1e300, "translation"},
               {"links", "transform", 7, 1e300, "translation"}};
  for (const auto& c : cases) {
    const std::string host = scratch("edge_host"), j = write_journal("edge");
    make_host(host);
    const HostCounts before = counts(host);
    // The last row's value rewritten in place (a finite double, so only the value checks can tell).
    {
      sqlite3* db = nullptr;
      ASSERT_EQ(sqlite3_open(j.c_str(), &db), SQLITE_OK);
      const std::string table = c.table, col = c.column;
      sqlite3_stmt* st = nullptr;
      ASSERT_EQ(sqlite3_prepare_v2(db, ("SELECT rowid, " + col + " FROM " + table + " ORDER BY rowid DESC LIMIT 1").c_str(), -1,
                                   &st, nullptr),
                SQLITE_OK);
      ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
      const std::int64_t row = sqlite3_column_int64(st, 0);
      std::vector<double> v(std::size_t(sqlite3_column_bytes(st, 1)) / sizeof(double));
      std::memcpy(v.data(), sqlite3_column_blob(st, 1), v.size() * sizeof(double));
      sqlite3_finalize(st);
      ASSERT_LT(std::size_t(c.index), v.size());
      v[std::size_t(c.index)] = c.value;
      ASSERT_EQ(sqlite3_prepare_v2(db, ("UPDATE " + table + " SET " + col + " = ? WHERE rowid = ?").c_str(), -1, &st, nullptr),
                SQLITE_OK);
      sqlite3_bind_blob(st, 1, v.data(), int(v.size() * sizeof(double)), SQLITE_TRANSIENT);
      sqlite3_bind_int64(st, 2, row);
      EXPECT_EQ(sqlite3_step(st), SQLITE_DONE) << sqlite3_errmsg(db);
      sqlite3_finalize(st);
      sqlite3_close(db);
    }
    const auto rep = merge(host, j);
    EXPECT_EQ(rep.error, mapstore::MergeError::Corrupt) << c.table << "." << c.column << ": " << rep.message;
    EXPECT_NE(rep.message.find(c.expect), std::string::npos) << rep.message;
    EXPECT_EQ(counts(host), before) << "nothing is merged";
  }
}
