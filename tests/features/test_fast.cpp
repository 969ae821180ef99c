// FAST-9 against a brute-force segment test, on random, textured and synthetic images.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <random>
#include <tuple>
#include <vector>

#include "core/common/fixed_vector.h"
#include "core/features/fast.h"
#include "feature_test_images.h"

namespace dub4 {
namespace {

using test::OwnedImage;

// The 16-pixel circle of radius 3, clockwise from the top, written out independently of fast.cpp.
constexpr std::array<std::array<int, 2>, 16> kCircle = {{{0, -3}, {1, -3}, {2, -2}, {3, -1}, {3, 0}, {3, 1},
                                                          {2, 2}, {1, 3}, {0, 3}, {-1, 3}, {-2, 2}, {-3, 1},
                                                          {-3, 0}, {-3, -1}, {-2, -2}, {-1, -3}}};

bool reference_is_corner(const OwnedImage& img, int x, int y, int t) {
  const int p = img.at(x, y);
  for (int start = 0; start < 16; ++start) {
    bool bright = true, dark = true;
    for (int j = 0; j < 9; ++j) {
      const auto& d = kCircle[std::size_t((start + j) % 16)];
      const int v = img.at(x + d[0], y + d[1]);
      bright = bright && v > p + t;
      dark = dark && v < p - t;
    }
    if (bright || dark) return true;
  }
  return false;
}

// Largest threshold at which the pixel is still a corner, by trying them in turn; -1 if none.
int reference_score(const OwnedImage& img, int x, int y) {
  int t = -1;
  while (t < 255 && reference_is_corner(img, x, y, t + 1)) ++t;
  return t;
}

using Corner = std::tuple<int, int, int>;  // y, x, score: sorts in raster order

std::vector<Corner> reference_detect(const OwnedImage& img, int t, int border, bool nonmax) {
  const int w = img.width, h = img.height;
  std::vector<int> s(std::size_t(w * h), 0);
  for (int y = border; y < h - border; ++y)
    for (int x = border; x < w - border; ++x)
      if (reference_is_corner(img, x, y, t)) s[std::size_t(y * w + x)] = reference_score(img, x, y);
  std::vector<Corner> out;
  for (int y = border; y < h - border; ++y)
    for (int x = border; x < w - border; ++x) {
      const int c = s[std::size_t(y * w + x)];
      if (c == 0) continue;
      bool keep = true;
      if (nonmax)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            if (dx == 0 && dy == 0) continue;
            const int n = s[std::size_t((y + dy) * w + x + dx)];
            const bool earlier = dy < 0 || (dy == 0 && dx < 0);
            keep = keep && (earlier ? c > n : c >= n);
          }
      if (keep) out.emplace_back(y, x, c);
    }
  return out;
}

std::vector<Corner> detect(const OwnedImage& img, const FastConfig& cfg, std::size_t* found = nullptr) {
  OwnedImage score(img.width, img.height, 1, 5);
  std::fill(score.pixels.begin(), score.pixels.end(), 0x77);  // stale scratch must not leak through
  BoundedVector<Keypoint> kps(100000);
  const std::size_t n = detect_fast(img.cview(), cfg, score.view(), kps);
  if (found) *found = n;
  std::vector<Corner> out;
  for (const Keypoint& k : kps) out.emplace_back(int(k.y), int(k.x), int(k.score));
  return out;
}

TEST(Fast, MatchesBruteForceOnRandomAndTexturedImages) {
  const std::vector<OwnedImage> images = {test::random_image(100, 50, 1, 1, 9),
                                          test::textured_image(131, 70, 2, 5, 4),
                                          test::textured_image(96, 64, 3, 3, 0)};
  int total = 0;
  for (const OwnedImage& img : images)
    for (int border : {3, 7, 16})
      for (int t : {1, 10, 20, 40, 80})
        for (bool nonmax : {false, true}) {
          const std::vector<Corner> ref = reference_detect(img, t, border, nonmax);
          std::size_t found = 0;
          const std::vector<Corner> got = detect(img, {t, border, nonmax}, &found);
          ASSERT_EQ(got, ref) << img.width << "x" << img.height << " t " << t << " border " << border
                              << " nonmax " << nonmax;
          EXPECT_EQ(found, ref.size());
          total += int(ref.size());
        }
  EXPECT_GT(total, 1000);  // the comparison saw plenty of corners
}

TEST(Fast, PlateausOfEqualScoresKeepTheEarlierOfNeighbours) {
  // Three grey levels in blocks: many neighbouring corners with identical scores.
  OwnedImage img(80, 60);
  std::mt19937 rng(4);
  for (int by = 0; by < 60; by += 4)
    for (int bx = 0; bx < 80; bx += 4) {
      const std::uint8_t v = std::uint8_t(50 + 75 * (rng() % 3));
      for (int y = by; y < by + 4; ++y)
        for (int x = bx; x < bx + 4; ++x) img.at(x, y) = v;
    }
  for (int t : {10, 60}) {
    const std::vector<Corner> ref = reference_detect(img, t, 4, true);
    EXPECT_GT(ref.size(), 20u);
    EXPECT_EQ(detect(img, {t, 4, true}), ref);
  }
}

// Bright squares on a dark background, contrast 160: every threshold below 159 sees the same corners.
OwnedImage squares_image(std::vector<std::array<int, 2>>* square_corners, int contrast = 160) {
  OwnedImage img(160, 120);
  std::fill(img.pixels.begin(), img.pixels.end(), 40);
  for (int sy = 20; sy + 20 <= 100; sy += 40)
    for (int sx = 20; sx + 20 <= 140; sx += 40) {
      for (int y = sy; y < sy + 20; ++y)
        for (int x = sx; x < sx + 20; ++x) img.at(x, y) = std::uint8_t(40 + contrast);
      if (square_corners)
        for (auto c : {std::array<int, 2>{sx, sy}, {sx + 19, sy}, {sx, sy + 19}, {sx + 19, sy + 19}})
          square_corners->push_back(c);
    }
  return img;
}

TEST(Fast, SyntheticSquaresGiveTheSameCornersAtEveryThreshold) {
  std::vector<std::array<int, 2>> corners;
  const OwnedImage img = squares_image(&corners);
  for (bool nonmax : {false, true}) {
    const std::vector<Corner> at10 = detect(img, {10, 8, nonmax});
    for (int t : {30, 60, 100, 150}) EXPECT_EQ(detect(img, {t, 8, nonmax}), at10) << t;
    if (!nonmax) continue;
    // One keypoint per square corner, at most 2 px from it.
    ASSERT_EQ(at10.size(), corners.size());
    for (const auto& c : corners) {
      const int near = int(std::count_if(at10.begin(), at10.end(), [&](const Corner& k) {
        return std::abs(std::get<1>(k) - c[0]) <= 2 && std::abs(std::get<0>(k) - c[1]) <= 2;
      }));
      EXPECT_EQ(near, 1) << c[0] << "," << c[1];
    }
  }
  EXPECT_TRUE(detect(img, {160, 8, true}).empty());  // no pixel differs by more than 160
}

TEST(Fast, ScoreIsTheLargestPassingThresholdAndMonotone) {
  const OwnedImage img = test::textured_image(120, 90, 5, 4, 3);
  for (int y = 3; y < 87; y += 2)
    for (int x = 3; x < 117; x += 3) ASSERT_EQ(fast_corner_score(img.cview(), x, y), reference_score(img, x, y));
  // The corners at a higher threshold are exactly those of a lower one whose score reaches it.
  const std::vector<Corner> low = detect(img, {5, 3, false});
  for (int t : {10, 20, 35, 60}) {
    std::vector<Corner> expect;
    for (const Corner& c : low)
      if (std::get<2>(c) >= t) expect.push_back(c);
    EXPECT_EQ(detect(img, {t, 3, false}), expect) << t;
  }
  // Stronger contrast, stronger score: a sharp square corner scores contrast - 1.
  int previous = -1;
  for (int contrast : {25, 50, 100, 200}) {
    const OwnedImage sq = squares_image(nullptr, contrast);
    const int s = fast_corner_score(sq.cview(), 20, 20);
    EXPECT_EQ(s, contrast - 1);
    EXPECT_GT(s, previous);
    previous = s;
  }
}

TEST(Fast, FullOutputKeepsTheStrongest) {
  const OwnedImage img = test::textured_image(200, 150, 6, 5, 5);
  const FastConfig cfg{10, 16, true};
  const std::vector<Corner> all = detect(img, cfg);
  ASSERT_GT(all.size(), 200u);
  for (std::size_t cap : {std::size_t(0), std::size_t(1), std::size_t(50), all.size() - 1, all.size()}) {
    std::vector<Corner> expect = all;
    std::stable_sort(expect.begin(), expect.end(),
                     [](const Corner& a, const Corner& b) { return std::get<2>(a) > std::get<2>(b); });
    expect.resize(cap);  // stable: equal scores stay in raster order, earlier first
    std::sort(expect.begin(), expect.end());
    OwnedImage score(img.width, img.height);
    BoundedVector<Keypoint> kps(cap);
    const std::size_t found = detect_fast(img.cview(), cfg, score.view(), kps);
    EXPECT_EQ(found, all.size());
    std::vector<Corner> got;
    for (const Keypoint& k : kps) got.emplace_back(int(k.y), int(k.x), int(k.score));
    EXPECT_EQ(got, expect) << cap;
  }
}

// The adaptive threshold is reference_ratio x the score of the reference_rank-th strongest corner,
// clamped to [min_threshold, threshold], and the corners are then exactly those of that threshold:
// checked on a textured image and on the same image with its contrast quartered (as fog does).
TEST(Fast, AdaptiveThresholdFollowsTheImagesContrast) {
  const OwnedImage img = test::textured_image(200, 150, 6, 5, 5);
  OwnedImage low = img;
  for (auto& v : low.pixels) v = std::uint8_t(128 + (int(v) - 128) / 4);
  const int rank = 50, t_min = 5;
  const float ratio = 0.25f;
  const auto expected_threshold = [&](const OwnedImage& im) {
    std::vector<Corner> all = detect(im, {t_min, 16, true});
    std::sort(all.begin(), all.end(), [](const Corner& x, const Corner& y) { return std::get<2>(x) > std::get<2>(y); });
    const int ref = all.size() >= std::size_t(rank) ? std::get<2>(all[std::size_t(rank - 1)]) : 0;
    return std::clamp(int(std::lround(ratio * float(ref))), t_min, 20);
  };
  const FastConfig adaptive{20, 16, true, true, t_min, rank, ratio};
  const int t_full = expected_threshold(img), t_low = expected_threshold(low);
  EXPECT_EQ(t_full, 20) << "the full-contrast image keeps the fixed threshold";
  EXPECT_LT(t_low, 10) << "quartered contrast lowers it";
  EXPECT_EQ(detect(img, adaptive), detect(img, {t_full, 16, true}));
  EXPECT_EQ(detect(low, adaptive), detect(low, {t_low, 16, true}));
  std::size_t fixed_low = 0, adaptive_low = 0, full = 0;
  detect(low, {20, 16, true}, &fixed_low);
  detect(low, adaptive, &adaptive_low);
  detect(img, {20, 16, true}, &full);
  EXPECT_LT(fixed_low, full / 4) << "a fixed threshold starves at quartered contrast";
  EXPECT_GT(adaptive_low, full / 2) << "the adaptive one keeps most of the corners";
  // Fewer corners than the rank: the floor.
  EXPECT_EQ(detect(low, {20, 16, true, true, 7, 1 << 20, ratio}), detect(low, {7, 16, true}));
}

TEST(Fast, RejectsMismatchedScratchAndTinyImages) {
  const OwnedImage img = test::random_image(64, 48, 7);
  OwnedImage wrong(63, 48);
  FixedVector<Keypoint, 16> kps;
  kps.push_back({});
  EXPECT_EQ(detect_fast(img.cview(), {}, wrong.view(), kps), 0u);
  EXPECT_TRUE(kps.empty());
  const OwnedImage tiny = test::random_image(20, 20, 8);
  OwnedImage score(20, 20);
  EXPECT_EQ(detect_fast(tiny.cview(), {20, 10, true}, score.view(), kps), 0u);  // no interior left
}

}  // namespace
}  // namespace dub4
