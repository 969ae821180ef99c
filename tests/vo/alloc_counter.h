#pragma once
// Counts heap allocations while armed: interposes malloc, calloc and realloc (glibc lets a program
// replace them; the originals stay reachable as __libc_*), and routes operator new through malloc.
// Include in exactly one translation unit per test binary.
#include <atomic>
#include <cstdlib>
#include <new>

extern "C" void* __libc_malloc(std::size_t);
extern "C" void* __libc_calloc(std::size_t, std::size_t);
extern "C" void* __libc_realloc(void*, std::size_t);

namespace dub4::test {
inline std::atomic<long> g_allocations{0};
inline std::atomic<bool> g_armed{false};
struct AllocationScope {
  AllocationScope() {
    g_allocations = 0;
    g_armed = true;
  }
  ~AllocationScope() { g_armed = false; }
  long count() const { return g_allocations.load(); }
};
inline void note_allocation() {
  if (g_armed.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace dub4::test

extern "C" void* malloc(std::size_t n) {
  dub4::test::note_allocation();
  return __libc_malloc(n);
}
extern "C" void* calloc(std::size_t n, std::size_t k) {
  dub4::test::note_allocation();
  return __libc_calloc(n, k);
}
extern "C" void* realloc(void* p, std::size_t n) {
  dub4::test::note_allocation();
  return __libc_realloc(p, n);
}
[[gnu::noinline]] void* operator new(std::size_t n) {
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
[[gnu::noinline]] void* operator new[](std::size_t n) {
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
[[gnu::noinline]] void operator delete(void* p) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete[](void* p) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete(void* p, std::size_t) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
