/* An LD_PRELOAD allocation counter for bench/soak.sh: every malloc, calloc, realloc, posix_memalign,
 * aligned_alloc, memalign, valloc and pvalloc of the process (operator new goes through malloc), on
 * every thread, increments one 64-bit counter in a file mapped shared (DUB4_ALLOC_PROBE_FILE), which the
 * soak reads while the pod runs: the count must not move once the pod is past init. Without the
 * variable it counts nothing. The allocations themselves are glibc's (__libc_*), unchanged. */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <stdint.h>
#include <stdlib.h>
#include <sys/mman.h>
#include <unistd.h>

extern void* __libc_malloc(size_t n);
extern void* __libc_calloc(size_t n, size_t size);
extern void* __libc_realloc(void* p, size_t n);
extern void* __libc_memalign(size_t alignment, size_t n);
extern void* __libc_valloc(size_t n);
extern void* __libc_pvalloc(size_t n);

static uint64_t* counter;

__attribute__((constructor)) static void probe_init(void) {
  const char* path = getenv("DUB4_ALLOC_PROBE_FILE");
  if (!path || !*path) return;
  const int fd = open(path, O_RDWR | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return;
  if (ftruncate(fd, sizeof(uint64_t)) == 0) {
    void* m = mmap(NULL, sizeof(uint64_t), PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
    if (m != MAP_FAILED) counter = (uint64_t*)m;
  }
  close(fd);
}

static inline void count(void) {
  if (counter) __atomic_fetch_add(counter, 1, __ATOMIC_RELAXED);
}

void* malloc(size_t n) {
  count();
  return __libc_malloc(n);
}
void* calloc(size_t n, size_t size) {
  count();
  return __libc_calloc(n, size);
}
void* realloc(void* p, size_t n) {
  count();
  return __libc_realloc(p, n);
}
void* memalign(size_t alignment, size_t n) {
  count();
  return __libc_memalign(alignment, n);
}
void* aligned_alloc(size_t alignment, size_t n) {
  count();
  return __libc_memalign(alignment, n);
}
int posix_memalign(void** out, size_t alignment, size_t n) {
  count();
  if (alignment < sizeof(void*) || (alignment & (alignment - 1))) return EINVAL;
  void* p = __libc_memalign(alignment, n);
  if (!p && n) return ENOMEM;
  *out = p;
  return 0;
}
void* valloc(size_t n) {
  count();
  return __libc_valloc(n);
}
void* pvalloc(size_t n) {
  count();
  return __libc_pvalloc(n);
}
