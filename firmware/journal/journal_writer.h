#pragma once
// The journal's SQLite side, used by PodJournal's writer thread only (open() runs before the thread
// starts). Schema and meaning of every table: docs/JOURNAL.md; the merge reads it in
// mapstore/journal_merge.cpp. Transforms and covariances use the host map's BLOB layout (3x4 [R|t] and
// 6x6, row-major little-endian doubles), landmarks mapstore's landmark BLOB.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/camera/stereo_calib.h"
#include "firmware/journal/journal_types.h"
#include "hal/log/status.h"

struct sqlite3;
struct sqlite3_stmt;

namespace dub4::journal {

struct JournalIdentity {
  std::uint64_t map_revision = 0, calib_hash = 0;
  std::string pod_id;
  const StereoCalib* calibration = nullptr;  // stored in a new journal when given (calib_hash is its hash)
};

class JournalWriter {
 public:
  // SQLite's page cache for the journal connection (PRAGMA cache_size): with the node BLOB buffers it
  // bounds the connection's memory, which the journal's SQLite heap must hold (pod_journal.h).
  static constexpr std::size_t kCacheBytes = 1 << 20;

  JournalWriter() = default;
  ~JournalWriter();
  JournalWriter(const JournalWriter&) = delete;
  JournalWriter& operator=(const JournalWriter&) = delete;

  // Creates the file with a fresh uuid, or reopens a journal with the same identity (a pod restarted
  // mid-drive); anything else (another map revision, calibration or pod, a foreign file) is refused.
  hal::Status open(const std::string& path, const JournalIdentity& id, long long max_file_bytes,
                   std::size_t max_landmarks_per_node);
  void close();
  const std::string& uuid() const { return uuid_; }
  // The id for the next experience of this session, past every id the file already uses (after open()).
  std::uint32_t next_experience_id() const { return next_experience_id_; }

  // One experience in one transaction, under its slot's id; on failure it is rolled back and err says why.
  // Neither write allocates outside SQLite (statements prepared at open, BLOBs encoded into buffers
  // sized then); SQLite's own memory comes from whatever heap the calling thread is bound to.
  bool write_experience(const ExperienceSlot& slot, char* err, std::size_t n);
  // Path edges in one transaction.
  bool write_path_edges(const PathEdgeRecord* edges, std::size_t count, char* err, std::size_t n);

 private:
  hal::Status create_schema(const JournalIdentity& id);
  hal::Status check_identity(const JournalIdentity& id);
  hal::Status read_next_experience_id();
  bool fail(const char* what, char* err, std::size_t n);
  bool step_done(sqlite3_stmt* st);

  sqlite3* db_ = nullptr;
  sqlite3_stmt* insert_experience_ = nullptr;
  sqlite3_stmt* insert_node_ = nullptr;
  sqlite3_stmt* insert_odometry_ = nullptr;
  sqlite3_stmt* insert_link_ = nullptr;
  sqlite3_stmt* insert_path_edge_ = nullptr;
  sqlite3_stmt *begin_ = nullptr, *commit_ = nullptr, *rollback_ = nullptr;
  std::string path_, uuid_;
  std::uint32_t next_experience_id_ = 1;
  std::vector<std::uint8_t> blob_;  // one node's landmark BLOB, sized at open for the largest node
};

}  // namespace dub4::journal
