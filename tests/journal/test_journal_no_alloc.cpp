// No thread of the journal allocates once it is open, counted with tests/vo/alloc_counter.h (this
// binary's only TU to include it; it counts malloc, calloc, realloc and operator new on every thread).
// First the frame path alone: begin/add_node/last_node/end/abandon_experience and add_path_edge
// (through map and journal nodes) over many experiences, each burst with the writer parked, so the
// slots it reuses are ones the writer has really written and returned. Then frame path and writer
// together: the writer's statements and BLOB buffers are made at open, and SQLite's memory comes from
// the journal's fixed heap (firmware/journal/sqlite_heap.h), whose allocator is checked on its own too.
#include <gtest/gtest.h>

#include <random>
#include <utility>

#include "alloc_counter.h"
#include "tests/journal/journal_fixtures.h"

using namespace dub4;
using namespace dub4::journal_test;

TEST(PodJournalNoAlloc, TheFramePathMakesNoHeapAllocation) {
  {
    test::AllocationScope control;
    std::vector<int> v(16);
    ASSERT_GT(control.count(), 0) << "the counter must see an allocation, or this test proves nothing";
  }
  const std::string path = scratch("noalloc");
  journal::JournalCapacity cap;
  cap.max_pending_experiences = 4;
  cap.max_landmarks_per_experience = 8 * 300;
  journal::PodJournal j(cap);
  ASSERT_TRUE(j.open(path, 2, kCalib, "pod-heap").ok);
  const auto lms = landmarks(300, 9);
  const Eigen::Isometry3d T = pose(1, 0.01, 0.02);
  const Eigen::Matrix<double, 6, 6> C = covariance(0.01);

  constexpr int kBursts = 10, kExperiencesPerBurst = 5, kNodes = 8, kEdgesPerBurst = 200;
  std::vector<journal::PathEdgeRecord> stretch(kNodes);  // the caller's, sized before the measured bursts
  long allocations = 0;
  int refused = 0, path_edges = 0;
  for (int burst = 0; burst < kBursts; ++burst) {
    j.set_writer_paused(true);
    {
      test::AllocationScope scope;
      for (int x = 0; x < kExperiencesPerBurst; ++x) {
        refused += !j.begin_experience({0, std::uint32_t(x)}, T, kLinkCov, burst + 0.1 * x, "snow");
        journal::NodeRef at{0, std::uint32_t(x)}, n;
        std::size_t edges = 0;
        const auto node = [&](double t) {  // a node and the path edge into it, queued once the experience ends
          refused += !j.add_node(t, T, C, lms.data(), 300);
          refused += !j.last_node(n);
          stretch[edges++] = {std::exchange(at, n), n, t};
        };
        for (int k = 0; k < kNodes; ++k) node(burst + 0.01 * k);
        if (x == 2) {  // an abandoned one reuses its slot, and its path edges are never queued
          j.abandon_experience();
          refused += !j.begin_experience({0, std::uint32_t(x)}, T, kLinkCov, burst + 0.1 * x, "snow");
          at = {0, std::uint32_t(x)};
          edges = 0;
          node(burst);
        }
        refused += !j.end_experience(x % 2 == 0, {1, 1}, T, kLinkCov);
        for (std::size_t e = 0; e < edges; ++e) refused += !j.add_path_edge(stretch[e].from, stretch[e].to, stretch[e].time);
        path_edges += int(edges);
      }
      for (int e = 0; e < kEdgesPerBurst; ++e) refused += !j.add_path_edge({0, std::uint32_t(e % 6)}, {1, 2}, burst + 0.001 * e);
      allocations += scope.count();
    }
    j.set_writer_paused(false);
    ASSERT_TRUE(j.flush());
  }
  EXPECT_EQ(allocations, 0) << "heap allocations in the frame path";
  EXPECT_EQ(refused, 0) << "every call did its work (nothing refused for capacity)";
  const auto c = j.counters();
  EXPECT_EQ(c.experiences_written, std::uint64_t(kBursts * kExperiencesPerBurst));
  EXPECT_EQ(c.path_edges_written, std::uint64_t(kBursts * kEdgesPerBurst + path_edges));
  EXPECT_EQ(c.experiences_dropped + c.nodes_dropped + c.path_edges_dropped + c.write_errors, 0u);
}

// Frame path and writer at once, the writer really writing (transactions, WAL appends and checkpoints,
// page cache churn): not one heap allocation on any thread, and SQLite's memory stayed in its heap.
TEST(PodJournalNoAlloc, TheWriterThreadMakesNoHeapAllocationEither) {
  const std::string path = scratch("noalloc_writer");
  journal::JournalCapacity cap;
  cap.max_pending_experiences = 4;
  cap.max_nodes_per_experience = 64;
  cap.max_landmarks_per_node = 500;
  cap.max_landmarks_per_experience = 64 * 500;
  cap.path_batch = 16;
  cap.flush_interval_ms = 5;
  journal::PodJournal j(cap);
  ASSERT_TRUE(j.open(path, 2, kCalib, "pod-writer").ok);
  const auto lms = landmarks(500, 3);
  const Eigen::Isometry3d T = pose(1, 0.01, 0.02);
  const Eigen::Matrix<double, 6, 6> C = covariance(0.01);
  // Enough experiences that the WAL passes SQLite's 1000-page autocheckpoint several times.
  constexpr int kExperiences = 60, kNodes = 40;
  long allocations = 0;
  {
    test::AllocationScope scope;
    for (int x = 0; x < kExperiences; ++x) {
      while (!j.begin_experience({0, std::uint32_t(x % 6)}, T, kLinkCov, x, "sleet")) j.flush();  // slots all waiting
      for (int k = 0; k < kNodes; ++k) ASSERT_TRUE(j.add_node(x + 0.01 * k, T, C, lms.data(), 500));
      ASSERT_TRUE(j.end_experience(x % 2 == 0, {1, 1}, T, kLinkCov));
      for (int e = 0; e < 30; ++e) ASSERT_TRUE(j.add_path_edge({0, std::uint32_t(e % 6)}, {1, 2}, x + 0.001 * e));
    }
    ASSERT_TRUE(j.flush());
    allocations = scope.count();
  }
  EXPECT_EQ(allocations, 0) << "heap allocations by the frame path or the writer thread";
  const auto c = j.counters();
  EXPECT_EQ(c.experiences_written, std::uint64_t(kExperiences));
  EXPECT_EQ(c.path_edges_written, std::uint64_t(kExperiences * 30));
  EXPECT_EQ(c.write_errors, 0u);
  const auto h = j.heap_usage();
  EXPECT_EQ(h.capacity, std::uint64_t(cap.sqlite_heap_bytes)) << "SQLite's memory is the heap given";
  EXPECT_GT(h.high_water, 0u);
  EXPECT_LT(h.high_water, h.capacity);
  EXPECT_EQ(h.failures, 0u);
  j.close();
  EXPECT_EQ(j.heap_usage().used, 0u) << "closing the connection returns all of SQLite's memory to the heap";
  EXPECT_GT(std::filesystem::file_size(path), std::uintmax_t(kExperiences) * kNodes * 500 * 52) << "it really wrote";
  std::printf("SQLite heap: %llu of %llu bytes at most\n", (unsigned long long)h.high_water, (unsigned long long)h.capacity);

  // The control: the same writer on SQLite's default allocator is seen allocating on its thread.
  cap.sqlite_heap_bytes = 0;
  journal::PodJournal plain(cap);
  ASSERT_TRUE(plain.open(scratch("noalloc_plain"), 2, kCalib, "pod-plain").ok);
  {
    test::AllocationScope scope;
    ASSERT_TRUE(plain.begin_experience({0, 0}, T, kLinkCov, 1, "sleet"));
    for (int k = 0; k < kNodes; ++k) ASSERT_TRUE(plain.add_node(1 + 0.01 * k, T, C, lms.data(), 500));
    ASSERT_TRUE(plain.end_experience(false, {}, T, kLinkCov));
    ASSERT_TRUE(plain.flush());
    EXPECT_GT(scope.count(), 0) << "the counter must see the writer thread's SQLite allocations, or this test proves nothing";
  }
  EXPECT_EQ(plain.counters().experiences_written, 1u);
}

// The buddy allocator under random traffic: blocks never overlap, are aligned to the atom, hold what
// was written into them, and every byte comes back on free (used() 0, one block again: the largest
// allocation fits). A full heap refuses and counts; a refused allocation never reaches the process heap.
TEST(SqliteHeap, RandomTrafficNeverOverlapsAndCoalescesBackToOneBlock) {
  journal::SqliteHeap heap(1 << 20);
  ASSERT_TRUE(heap.ok());
  EXPECT_EQ(heap.capacity(), std::size_t(1) << 20);
  struct Block {
    unsigned char* p;
    std::size_t n;
    unsigned char fill;
  };
  std::vector<Block> live;
  live.reserve(4096);
  std::mt19937 rng(7);
  long allocations = 0;
  {
    test::AllocationScope scope;
    for (int step = 0; step < 20000; ++step) {
      if (live.size() < 4000 && (live.empty() || rng() % 3 != 0)) {
        const std::size_t n = 1 + rng() % (rng() % 8 == 0 ? 40000 : 300);
        auto* p = static_cast<unsigned char*>(heap.allocate(n));
        if (!p) continue;
        ASSERT_EQ(reinterpret_cast<std::uintptr_t>(p) % journal::SqliteHeap::kAtom, 0u);
        ASSERT_GE(heap.size(p), n);
        ASSERT_EQ(heap.size(p), heap.roundup(n));
        const unsigned char fill = static_cast<unsigned char>(step);
        std::memset(p, fill, n);
        live.push_back({p, n, fill});
      } else {
        const std::size_t i = rng() % live.size();
        for (std::size_t k = 0; k < live[i].n; ++k) ASSERT_EQ(live[i].p[k], live[i].fill) << "a block was overwritten";
        heap.release(live[i].p);
        live[i] = live.back();
        live.pop_back();
      }
    }
    allocations = scope.count();
  }
  EXPECT_EQ(allocations, 0);
  for (const Block& b : live) {
    for (std::size_t k = 0; k < b.n; ++k) ASSERT_EQ(b.p[k], b.fill);
    heap.release(b.p);
  }
  EXPECT_EQ(heap.used(), 0u);
  EXPECT_GT(heap.high_water(), 0u);
  void* all = heap.allocate(heap.capacity());
  EXPECT_NE(all, nullptr) << "freed blocks coalesced back into one";
  const std::uint64_t refused = heap.failures();
  EXPECT_EQ(heap.allocate(1), nullptr) << "full";
  EXPECT_EQ(heap.failures(), refused + 1);
  heap.release(all);
  EXPECT_EQ(heap.allocate(heap.capacity() + 1), nullptr) << "larger than the heap";
  EXPECT_EQ(heap.used(), 0u);
}
