// pod_memory_budget against what the constructors really allocate: operator new is counted in bytes
// while each module is built from the same config. Each budget term must match to 0.5 % plus 16 KiB:
// what it leaves out is fixed-size members, a few kilobytes.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "core/camera/stereo_calib.h"
#include "firmware/config/pod_config.h"
#include "firmware/journal/pod_journal.h"

namespace {
std::atomic<bool> g_counting{false};
std::atomic<std::uint64_t> g_bytes{0};

void* counted(std::size_t n, std::size_t align) {
  if (g_counting.load(std::memory_order_relaxed)) g_bytes.fetch_add(n, std::memory_order_relaxed);
  void* p = align > alignof(std::max_align_t) ? std::aligned_alloc(align, (n + align - 1) / align * align)
                                              : std::malloc(n ? n : 1);
  if (!p) throw std::bad_alloc();
  return p;
}

// Bytes operator new hands out while building one object.
template <class Build>
std::uint64_t bytes_allocated_by(Build&& build) {
  g_bytes = 0;
  g_counting = true;
  auto object = build();
  g_counting = false;
  return g_bytes.load();
}
}  // namespace

void* operator new(std::size_t n) { return counted(n, 0); }
void* operator new[](std::size_t n) { return counted(n, 0); }
void* operator new(std::size_t n, std::align_val_t a) { return counted(n, std::size_t(a)); }
void* operator new[](std::size_t n, std::align_val_t a) { return counted(n, std::size_t(a)); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace dub4::config {
namespace {

constexpr int kWidth = 640, kHeight = 480;

StereoCalib calib() {
  StereoCalib c;
  c.width = kWidth;
  c.height = kHeight;
  c.fx = c.fy = 500;
  c.cx = 320;
  c.cy = 240;
  c.baseline = 0.5;
  c.invariance_alpha = invariance_alpha_from_wavelengths(470, 540, 620);  // a colour camera: every cue on
  return c;
}

void expect_close(std::uint64_t estimate, std::uint64_t measured, const char* what) {
  EXPECT_GT(measured, 0u) << what;
  EXPECT_NEAR(double(estimate), double(measured), 0.005 * double(measured) + 16384) << what;
}

PodConfig pod_with_journal() {
  PodConfig cfg;
  cfg.journal.path = "/tmp/journal.sqlite";
  return cfg;
}

TEST(MemoryBudget, MapCacheIsExactlyWhatTheBundleReserves) {
  PodConfig cfg;
  cfg.map.capacity = {64, 700, 300};
  const PodMemoryBudget b = pod_memory_budget(cfg);
  mapstore::MapBundle bundle(cfg.map.capacity);
  EXPECT_EQ(b.map_cache, bundle.cache_bytes());
}

// Defaults, and a small pod whose every capacity differs, so each term is seen to scale.
PodConfig small_pod() {
  PodConfig cfg = pod_with_journal();
  std::string error;
  for (const char* o : {"map.cache_nodes=128", "map.max_landmarks_per_node=500", "map.max_region_nodes=512",
                        "map.cache_patch_banks=16", "map.max_patches_per_place=200",
                        "localiser.max_nodes=4096", "localiser.max_candidates=64", "localiser.max_attempts=6",
                        "localiser.max_workers=3", "localiser.max_live=700", "localiser.max_landmarks=900",
                        "localiser.max_path_edges=5000", "localiser.max_paths=40", "localiser.window_T=7",
                        "vo.max_features=500", "vo.max_raw_corners=2000", "journal.max_pending_experiences=1",
                        "journal.max_nodes_per_experience=32", "journal.max_landmarks_per_experience=8000",
                        "journal.max_path_edges=300", "cues.brief_inv.capacity=200", "cues.surf_gray.capacity=100",
                        "cues.surf_inv.enabled=false"})
    EXPECT_TRUE(apply_override(o, cfg, error)) << error;
  return cfg;
}

class MemoryBudgetOf : public ::testing::TestWithParam<bool> {};

TEST_P(MemoryBudgetOf, EachTermMatchesItsConstructor) {
  const PodConfig cfg = GetParam() ? small_pod() : pod_with_journal();
  const PodMemoryBudget b = pod_memory_budget(cfg, kWidth, kHeight);
  expect_close(b.map_cache + b.map_search,
               bytes_allocated_by([&] { return std::make_unique<mapstore::MapBundle>(cfg.map.capacity); }), "map");
  expect_close(b.localiser, bytes_allocated_by([&] {
                 return std::make_unique<Localiser>(left_camera(calib()), kWidth, kHeight, cfg.localiser);
               }),
               "localiser");
  expect_close(b.vo, bytes_allocated_by([&] { return std::make_unique<VisualOdometry>(calib(), cfg.vo); }), "vo");
  expect_close(b.cues, bytes_allocated_by([&] { return std::make_unique<PointCues>(calib(), cfg.cues, 3); }), "cues");
  expect_close(b.patches, bytes_allocated_by([&] {
                 return std::make_unique<AcfExtractor>(kWidth, kHeight, cfg.pipeline.patches.acf);
               }) + AcfExtractor::output_bytes(kWidth, kHeight),
               "patches");
  expect_close(b.journal,
               bytes_allocated_by([&] { return std::make_unique<journal::PodJournal>(cfg.journal.capacity); }),
               "journal");
  EXPECT_EQ(b.total(), b.map_cache + b.map_search + b.localiser + b.vo + b.cues + b.patches + b.journal + b.records);
  EXPECT_EQ(pod_memory_budget_bytes(cfg, kWidth, kHeight), b.total());
}

INSTANTIATE_TEST_SUITE_P(DefaultAndSmall, MemoryBudgetOf, ::testing::Bool());

TEST(MemoryBudget, ImagePlanesNeedTheImageSizeAndTheJournalItsPath) {
  PodConfig cfg = pod_with_journal();
  EXPECT_GE(pod_memory_budget(cfg, kWidth, kHeight).vo, pod_memory_budget(cfg).vo + 6u * kWidth * kHeight);
  EXPECT_GT(pod_memory_budget(cfg).journal, 0u);
  cfg.journal.path.clear();
  EXPECT_EQ(pod_memory_budget(cfg).journal, 0u);
}

}  // namespace
}  // namespace dub4::config
