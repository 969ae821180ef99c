// The per-frame feature functions allocate nothing: global operator new is replaced for this test
// binary, and (on glibc without sanitizers) malloc, calloc and realloc are interposed, forwarding to
// glibc's __libc_* originals. Allocations are counted only while a CountAllocations scope is alive.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <vector>

#include "core/common/fixed_vector.h"
#include "core/features/brief.h"
#include "core/features/fast.h"
#include "core/features/grid_bucketing.h"
#include "core/image/blur.h"
#include "core/image/grayscale.h"
#include "core/image/integral_image.h"
#include "core/image/pyramid.h"
#include "feature_test_images.h"

namespace {

std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};

void count_one() {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
}

struct CountAllocations {
  CountAllocations() {
    g_allocations = 0;
    g_counting = true;
  }
  ~CountAllocations() { g_counting = false; }
  long stop() {
    g_counting = false;
    return g_allocations.load();
  }
};

void* counted_alloc(std::size_t n) {
  count_one();
  return std::malloc(n == 0 ? 1 : n);
}

}  // namespace

// clang 14 does not define __SANITIZE_ADDRESS__ under ASan; __has_feature says so.
#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define __SANITIZE_ADDRESS__ 1
#endif
#endif
#if defined(__GLIBC__) && !defined(__SANITIZE_ADDRESS__)
#define DUB4_COUNT_MALLOC 1
extern "C" void* __libc_malloc(std::size_t);
extern "C" void* __libc_calloc(std::size_t, std::size_t);
extern "C" void* __libc_realloc(void*, std::size_t);
extern "C" void* malloc(std::size_t n) noexcept {
  count_one();
  return __libc_malloc(n);
}
extern "C" void* calloc(std::size_t n, std::size_t size) noexcept {
  count_one();
  return __libc_calloc(n, size);
}
extern "C" void* realloc(void* p, std::size_t n) noexcept {
  count_one();
  return __libc_realloc(p, n);
}
#endif

// With malloc interposed, operator new is counted there; otherwise here. noinline: inlined into
// callers, GCC takes the malloc/free inside for a mismatched new/delete pair (-Wmismatched-new-delete).
#ifdef DUB4_COUNT_MALLOC
[[gnu::noinline]] void* operator new(std::size_t n) {
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
#else
[[gnu::noinline]] void* operator new(std::size_t n) {
  if (void* p = counted_alloc(n)) return p;
  throw std::bad_alloc();
}
#endif
[[gnu::noinline]] void* operator new[](std::size_t n) { return operator new(n); }
[[gnu::noinline]] void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return std::malloc(n == 0 ? 1 : n); }
[[gnu::noinline]] void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return std::malloc(n == 0 ? 1 : n); }
[[gnu::noinline]] void operator delete(void* p) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete[](void* p) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete(void* p, std::size_t) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace dub4 {
namespace {

TEST(NoAllocation, CounterSeesAllocations) {
  CountAllocations scope;
  auto* leak_check = new std::vector<int>(100);
  delete leak_check;
  EXPECT_GE(scope.stop(), 2);  // the vector object and its buffer
#ifdef DUB4_COUNT_MALLOC
  CountAllocations raw;
  void* p = std::malloc(64);
  std::free(p);
  EXPECT_EQ(raw.stop(), 1);
#endif
  (void)counted_alloc;
}

TEST(NoAllocation, FeaturePipelineAllocatesNothingPerCall) {
  constexpr int kW = 320, kH = 240;
  // Everything sized at "init".
  const test::OwnedImage rgb = test::random_image(kW, kH, 1, 3);
  const test::OwnedImage texture = test::textured_image(kW, kH, 2);
  test::OwnedImage gray(kW, kH), smooth(kW, kH), score(kW, kH);
  std::vector<std::uint16_t> blur_scratch(blur_scratch_size(kW));
  std::vector<std::uint8_t> pyramid_storage(pyramid_storage_size(kW, kH, 4));
  std::vector<std::uint32_t> integral((kW + 1) * (kH + 1));
  BoundedVector<Keypoint> raw(500), kept(200);  // raw fills up: the keep-strongest path runs too
  std::vector<Descriptor256> descriptors(500);
  std::vector<std::uint8_t> valid(500);
  const BriefPattern pattern = make_brief_pattern();
  Pyramid pyramid;

  std::size_t found = 0, described = 0;
  bool ok = true;
  CountAllocations scope;
  for (int frame = 0; frame < 3; ++frame) {
    ok &= rgb_to_gray(rgb.cview(), gray.view());
    ok &= copy_gray(texture.cview(), gray.view());
    ok &= blur(gray.cview(), smooth.view(), {BlurKernel::binomial, 2}, blur_scratch);
    ok &= blur(gray.cview(), smooth.view(), {BlurKernel::box, 3}, blur_scratch);
    ok &= build_pyramid(gray.cview(), 4, pyramid_storage, pyramid);
    ok &= integral_image(gray.cview(), make_view(integral.data(), kW + 1, kH + 1));
    found = detect_fast(gray.cview(), {10, 16, true}, score.view(), raw);
    ok &= bucket_keypoints(raw, kW, kH, {8, 6, 4}, kept);
    described = compute_brief(smooth.cview(), kept, pattern, descriptors, valid);
  }
  const long allocations = scope.stop();
  EXPECT_TRUE(ok);
  EXPECT_GT(found, raw.capacity());
  EXPECT_GT(kept.size(), 150u);  // 8 x 6 cells x 4, less a few sparse cells
  EXPECT_EQ(described, kept.size());
  EXPECT_EQ(allocations, 0);
}

}  // namespace
}  // namespace dub4
