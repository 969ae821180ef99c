#pragma once
// The pod journal (docs/JOURNAL.md): new experiences (thesis §4.3.3: a stretch where localisation
// failed, linked to the map node it left and the one it localised against again) and path memory
// (thesis §5.3) go to a separate SQLite file, which `dub4-map merge` later brings into the host map.
//
// Frame path (begin/add_node/end/abandon_experience, add_path_edge): one thread, the frame loop. No heap,
// no locks, no waiting: it fills a preallocated slot and hands it over through lock-free SPSC rings,
// then wakes the writer with a semaphore post (a futex wake on Linux). When capacity runs out it returns
// false and counts the drop. The writer thread owns the SQLite connection and writes each experience
// in one transaction and path edges in batches; a failed write (disk full, I/O) is rolled back, counted
// and reported on stderr (rate-limited), and the frame path only ever sees it in counters()/healthy().
// The writer allocates nothing either once open: its statements are prepared at open, its BLOBs are
// encoded into buffers sized then, and SQLite's own memory comes from a fixed heap allocated by the
// constructor (JournalCapacity::sqlite_heap_bytes, firmware/journal/sqlite_heap.h). A write SQLite
// cannot fit in it fails like a full disk: rolled back, counted, reported.
#include <Eigen/Geometry>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <semaphore>
#include <string>
#include <thread>
#include <vector>

#include "core/localise/map_landmark.h"
#include "firmware/journal/journal_types.h"
#include "firmware/journal/journal_writer.h"
#include "firmware/journal/sqlite_heap.h"
#include "firmware/journal/spsc_ring.h"
#include "hal/log/status.h"

namespace dub4::journal {

class PodJournal {
 public:
  explicit PodJournal(const JournalCapacity& capacity);  // every buffer, and SQLite's heap, is allocated here (init)
  ~PodJournal();                                          // close()
  PodJournal(const PodJournal&) = delete;
  PodJournal& operator=(const PodJournal&) = delete;

  // Creates the journal (or reopens one recorded against the same map revision, calibration and pod)
  // and starts the writer thread. WAL, synchronous=NORMAL, foreign keys, user_version schema.
  // With the camera's calibration (the pod's), a new journal records it, so the merge can match the
  // journal's nodes against the map; calib_hash alone (tests) leaves that out.
  hal::Status open(const std::string& path, std::uint64_t map_revision, const StereoCalib& calibration,
                   const std::string& pod_id);
  hal::Status open(const std::string& path, std::uint64_t map_revision, std::uint64_t calib_hash,
                   const std::string& pod_id);
  // Writes everything handed over, stops the writer and closes the file. An experience still being
  // recorded is discarded: only the caller knows whether it is long enough to keep. Not on the frame path.
  void close();
  bool is_open() const { return running_.load(std::memory_order_acquire); }
  const std::string& uuid() const { return writer_.uuid(); }  // the journal's identity, valid after open()
  const JournalCapacity& capacity() const { return cap_; }

  // ---- frame path ----
  // The robot left the map at `anchor` (a map node); T_anchor_first is the experience's first node in
  // the anchor's frame, cov_anchor_first its covariance (the localiser's, in the solver's Delta
  // coordinates: translation, rotation); `time` is when it left. False (experience dropped and
  // counted) when every slot is taken or the journal is not open; false without a count while another
  // experience is open.
  bool begin_experience(NodeRef anchor, const Eigen::Isometry3d& T_anchor_first,
                        const Eigen::Matrix<double, 6, 6>& cov_anchor_first, double time, const char* condition);
  // Appends a node: its pose in the previous node's frame (ignored for the first node) with the
  // odometry covariance, and its landmarks (copied). A node beyond capacity (nodes, landmarks per node
  // or per experience) is dropped and counted, and its motion is folded into the next kept node's
  // edge, or the anchor link for a first node (covariances add, first order), so the chain and the
  // links stay correct.
  bool add_node(double time, const Eigen::Isometry3d& T_prev_this, const Eigen::Matrix<double, 6, 6>& cov,
                const MapLandmark* landmarks, std::uint32_t count);
  // The journal node the last kept add_node made in the open experience: what path edges through it
  // name. False when no experience is open or it has no kept node yet; a dropped node has no name.
  bool last_node(NodeRef& out) const;
  // Hands the experience to the writer. resumed: localised again at `resume`, T_last_resume being that
  // node in the frame of the last node added, cov_last_resume its covariance (motions folded in from
  // dropped nodes are added). False if no experience (or no node) was being recorded.
  bool end_experience(bool resumed, NodeRef resume, const Eigen::Isometry3d& T_last_resume,
                      const Eigen::Matrix<double, 6, 6>& cov_last_resume);
  void abandon_experience();  // too short to keep: the slot is reused by the next experience
  // The path moved from `from` to `to` (map nodes, or journal nodes last_node() named); queued and
  // written in batches. An edge naming an experience that is then abandoned or fails to be written
  // is skipped by the merge: queue edges through an experience only once it has ended.
  bool add_path_edge(NodeRef from, NodeRef to, double time);

  // ---- any thread ----
  struct Counters {
    std::uint64_t experiences_written, experiences_dropped, nodes_dropped, path_edges_written, path_edges_dropped,
        write_errors;
  };
  Counters counters() const;
  // The writer's SQLite heap (all zero when sqlite_heap_bytes is 0): bytes, in use, most ever in use,
  // allocations it refused (each a failed write).
  struct HeapUsage {
    std::uint64_t capacity, used, high_water, failures;
  };
  HeapUsage heap_usage() const;
  bool healthy() const { return healthy_.load(std::memory_order_acquire); }  // false after a failed write until one succeeds
  void last_error(char* out, std::size_t n) const;  // text of the last writer error ("" if none)
  // Blocks until everything handed over before the call is written or dropped. False if not open or paused.
  bool flush();
  // Test hook (and for a pod that must keep its flash quiet for a while): paused, the writer finishes
  // the write in progress and waits, so the calling threads are the only ones touching the heap; the
  // frame path keeps queueing until capacity runs out. Returns once the writer is parked / released.
  void set_writer_paused(bool paused);

 private:
  void wake();
  void writer_main();
  void write_queued_experiences();
  void write_queued_path_edges();
  void report_failure(const char* what, const char* error);

  hal::Status open(const std::string& path, const JournalIdentity& id);

  JournalCapacity cap_;
  std::unique_ptr<SqliteHeap> heap_;  // before writer_: SQLite frees into it until the writer closes
  std::vector<std::unique_ptr<ExperienceSlot>> slots_;
  SpscRing<int> ready_;  // frame -> writer: ended experiences, in order
  SpscRing<int> free_;   // writer -> frame: written slots
  SpscRing<PathEdgeRecord> path_;
  std::vector<PathEdgeRecord> batch_;  // the writer's path edges being written
  JournalWriter writer_;
  std::thread thread_;

  // Frame thread only.
  enum class Recording : std::uint8_t { Idle, Active, Dropped };
  Recording recording_ = Recording::Idle;
  int current_ = -1, held_ = -1;  // slot being filled; slot kept after an abandon
  std::uint32_t next_id_ = 1;     // journal id of the next experience begun (never reused in a file)
  int edges_since_wake_ = 0;

  std::counting_semaphore<> wake_{0};
  std::atomic<bool> wake_pending_{false}, stop_{false}, running_{false};
  std::atomic<bool> pause_requested_{false}, parked_{false};
  std::atomic<std::uint64_t> experiences_done_{0}, path_edges_done_{0}, progress_{0};
  std::atomic<std::uint64_t> experiences_written_{0}, experiences_dropped_{0}, nodes_dropped_{0};
  std::atomic<std::uint64_t> path_edges_written_{0}, path_edges_dropped_{0}, write_errors_{0};
  std::atomic<bool> healthy_{true};

  mutable std::mutex error_mutex_;  // writer and diagnostics only, never the frame path
  char error_[320] = {};
  std::int64_t last_warning_ms_ = -1'000'000;  // writer thread only
  int warnings_suppressed_ = 0;
};

}  // namespace dub4::journal
