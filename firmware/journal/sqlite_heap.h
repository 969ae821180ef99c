#pragma once
// SQLite's memory on the pod (rule 2: after init, no thread allocates). The journal writer's SQLite
// connection (page cache, statements, record buffers, WAL index, checkpoints) takes its memory from a
// fixed arena allocated when the journal is constructed, never from the process heap.
//
// SQLite has one allocator per process (sqlite3_config(SQLITE_CONFIG_MALLOC), settable only before
// sqlite3_initialize), and Debian's build has no memsys5 (SQLITE_CONFIG_HEAP). So a program that links
// the journal installs, at start-up (static initialisation, before main and before any SQLite use), a
// dispatching allocator: an allocation made on a thread bound to a SqliteHeap comes from that heap's
// arena; one made on any other thread goes to SQLite's own default allocator, exactly as without it.
// Frees, sizes and reallocations go to whichever arena holds the pointer, so memory may move between
// threads (a connection opened on one thread and used on another). Host tools bind no thread and keep
// SQLite's defaults.
//
// The arena is a binary buddy allocator: blocks of kAtom << k bytes, split on allocation and coalesced
// with their buddy on free. An allocation it cannot serve returns null, and SQLite reports SQLITE_NOMEM:
// a journal write fails (counted, rolled back) instead of the heap growing.
#include <cstddef>
#include <cstdint>

namespace dub4::journal {

class SqliteHeap {
 public:
  struct Arena;  // the registered state: outlives the handle if SQLite still holds its memory
  static constexpr std::size_t kAtom = 64;  // smallest block, bytes

  // True when the dispatching allocator is SQLite's (installed at start-up). False if SQLite had been
  // initialised before (then no heap can serve SQLite and binding one has no effect).
  static bool installed();

  // Allocates (and touches) the arena: `bytes` rounded down to kAtom. The process holds at most
  // kMaxHeaps at once; beyond that, or with bytes < kAtom, ok() is false.
  explicit SqliteHeap(std::size_t bytes);
  // A heap that still holds SQLite memory (a connection not closed) is left allocated and registered,
  // so SQLite's later frees stay valid; that leak is reported on stderr.
  ~SqliteHeap();
  SqliteHeap(const SqliteHeap&) = delete;
  SqliteHeap& operator=(const SqliteHeap&) = delete;
  bool ok() const { return registered_; }

  // While alive, SQLite allocations on the constructing thread come from `heap` (nullptr: SQLite's
  // default allocator). Nests: the previous binding is restored.
  class Bind {
   public:
    explicit Bind(SqliteHeap* heap);
    ~Bind();
    Bind(const Bind&) = delete;
    Bind& operator=(const Bind&) = delete;

   private:
    Arena* previous_;
  };

  std::size_t capacity() const;
  std::size_t used() const;        // bytes in blocks handed out
  std::size_t high_water() const;  // most ever used
  std::uint64_t failures() const;  // allocations refused

  // The allocator itself (also what the dispatcher calls), from any thread. size: a block's bytes;
  // roundup: the block size an allocation of n bytes takes (0 if none can hold it).
  void* allocate(std::size_t n);
  void release(void* p);
  std::size_t size(const void* p) const;
  std::size_t roundup(std::size_t n) const;

  static constexpr int kMaxHeaps = 16;

 private:
  Arena* arena_ = nullptr;
  bool registered_ = false;
};

}  // namespace dub4::journal
