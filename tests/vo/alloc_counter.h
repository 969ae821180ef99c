#pragma once
// Counts heap allocations while armed: on glibc without AddressSanitizer it interposes malloc, calloc
// and realloc (glibc lets a program replace them; the originals stay reachable as __libc_*) and routes
// operator new through malloc; under ASan or TSan, which own malloc, only operator new is counted.
// Include in exactly one translation unit per test binary; other translation units of that binary
// that need AllocationScope define DUB4_ALLOC_COUNTER_SCOPE_ONLY before including it (no hooks).
#include <atomic>
#include <cstdlib>
#include <new>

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

#ifndef DUB4_ALLOC_COUNTER_SCOPE_ONLY
// A sanitizer's runtime owns malloc (ASan, TSan): GCC says so with __SANITIZE_*__, clang 14 only
// through __has_feature.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define DUB4_SANITIZER_OWNS_MALLOC 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define DUB4_SANITIZER_OWNS_MALLOC 1
#endif
#endif
#if defined(__GLIBC__) && !defined(DUB4_SANITIZER_OWNS_MALLOC)
extern "C" void* __libc_malloc(std::size_t);
extern "C" void* __libc_calloc(std::size_t, std::size_t);
extern "C" void* __libc_realloc(void*, std::size_t);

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
// Counted in malloc. noinline: inlined into callers, GCC takes the malloc/free inside for a mismatched
// new/delete pair (-Wmismatched-new-delete).
[[gnu::noinline]] void* operator new(std::size_t n) {
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
#else
[[gnu::noinline]] void* operator new(std::size_t n) {
  dub4::test::note_allocation();
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
#endif
[[gnu::noinline]] void* operator new[](std::size_t n) { return operator new(n); }
// The nothrow forms too (std::stable_sort's temporary buffer uses them): counted like the others, and
// paired with the free() below, so that ASan sees no new/free mismatch.
[[gnu::noinline]] void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return operator new(n);
  } catch (...) {
    return nullptr;
  }
}
[[gnu::noinline]] void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  return operator new(n, std::nothrow);
}
[[gnu::noinline]] void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete(void* p) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete[](void* p) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete(void* p, std::size_t) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
#endif  // DUB4_ALLOC_COUNTER_SCOPE_ONLY
