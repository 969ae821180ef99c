// solve_p3p, ransac_pose and solve_pose never touch the heap: global operator new (and, outside
// AddressSanitizer builds, malloc) are replaced by counting versions, and Eigen's own run-time check
// is armed around the calls.
#ifndef EIGEN_RUNTIME_NO_MALLOC
#define EIGEN_RUNTIME_NO_MALLOC
#endif
// The replacements below pair new with free by design (the standard allows replacing both).
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

namespace {
std::atomic<long> g_allocations{0};
std::atomic<long> g_eigen_asserts{0};
}  // namespace

// Eigen's malloc check reports through eigen_assert, which Release builds compile out: count instead.
#define eigen_assert(x)                     \
  do {                                      \
    if (!(x)) g_eigen_asserts.fetch_add(1); \
  } while (false)

#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "core/geometry/p3p.h"
#include "core/geometry/pose_solver.h"
#include "core/geometry/ransac_pose.h"
#include "tests/geometry/synthetic_scene.h"

// clang 14 does not define __SANITIZE_ADDRESS__ under ASan; __has_feature says so.
#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define __SANITIZE_ADDRESS__ 1
#endif
#endif
#if !defined(__SANITIZE_ADDRESS__)
// glibc's allocator under its internal names, so the replacements can forward to it.
extern "C" void* __libc_malloc(std::size_t);
extern "C" void* __libc_calloc(std::size_t, std::size_t);
extern "C" void* __libc_realloc(void*, std::size_t);
extern "C" void* malloc(std::size_t size) noexcept {
  g_allocations.fetch_add(1);
  return __libc_malloc(size);
}
extern "C" void* calloc(std::size_t count, std::size_t size) noexcept {
  g_allocations.fetch_add(1);
  return __libc_calloc(count, size);
}
extern "C" void* realloc(void* p, std::size_t size) noexcept {
  g_allocations.fetch_add(1);
  return __libc_realloc(p, size);
}
#endif

void* operator new(std::size_t size) {
  g_allocations.fetch_add(1);
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  g_allocations.fetch_add(1);
  return std::malloc(size ? size : 1);
}
void* operator new[](std::size_t size, const std::nothrow_t& tag) noexcept { return operator new(size, tag); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace dub4 {
namespace {

// Counts heap allocations made by f, with Eigen's dynamic allocation forbidden meanwhile.
template <typename F>
long allocations_in(F&& f) {
  const long before = g_allocations.load();
  Eigen::internal::set_is_malloc_allowed(false);
  f();
  Eigen::internal::set_is_malloc_allowed(true);
  return g_allocations.load() - before;
}

TEST(NoAllocation, CountersWork) {
  static int* volatile sink = nullptr;  // volatile: the new/delete pair may not be elided
  EXPECT_GT(allocations_in([] {
              sink = new int(3);
              delete sink;
            }),
            0);
  const long asserts = g_eigen_asserts.load();
  allocations_in([] {
    Eigen::VectorXd v(16);
    v.setZero();
  });
  EXPECT_GT(g_eigen_asserts.load(), asserts) << "Eigen's run-time malloc check is not armed";
}

TEST(NoAllocation, GeometryFunctionsAllocateNothing) {
  std::mt19937 rng(41);
  const MonoCamera cam = test::test_camera();
  test::SceneOptions o;
  o.count = 300;
  o.noise_px = 0.5;
  o.fraction_at_infinity = 0.1;
  PoseDelta d;
  d << 1, 0.2, 0, 0.01, 0.02, 0.1;
  const Eigen::Isometry3d T = transform_from_delta(d);
  std::vector<Association> a = test::make_scene(rng, cam, T, o);
  test::make_outliers(rng, a, 200);
  const int n = static_cast<int>(a.size());
  std::vector<std::uint8_t> mask(a.size());

  Eigen::Vector3d bearings[3], points[3];
  for (int i = 0; i < 3; ++i) {
    bearings[i] = Eigen::Vector3d((a[i].uv.x() - cam.cx) / cam.fx, (a[i].uv.y() - cam.cy) / cam.fy, 1);
    points[i] = a[i].X.head<3>() / a[i].X[3];
  }
  Eigen::Matrix3d R[kMaxP3PSolutions];
  Eigen::Vector3d t[kMaxP3PSolutions];
  int solutions = 0;
  RansacResult r;
  PoseSolution s;
  const long asserts = g_eigen_asserts.load();
  EXPECT_EQ(allocations_in([&] { solutions = solve_p3p(bearings, points, R, t); }), 0);
  EXPECT_EQ(allocations_in([&] { r = ransac_pose(a.data(), n, cam, RansacConfig{}, 3, mask.data()); }), 0);
  EXPECT_EQ(allocations_in([&] { s = solve_pose(a.data(), n, cam, r.T_live_ref, SolverConfig{}, mask.data()); }), 0);
  EXPECT_EQ(g_eigen_asserts.load(), asserts);
  // The calls did real work.
  EXPECT_GT(solutions, 0);
  EXPECT_TRUE(r.ok);
  EXPECT_EQ(s.status, SolveStatus::Converged);
}

}  // namespace
}  // namespace dub4
