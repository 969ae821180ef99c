// BRIEF-256: pattern determinism, shift and brightness behaviour, distinctiveness, Hamming distance.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "core/common/fixed_vector.h"
#include "core/features/brief.h"
#include "core/image/blur.h"
#include "feature_test_images.h"

namespace dub4 {
namespace {

using test::OwnedImage;

OwnedImage smoothed(const OwnedImage& img) {
  OwnedImage out(img.width, img.height);
  std::vector<std::uint16_t> scratch(blur_scratch_size(img.width));
  EXPECT_TRUE(blur(img.cview(), out.view(), {BlurKernel::binomial, 2}, scratch));
  return out;
}

Descriptor256 describe(const OwnedImage& img, float x, float y, const BriefPattern& pattern) {
  Descriptor256 d;
  EXPECT_TRUE(compute_brief(img.cview(), {x, y, 0}, pattern, d)) << x << "," << y;
  return d;
}

TEST(Brief, PatternIsDeterministicGaussianAndInsideThePatch) {
  const BriefPattern a = make_brief_pattern(), b = make_brief_pattern();
  EXPECT_EQ(a.tests, b.tests);
  EXPECT_NE(make_brief_pattern(1).tests, a.tests);
  double sum = 0, sum_sq = 0;
  for (const auto& t : a.tests) {
    for (std::int8_t v : t) {
      EXPECT_LE(std::abs(v), kBriefPatchRadius);
      sum += v;
      sum_sq += double(v) * v;
    }
    EXPECT_FALSE(t[0] == t[2] && t[1] == t[3]);
  }
  const double n = 4.0 * kBriefBits, mean = sum / n, sigma = std::sqrt(sum_sq / n - mean * mean);
  EXPECT_LT(std::abs(mean), 0.8);
  EXPECT_NEAR(sigma, kBriefPatchSize / 5.0, 0.6);  // clamping at 2.4 sigma trims it a little
  // Pinned: the pattern is part of every stored map, so it must never change by accident.
  std::uint64_t h = 1469598103934665603ull;  // FNV-1a over the offsets
  for (const auto& t : a.tests)
    for (std::int8_t v : t) h = (h ^ std::uint8_t(v)) * 1099511628211ull;
  EXPECT_EQ(h, 12712446994824396380ull) << "pattern hash";
}

TEST(Brief, BitsFollowTheDefinition) {
  // Unsmoothed noise: equal intensities are frequent, and an equal pair must give 0.
  const OwnedImage img = test::random_image(90, 70, 7, 1, 3);
  const BriefPattern pattern = make_brief_pattern();
  for (int y = 15; y < 55; y += 3)
    for (int x = 15; x < 75; x += 3) {
      const Descriptor256 d = describe(img, float(x), float(y), pattern);
      for (int i = 0; i < kBriefBits; ++i) {
        const auto& t = pattern.tests[std::size_t(i)];
        const bool expect = img.at(x + t[0], y + t[1]) < img.at(x + t[2], y + t[3]);
        ASSERT_EQ(bool((d.bits[std::size_t(i / 64)] >> (i % 64)) & 1), expect) << "bit " << i;
      }
    }
  OwnedImage flat(40, 40);
  std::fill(flat.pixels.begin(), flat.pixels.end(), 99);
  EXPECT_EQ(describe(flat, 20, 20, pattern).bits, Descriptor256{}.bits);
}

TEST(Brief, IntegerShiftOfImageAndKeypointGivesTheSameDescriptor) {
  const OwnedImage base = smoothed(test::textured_image(140, 110, 1, 4, 8));
  const BriefPattern pattern = make_brief_pattern();
  for (auto [dx, dy] : {std::pair{3, 0}, {0, 5}, {-7, 4}, {11, -9}}) {
    OwnedImage shifted(140, 110);
    for (int y = 0; y < 110; ++y)
      for (int x = 0; x < 140; ++x)
        shifted.at(x, y) = base.at(std::clamp(x - dx, 0, 139), std::clamp(y - dy, 0, 109));
    for (int y = 30; y <= 80; y += 10)
      for (int x = 30; x <= 110; x += 10) {
        const Descriptor256 a = describe(base, float(x), float(y), pattern);
        const Descriptor256 b = describe(shifted, float(x + dx), float(y + dy), pattern);
        ASSERT_EQ(a.bits, b.bits) << dx << "," << dy << " at " << x << "," << y;
      }
  }
}

TEST(Brief, BrightnessOffsetChangesFewBits) {
  const OwnedImage base = smoothed(test::textured_image(160, 120, 2, 4, 8));
  OwnedImage brighter = base;
  for (auto& p : brighter.pixels) p = std::uint8_t(std::min(255, p + 20));  // saturates: a few ties
  const BriefPattern pattern = make_brief_pattern();
  int worst = 0, total = 0, n = 0;
  for (int y = 20; y < 100; y += 8)
    for (int x = 20; x < 140; x += 8) {
      const int d = hamming(describe(base, float(x), float(y), pattern),
                            describe(brighter, float(x), float(y), pattern));
      worst = std::max(worst, d);
      total += d;
      ++n;
    }
  EXPECT_LE(double(total) / n, 4.0);
  EXPECT_LE(worst, 24);
}

TEST(Brief, DifferentPatchesAreAboutHalfTheBitsApart) {
  const OwnedImage img = smoothed(test::random_image(400, 300, 3));
  const BriefPattern pattern = make_brief_pattern();
  std::mt19937 rng(4);
  double total = 0;
  int n = 0, closest = 256;
  for (int i = 0; i < 500; ++i) {
    const int x0 = 16 + int(rng() % 368), y0 = 16 + int(rng() % 268);
    const int x1 = 16 + int(rng() % 368), y1 = 16 + int(rng() % 268);
    if (std::abs(x0 - x1) < 32 && std::abs(y0 - y1) < 32) continue;  // disjoint patches only
    const int d = hamming(describe(img, float(x0), float(y0), pattern), describe(img, float(x1), float(y1), pattern));
    total += d;
    closest = std::min(closest, d);
    ++n;
  }
  EXPECT_NEAR(total / n, 128.0, 6.0);
  EXPECT_GT(closest, 80);
}

TEST(Brief, HammingEqualsBitwiseCount) {
  std::mt19937_64 rng(5);
  for (int i = 0; i < 1000; ++i) {
    Descriptor256 a, b;
    for (auto& w : a.bits) w = rng();
    for (auto& w : b.bits) w = i % 3 == 0 ? rng() & rng() & rng() : rng();
    int ref = 0;
    for (int bit = 0; bit < 256; ++bit) ref += ((a.bits[bit / 64] >> (bit % 64)) & 1) != ((b.bits[bit / 64] >> (bit % 64)) & 1);
    ASSERT_EQ(hamming(a, b), ref);
  }
  Descriptor256 zero, ones;
  ones.bits.fill(~0ull);
  EXPECT_EQ(hamming(zero, ones), 256);
  EXPECT_EQ(hamming(ones, ones), 0);
}

TEST(Brief, BorderKeypointsAreInvalidInBothForms) {
  const OwnedImage img = smoothed(test::random_image(64, 48, 6));
  const BriefPattern pattern = make_brief_pattern();
  Descriptor256 d;
  EXPECT_TRUE(compute_brief(img.cview(), {15, 15, 0}, pattern, d));
  EXPECT_TRUE(compute_brief(img.cview(), {48, 32, 0}, pattern, d));
  EXPECT_FALSE(compute_brief(img.cview(), {14, 20, 0}, pattern, d));
  EXPECT_FALSE(compute_brief(img.cview(), {49, 20, 0}, pattern, d));
  EXPECT_FALSE(compute_brief(img.cview(), {20, 33, 0}, pattern, d));

  FixedVector<Keypoint, 5> kps;
  for (Keypoint k : {Keypoint{15, 15, 0}, {14, 20, 0}, {30, 20, 0}, {20, 33, 0}, {48.4f, 32.2f, 0}}) kps.push_back(k);
  std::vector<Descriptor256> out(5);
  std::vector<std::uint8_t> valid(5, 7);
  EXPECT_EQ(compute_brief(img.cview(), kps, pattern, out, valid), 3u);
  EXPECT_EQ(valid, (std::vector<std::uint8_t>{1, 0, 1, 0, 1}));
  for (std::size_t i = 0; i < 5; ++i) {
    if (!valid[i]) continue;
    ASSERT_TRUE(compute_brief(img.cview(), kps[i], pattern, d));
    EXPECT_EQ(out[i].bits, d.bits);
  }
  std::vector<Descriptor256> short_out(4);
  EXPECT_EQ(compute_brief(img.cview(), kps, pattern, short_out, valid), 0u);
}

}  // namespace
}  // namespace dub4
