#include "firmware/journal/pod_journal.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <system_error>

namespace dub4::journal {
namespace {

constexpr std::int64_t kWarningEveryMs = 10'000;  // a full disk must not flood the pod's log

JournalCapacity sanitised(JournalCapacity c) {
  c.max_pending_experiences = std::max(1, c.max_pending_experiences);
  c.max_nodes_per_experience = std::max(1, c.max_nodes_per_experience);
  c.max_landmarks_per_node = std::max(1, c.max_landmarks_per_node);
  c.max_landmarks_per_experience = std::max(c.max_landmarks_per_node, c.max_landmarks_per_experience);
  c.max_path_edges = std::max(1, c.max_path_edges);
  c.path_batch = std::clamp(c.path_batch, 1, c.max_path_edges);
  c.flush_interval_ms = std::max(1, c.flush_interval_ms);
  return c;
}

std::int64_t now_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// One slot more than may be pending: the frame path can record while max_pending_experiences wait.
int slot_count(const JournalCapacity& c) { return c.max_pending_experiences + 1; }

}  // namespace

PodJournal::PodJournal(const JournalCapacity& capacity)
    : cap_(sanitised(capacity)),
      ready_(std::size_t(slot_count(cap_))),
      free_(std::size_t(slot_count(cap_))),
      path_(std::size_t(cap_.max_path_edges)) {
  if (cap_.sqlite_heap_bytes > 0) heap_ = std::make_unique<SqliteHeap>(std::size_t(cap_.sqlite_heap_bytes));
  for (int i = 0; i < slot_count(cap_); ++i) {
    slots_.push_back(std::make_unique<ExperienceSlot>(cap_));
    free_.push(i);  // before any thread runs: the writer is this ring's producer from then on
  }
  batch_.reserve(std::size_t(cap_.max_path_edges));
}

PodJournal::~PodJournal() { close(); }

hal::Status PodJournal::open(const std::string& path, std::uint64_t map_revision, const StereoCalib& calibration,
                             const std::string& pod_id) {
  return open(path, {map_revision, calib_hash(calibration), pod_id, &calibration});
}

hal::Status PodJournal::open(const std::string& path, std::uint64_t map_revision, std::uint64_t calib_hash,
                             const std::string& pod_id) {
  return open(path, {map_revision, calib_hash, pod_id, nullptr});
}

hal::Status PodJournal::open(const std::string& path, const JournalIdentity& id) {
  if (is_open()) return hal::Status::error("%s: journal already open (%s)", path.c_str(), writer_.uuid().c_str());
  if (heap_ && !SqliteHeap::installed())
    return hal::Status::error("%s: SQLite was in use before the journal's heap could be installed", path.c_str());
  if (heap_ && !heap_->ok())
    return hal::Status::error("%s: no SQLite heap for the journal (%lld bytes; at most %d journals at once)",
                              path.c_str(), cap_.sqlite_heap_bytes, SqliteHeap::kMaxHeaps);
  {
    // The connection, its schema and statements live in the heap from the start, like everything after.
    SqliteHeap::Bind bind(heap_.get());
    if (hal::Status s = writer_.open(path, id, cap_.max_file_bytes, std::size_t(cap_.max_landmarks_per_node)); !s)
      return s;
  }
  next_id_ = writer_.next_experience_id();  // before the writer thread: the frame path owns it from here
  stop_ = false;
  healthy_ = true;
  try {
    thread_ = std::thread(&PodJournal::writer_main, this);
  } catch (const std::system_error& e) {
    SqliteHeap::Bind bind(heap_.get());
    writer_.close();
    return hal::Status::error("%s: cannot start the journal writer: %s", path.c_str(), e.what());
  }
  running_.store(true, std::memory_order_release);
  return {};
}

void PodJournal::close() {
  if (!thread_.joinable()) return;
  stop_ = true;
  set_writer_paused(false);
  wake();
  thread_.join();
  running_.store(false, std::memory_order_release);
  {
    SqliteHeap::Bind bind(heap_.get());
    writer_.close();
  }
  if (current_ >= 0) held_ = current_;  // an experience not ended is discarded
  current_ = -1;
  recording_ = Recording::Idle;
}

// ---- frame path ----

void PodJournal::wake() {
  if (!wake_pending_.exchange(true)) wake_.release();  // at most one post outstanding
}

bool PodJournal::begin_experience(NodeRef anchor, const Eigen::Isometry3d& T_anchor_first,
                                  const Eigen::Matrix<double, 6, 6>& cov_anchor_first, double time, const char* condition) {
  if (recording_ == Recording::Active) return false;
  int slot = held_;
  held_ = -1;
  if (!is_open() || (slot < 0 && !free_.pop(slot))) {
    held_ = slot;
    experiences_dropped_.fetch_add(1, std::memory_order_relaxed);
    recording_ = Recording::Dropped;
    return false;
  }
  ExperienceSlot& s = *slots_[std::size_t(slot)];
  s.reset();
  s.id = next_id_++;  // also when it is later abandoned: an id once handed out is never reused
  s.anchor = anchor;
  s.T_anchor_first = T_anchor_first;
  s.cov_anchor_first = cov_anchor_first;
  s.start_time = time;
  std::snprintf(s.condition, sizeof s.condition, "%s", condition ? condition : "");
  current_ = slot;
  recording_ = Recording::Active;
  return true;
}

bool PodJournal::add_node(double time, const Eigen::Isometry3d& T_prev_this, const Eigen::Matrix<double, 6, 6>& cov,
                          const MapLandmark* lms, std::uint32_t n) {
  if (recording_ != Recording::Active) return false;
  ExperienceSlot& s = *slots_[std::size_t(current_)];
  // Motion from the last kept node (or, before any, from node 0's own frame) to this one.
  const Eigen::Isometry3d T = s.seen_node ? Eigen::Isometry3d(s.T_pending * T_prev_this) : s.T_pending;
  const Eigen::Matrix<double, 6, 6> C = s.seen_node ? Eigen::Matrix<double, 6, 6>(s.cov_pending + cov) : s.cov_pending;
  s.seen_node = true;
  if (s.nodes.full() || n > std::uint32_t(cap_.max_landmarks_per_node) || s.landmarks.size() + n > s.landmarks.capacity()) {
    s.T_pending = T;
    s.cov_pending = C;
    nodes_dropped_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  JournalNode node;
  node.time = time;
  node.first_landmark = std::uint32_t(s.landmarks.size());
  node.landmark_count = n;
  if (s.nodes.empty()) {
    s.T_anchor_first = s.T_anchor_first * T;  // the nodes dropped before it move the anchor link instead
    s.cov_anchor_first += C;
  } else {
    node.T_prev_this = T;
    node.covariance = C;
  }
  s.nodes.push_back(node);
  std::copy(lms, lms + n, s.landmarks.end());
  s.landmarks.resize(s.landmarks.size() + n);
  s.T_pending.setIdentity();
  s.cov_pending.setZero();
  return true;
}

bool PodJournal::last_node(NodeRef& out) const {
  if (recording_ != Recording::Active) return false;
  const ExperienceSlot& s = *slots_[std::size_t(current_)];
  if (s.nodes.empty()) return false;
  out = journal_node(s.id, std::uint32_t(s.nodes.size() - 1));  // the writer's nodes.sequence
  return true;
}

bool PodJournal::end_experience(bool resumed, NodeRef resume, const Eigen::Isometry3d& T_last_resume,
                                const Eigen::Matrix<double, 6, 6>& cov_last_resume) {
  const bool active = recording_ == Recording::Active;
  recording_ = Recording::Idle;
  if (!active) return false;
  ExperienceSlot& s = *slots_[std::size_t(current_)];
  if (s.nodes.empty()) {  // every node was dropped: nothing to link
    held_ = current_;
    current_ = -1;
    experiences_dropped_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  s.resumed = resumed;
  s.resume = resume;
  s.T_last_resume = s.T_pending * T_last_resume;
  s.cov_last_resume = s.cov_pending + cov_last_resume;
  ready_.push(current_);  // never full: the ring has a place for every slot
  current_ = -1;
  wake();
  return true;
}

void PodJournal::abandon_experience() {
  if (recording_ == Recording::Active) {
    held_ = current_;
    current_ = -1;
  }
  recording_ = Recording::Idle;
}

bool PodJournal::add_path_edge(NodeRef from, NodeRef to, double time) {
  if (!is_open() || !path_.push({from, to, time})) {
    path_edges_dropped_.fetch_add(1, std::memory_order_relaxed);
    wake();
    return false;
  }
  if (++edges_since_wake_ >= cap_.path_batch) {
    edges_since_wake_ = 0;
    wake();
  }
  return true;
}

// ---- any thread ----

PodJournal::Counters PodJournal::counters() const {
  return {experiences_written_.load(), experiences_dropped_.load(), nodes_dropped_.load(),
          path_edges_written_.load(), path_edges_dropped_.load(), write_errors_.load()};
}

PodJournal::HeapUsage PodJournal::heap_usage() const {
  if (!heap_) return {0, 0, 0, 0};
  return {heap_->capacity(), heap_->used(), heap_->high_water(), heap_->failures()};
}

void PodJournal::last_error(char* out, std::size_t n) const {
  if (!n) return;
  std::lock_guard lock(error_mutex_);
  std::snprintf(out, n, "%s", error_);
}

bool PodJournal::flush() {
  if (!is_open() || pause_requested_.load()) return false;
  const std::uint64_t experiences = ready_.pushed(), edges = path_.pushed();
  wake();
  for (;;) {
    const std::uint64_t seen = progress_.load();
    if (experiences_done_.load() >= experiences && path_edges_done_.load() >= edges) return true;
    progress_.wait(seen);
  }
}

void PodJournal::set_writer_paused(bool paused) {
  pause_requested_.store(paused);
  if (!paused) {
    pause_requested_.notify_all();
    return;
  }
  if (!thread_.joinable()) return;
  wake();
  while (!parked_.load()) parked_.wait(false);
}

// ---- writer thread ----

void PodJournal::writer_main() {
  // Below the frame loop's priority: SQLite and the flash get the CPU time the frame loop leaves.
  setpriority(PRIO_PROCESS, id_t(::syscall(SYS_gettid)), 10);
  SqliteHeap::Bind bind(heap_.get());  // SQLite's memory on this thread: the heap allocated at init
  for (;;) {
    if (pause_requested_.load()) {
      parked_.store(true);
      parked_.notify_all();
      pause_requested_.wait(true);
      parked_.store(false);
    }
    (void)wake_.try_acquire_for(std::chrono::milliseconds(cap_.flush_interval_ms));
    wake_pending_.store(false);
    if (pause_requested_.load()) continue;
    write_queued_experiences();
    write_queued_path_edges();
    if (stop_.load() && ready_.pushed() == ready_.popped() && path_.pushed() == path_.popped()) return;
  }
}

void PodJournal::write_queued_experiences() {
  char err[sizeof error_];
  for (int slot; !pause_requested_.load() && ready_.pop(slot);) {
    if (writer_.write_experience(*slots_[std::size_t(slot)], err, sizeof err)) {
      experiences_written_.fetch_add(1);
      healthy_.store(true);
    } else {
      experiences_dropped_.fetch_add(1);
      report_failure("experience dropped", err);
    }
    free_.push(slot);
    experiences_done_.fetch_add(1);
    progress_.fetch_add(1);
    progress_.notify_all();
  }
}

void PodJournal::write_queued_path_edges() {
  batch_.clear();
  for (PathEdgeRecord e; batch_.size() < batch_.capacity() && path_.pop(e);) batch_.push_back(e);
  if (batch_.empty()) return;
  char err[sizeof error_];
  if (writer_.write_path_edges(batch_.data(), batch_.size(), err, sizeof err)) {
    path_edges_written_.fetch_add(batch_.size());
    healthy_.store(true);
  } else {
    path_edges_dropped_.fetch_add(batch_.size());
    report_failure("path edges dropped", err);
  }
  path_edges_done_.fetch_add(batch_.size());
  progress_.fetch_add(1);
  progress_.notify_all();
}

void PodJournal::report_failure(const char* what, const char* error) {
  write_errors_.fetch_add(1);
  healthy_.store(false);
  {
    std::lock_guard lock(error_mutex_);
    std::snprintf(error_, sizeof error_, "%s", error);
  }
  const std::int64_t now = now_ms();
  if (now - last_warning_ms_ < kWarningEveryMs) {
    ++warnings_suppressed_;
    return;
  }
  std::fprintf(stderr, "dub4 journal: warning: %s: %s", what, error);
  if (warnings_suppressed_) std::fprintf(stderr, " (%d more since the last warning)", warnings_suppressed_);
  std::fprintf(stderr, "\n");
  last_warning_ms_ = now;
  warnings_suppressed_ = 0;
}

}  // namespace dub4::journal
