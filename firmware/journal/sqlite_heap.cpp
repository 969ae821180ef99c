#include "firmware/journal/sqlite_heap.h"

#include <sqlite3.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstring>
#include <iterator>
#include <memory>
#include <mutex>

namespace dub4::journal {

// A binary buddy allocator over one arena (after memsys5's scheme): block b of log k spans atoms
// [b, b + 2^k) and is aligned to 2^k atoms; ctrl[b] holds k, with kFree while it is on free list k.
// A free block's first 8 bytes link it into its list.
struct SqliteHeap::Arena {
  static constexpr int kMaxLog = 31;
  static constexpr std::uint8_t kFree = 0x80, kLogMask = 0x3F;
  static constexpr std::uint32_t kNone = 0xFFFFFFFFu;

  std::unique_ptr<std::byte[]> storage;
  std::byte* base = nullptr;  // storage, aligned to kAtom
  std::uint32_t blocks = 0;   // atoms
  int max_log = 0;            // largest block: kAtom << max_log
  std::unique_ptr<std::uint8_t[]> ctrl;
  std::uint32_t head[kMaxLog + 1];
  mutable std::mutex mutex;  // frees may come from any thread (never the frame path)
  std::size_t used = 0, high = 0;
  std::uint64_t failures = 0;

  explicit Arena(std::size_t bytes) {
    std::fill(std::begin(head), std::end(head), kNone);
    const std::size_t atoms = std::min<std::size_t>(bytes / kAtom, std::size_t(1) << kMaxLog);
    if (atoms == 0) return;
    storage = std::make_unique<std::byte[]>(atoms * kAtom + kAtom);  // zeroed: every page touched at init
    base = storage.get() + (kAtom - reinterpret_cast<std::uintptr_t>(storage.get()) % kAtom) % kAtom;
    blocks = std::uint32_t(atoms);
    ctrl = std::make_unique<std::uint8_t[]>(blocks);
    while (max_log < kMaxLog && (std::size_t(1) << (max_log + 1)) <= blocks) ++max_log;
    std::uint32_t at = 0;  // the arena as descending power-of-two blocks, each aligned to its size
    for (int k = max_log; k >= 0; --k)
      if (at + (std::uint32_t(1) << k) <= blocks) {
        ctrl[at] = std::uint8_t(k) | kFree;
        link(at, k);
        at += std::uint32_t(1) << k;
      }
  }
  bool contains(const void* p) const {
    const auto a = reinterpret_cast<std::uintptr_t>(p), b = reinterpret_cast<std::uintptr_t>(base);
    return a >= b && a < b + std::size_t(blocks) * kAtom;
  }
  std::uint32_t index(const void* p) const {
    return std::uint32_t((static_cast<const std::byte*>(p) - base) / std::ptrdiff_t(kAtom));
  }
  int log_for(std::size_t n) const {
    int k = 0;
    while (k <= max_log && (kAtom << k) < n) ++k;
    return k;  // > max_log: too big
  }
  std::uint32_t word(std::uint32_t b, int i) const {
    std::uint32_t v;
    std::memcpy(&v, base + std::size_t(b) * kAtom + 4 * i, 4);
    return v;
  }
  void set_word(std::uint32_t b, int i, std::uint32_t v) { std::memcpy(base + std::size_t(b) * kAtom + 4 * i, &v, 4); }
  void link(std::uint32_t b, int k) {  // word 0: next, word 1: previous
    set_word(b, 1, kNone);
    set_word(b, 0, head[k]);
    if (head[k] != kNone) set_word(head[k], 1, b);
    head[k] = b;
  }
  void unlink(std::uint32_t b, int k) {
    const std::uint32_t p = word(b, 1), n = word(b, 0);
    if (p == kNone) head[k] = n;
    else set_word(p, 0, n);
    if (n != kNone) set_word(n, 1, p);
  }
  void* allocate(std::size_t n) {
    const int k = log_for(std::max<std::size_t>(n, 1));
    std::lock_guard lock(mutex);
    int j = k;
    while (j <= max_log && head[j] == kNone) ++j;
    if (j > max_log) {
      ++failures;
      return nullptr;
    }
    const std::uint32_t b = head[j];
    unlink(b, j);
    while (j > k) {  // split: the upper half goes back on its free list
      --j;
      const std::uint32_t buddy = b + (std::uint32_t(1) << j);
      ctrl[buddy] = std::uint8_t(j) | kFree;
      link(buddy, j);
    }
    ctrl[b] = std::uint8_t(k);
    used += kAtom << k;
    high = std::max(high, used);
    return base + std::size_t(b) * kAtom;
  }
  void release(void* p) {
    std::lock_guard lock(mutex);
    std::uint32_t b = index(p);
    int k = ctrl[b] & kLogMask;
    used -= kAtom << k;
    while (k < max_log) {  // coalesce with the buddy while it is free and whole
      const std::uint32_t size = std::uint32_t(1) << k;
      const std::uint32_t buddy = (b >> k) & 1 ? b - size : b + size;
      if (buddy >= blocks || ctrl[buddy] != (std::uint8_t(k) | kFree)) break;
      unlink(buddy, k);
      ctrl[std::max(b, buddy)] = 0;
      b = std::min(b, buddy);
      ++k;
    }
    ctrl[b] = std::uint8_t(k) | kFree;
    link(b, k);
  }
  std::size_t size(const void* p) const {
    std::lock_guard lock(mutex);
    return kAtom << (ctrl[index(p)] & kLogMask);
  }
};

namespace {

// The process's arenas; a pointer is freed into the one that holds it.
std::atomic<SqliteHeap::Arena*> g_arenas[SqliteHeap::kMaxHeaps];
thread_local SqliteHeap::Arena* t_arena = nullptr;  // the calling thread's binding (trivial: no TLS allocation)
sqlite3_mem_methods g_default{};                    // SQLite's own allocator, for every unbound thread

SqliteHeap::Arena* owner(const void* p) {
  for (auto& slot : g_arenas)
    if (SqliteHeap::Arena* a = slot.load(std::memory_order_acquire); a && a->contains(p)) return a;
  return nullptr;
}

void* x_malloc(int n) {
  if (SqliteHeap::Arena* a = t_arena) return a->allocate(std::size_t(n));
  return g_default.xMalloc(n);
}
void x_free(void* p) {
  if (SqliteHeap::Arena* a = owner(p)) a->release(p);
  else g_default.xFree(p);
}
int x_size(void* p) {
  if (SqliteHeap::Arena* a = owner(p)) return int(a->size(p));
  return g_default.xSize(p);
}
int x_roundup(int n) {
  if (SqliteHeap::Arena* a = t_arena) {
    const int k = a->log_for(std::size_t(n));
    return k > a->max_log ? n : int(SqliteHeap::kAtom << k);  // too big for the arena: allocate() refuses it
  }
  return g_default.xRoundup(n);
}
// SQLite passes n through xRoundup first. Within one arena a block big enough stays; otherwise the
// memory moves to the calling thread's allocator (it may have been made on another thread).
void* x_realloc(void* p, int n) {
  SqliteHeap::Arena* from = owner(p);
  SqliteHeap::Arena* to = t_arena;
  if (!from && !to) return g_default.xRealloc(p, n);
  const std::size_t old = from ? from->size(p) : std::size_t(g_default.xSize(p));
  if (from && from == to && old >= std::size_t(n)) return p;
  void* q = to ? to->allocate(std::size_t(n)) : g_default.xMalloc(n);
  if (!q) return nullptr;
  std::memcpy(q, p, std::min(old, std::size_t(n)));
  x_free(p);
  return q;
}
int x_init(void*) { return g_default.xInit ? g_default.xInit(g_default.pAppData) : SQLITE_OK; }
void x_shutdown(void*) {
  if (g_default.xShutdown) g_default.xShutdown(g_default.pAppData);
}

// Before main: SQLite's allocator can only be replaced before its first use.
const bool g_installed = [] {
  if (sqlite3_config(SQLITE_CONFIG_GETMALLOC, &g_default) != SQLITE_OK) return false;
  static const sqlite3_mem_methods methods{x_malloc, x_free, x_realloc, x_size, x_roundup, x_init, x_shutdown, nullptr};
  return sqlite3_config(SQLITE_CONFIG_MALLOC, &methods) == SQLITE_OK;
}();

}  // namespace

bool SqliteHeap::installed() { return g_installed; }

SqliteHeap::Bind::Bind(SqliteHeap* heap) : previous_(t_arena) { t_arena = heap && heap->ok() ? heap->arena_ : nullptr; }
SqliteHeap::Bind::~Bind() { t_arena = previous_; }

SqliteHeap::SqliteHeap(std::size_t bytes) : arena_(new Arena(bytes)) {
  if (!arena_->blocks) return;
  for (auto& slot : g_arenas) {
    Arena* empty = nullptr;
    if (slot.compare_exchange_strong(empty, arena_, std::memory_order_acq_rel)) {
      registered_ = true;
      break;
    }
  }
}

SqliteHeap::~SqliteHeap() {
  if (registered_ && used() != 0) {  // SQLite may still free into it: it stays, registered
    std::fprintf(stderr, "dub4 journal: warning: SQLite still holds %zu bytes of a journal heap: left allocated\n", used());
    return;
  }
  for (auto& slot : g_arenas) {
    Arena* me = arena_;
    if (registered_ && slot.compare_exchange_strong(me, nullptr, std::memory_order_acq_rel)) break;
  }
  delete arena_;
}

std::size_t SqliteHeap::capacity() const { return std::size_t(arena_->blocks) * kAtom; }
std::size_t SqliteHeap::used() const {
  std::lock_guard lock(arena_->mutex);
  return arena_->used;
}
std::size_t SqliteHeap::high_water() const {
  std::lock_guard lock(arena_->mutex);
  return arena_->high;
}
std::uint64_t SqliteHeap::failures() const {
  std::lock_guard lock(arena_->mutex);
  return arena_->failures;
}
void* SqliteHeap::allocate(std::size_t n) { return ok() ? arena_->allocate(n) : nullptr; }
void SqliteHeap::release(void* p) {
  if (p && ok()) arena_->release(p);
}
std::size_t SqliteHeap::size(const void* p) const { return arena_->size(p); }
std::size_t SqliteHeap::roundup(std::size_t n) const {
  const int k = arena_->log_for(n);
  return k > arena_->max_log ? 0 : kAtom << k;
}

}  // namespace dub4::journal
