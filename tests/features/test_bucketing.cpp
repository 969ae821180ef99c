// Grid bucketing: per-cell limits, strongest kept, deterministic under input order.
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <random>
#include <set>
#include <tuple>
#include <vector>

#include "core/common/fixed_vector.h"
#include "core/features/grid_bucketing.h"

namespace dub4 {
namespace {

constexpr int kW = 640, kH = 480;

// Distinct positions, scores from a small range so that ties are common.
std::vector<Keypoint> random_keypoints(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::set<std::pair<int, int>> used;
  std::vector<Keypoint> out;
  while (int(out.size()) < n) {
    const int x = int(rng() % kW), y = int(rng() % kH);
    if (!used.insert({x, y}).second) continue;
    out.push_back({float(x), float(y), float(20 + rng() % 12)});
  }
  // A crowded corner: one cell gets far more than its share.
  for (int i = 0; i < 40; ++i) out.push_back({float(1 + i % 8), float(1 + i / 8), float(30 + i % 5)});
  return out;
}

int cell_of(const Keypoint& k, const BucketConfig& cfg) {
  return int(k.y) * cfg.rows / kH * cfg.cols + int(k.x) * cfg.cols / kW;
}

using Key = std::tuple<float, float, float>;
Key key(const Keypoint& k) { return {k.x, k.y, k.score}; }

std::vector<Key> run(const std::vector<Keypoint>& in, const BucketConfig& cfg, std::size_t capacity) {
  BoundedVector<Keypoint> kps(in.size()), out(capacity);
  for (const Keypoint& k : in) kps.push_back(k);
  EXPECT_TRUE(bucket_keypoints(kps, kW, kH, cfg, out));
  EXPECT_EQ(kps.size(), in.size());  // permuted, nothing lost
  std::vector<Key> got;
  for (const Keypoint& k : out) got.push_back(key(k));
  return got;
}

TEST(Bucketing, KeepsTheStrongestPerCellUpToTheLimit) {
  const std::vector<Keypoint> in = random_keypoints(1500, 1);
  const BucketConfig cfg{8, 6, 5};
  std::map<int, std::vector<Keypoint>> by_cell;
  for (const Keypoint& k : in) by_cell[cell_of(k, cfg)].push_back(k);
  std::vector<Key> expect;
  for (auto& [cell, ks] : by_cell) {
    std::sort(ks.begin(), ks.end(), stronger_keypoint);
    for (std::size_t i = 0; i < ks.size() && i < 5; ++i) expect.push_back(key(ks[i]));
  }
  std::vector<Key> got = run(in, cfg, 10000);
  std::map<int, int> per_cell;
  for (const Key& k : got) ++per_cell[cell_of({std::get<0>(k), std::get<1>(k), 0}, cfg)];
  for (const auto& [cell, n] : per_cell) EXPECT_LE(n, 5) << cell;
  std::sort(got.begin(), got.end());
  std::sort(expect.begin(), expect.end());
  EXPECT_EQ(got, expect);
}

TEST(Bucketing, SmallOutputCoversEveryCellFirst) {
  const std::vector<Keypoint> in = random_keypoints(1500, 2);
  const BucketConfig cfg{8, 6, 5};
  const std::vector<Key> all = run(in, cfg, 10000);
  const std::vector<Key> part = run(in, cfg, 60);  // 48 cells: every best, then 12 seconds
  ASSERT_EQ(part.size(), 60u);
  std::set<int> cells;
  for (std::size_t i = 0; i < 48; ++i) cells.insert(cell_of({std::get<0>(part[i]), std::get<1>(part[i]), 0}, cfg));
  EXPECT_EQ(cells.size(), 48u);
  EXPECT_TRUE(std::equal(part.begin(), part.begin() + 48, all.begin()));  // rank 0 identical
  // The 12 seconds taken are the strongest of the 48 second-ranked candidates.
  std::vector<Key> seconds(all.begin() + 48, all.begin() + 96);
  std::sort(seconds.begin(), seconds.end(), [](const Key& a, const Key& b) {
    return stronger_keypoint({std::get<0>(a), std::get<1>(a), std::get<2>(a)},
                             {std::get<0>(b), std::get<1>(b), std::get<2>(b)});
  });
  std::vector<Key> expect(seconds.begin(), seconds.begin() + 12), got(part.begin() + 48, part.end());
  std::sort(expect.begin(), expect.end());
  std::sort(got.begin(), got.end());
  EXPECT_EQ(got, expect);
}

TEST(Bucketing, DeterministicUnderInputOrder) {
  std::vector<Keypoint> in = random_keypoints(800, 3);
  const BucketConfig cfg{5, 4, 3};
  const std::vector<Key> first = run(in, cfg, 50);
  std::mt19937 rng(9);
  for (int i = 0; i < 5; ++i) {
    std::shuffle(in.begin(), in.end(), rng);
    EXPECT_EQ(run(in, cfg, 50), first);
  }
}

TEST(Bucketing, RejectsBadGrids) {
  BoundedVector<Keypoint> kps(4), out(4);
  kps.push_back({1, 1, 1});
  EXPECT_FALSE(bucket_keypoints(kps, kW, kH, {0, 4, 1}, out));
  EXPECT_FALSE(bucket_keypoints(kps, kW, kH, {4, 4, 0}, out));
  EXPECT_FALSE(bucket_keypoints(kps, kW, kH, {64, 64, 1}, out));
  EXPECT_FALSE(bucket_keypoints(kps, 0, kH, {4, 4, 1}, out));
  EXPECT_TRUE(bucket_keypoints(kps, kW, kH, {4, 4, 1}, out));
  EXPECT_EQ(out.size(), 1u);
}

}  // namespace
}  // namespace dub4
