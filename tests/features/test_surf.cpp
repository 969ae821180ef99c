// SURF-style blobs (core/features/surf.h): Gaussian blobs found at their centre and scale, the
// descriptor's invariance to brightness offset and gain and its discrimination, the SIMD distance
// against a scalar reference, determinism, low contrast, and no allocation per extract().
// Own test binary: it replaces operator new / malloc through tests/vo/alloc_counter.h.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <random>
#include <vector>

#include "core/features/surf.h"
#include "core/image/integral_image.h"
#include "feature_test_images.h"
#include "tests/vo/alloc_counter.h"

namespace dub4 {
namespace {

using test::OwnedImage;
constexpr int kW = 640, kH = 480;
// Where det of the box filters peaks on a Gaussian blob of sigma 1, in Bay's units s = 1.2 L / 9
// (continuous box sums: 0.78 at sigma 2.5 falling to 0.68 for large blobs; see surf.h).
constexpr double kScalePerBlobSigma = 0.74;

struct Blob {
  double x, y, sigma, amplitude;  // amplitude > 0: bright blob
};

OwnedImage render_blobs(const std::vector<Blob>& blobs, int background = 128) {
  OwnedImage img(kW, kH);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      double v = background;
      for (const Blob& b : blobs) {
        const double dx = x - b.x, dy = y - b.y;
        v += b.amplitude * std::exp(-(dx * dx + dy * dy) / (2 * b.sigma * b.sigma));
      }
      img.at(x, y) = std::uint8_t(std::clamp(std::lround(v), 0L, 255L));
    }
  return img;
}

// A scene with structure at many scales: random discs, rectangles and smooth blobs over a gradient,
// plus sensor-like noise.
OwnedImage scene(unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<double> v(std::size_t(kW) * kH);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) v[std::size_t(y) * kW + x] = 90 + 60.0 * x / kW + 30.0 * y / kH;
  auto uni = [&rng](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  for (int n = 0; n < 500; ++n) {
    const double cx = uni(0, kW), cy = uni(0, kH), r = std::exp(uni(std::log(2.0), std::log(30.0)));
    const double value = uni(0, 255);
    const int kind = int(rng() % 3);
    const int x0 = std::max(0, int(cx - 3 * r)), x1 = std::min(kW - 1, int(cx + 3 * r));
    const int y0 = std::max(0, int(cy - 3 * r)), y1 = std::min(kH - 1, int(cy + 3 * r));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        double& p = v[std::size_t(y) * kW + x];
        const double dx = x - cx, dy = y - cy;
        if (kind == 0 && dx * dx + dy * dy <= r * r) p = value;
        if (kind == 1 && std::fabs(dx) <= r && std::fabs(dy) <= 0.6 * r) p = value;
        if (kind == 2) p += (value - 128) * std::exp(-(dx * dx + dy * dy) / (2 * r * r));
      }
  }
  OwnedImage img(kW, kH);
  std::normal_distribution<double> noise(0, 2.0);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x)
      img.at(x, y) = std::uint8_t(std::clamp(std::lround(v[std::size_t(y) * kW + x] + noise(rng)), 0L, 255L));
  return img;
}

OwnedImage affine_intensity(const OwnedImage& in, double gain, double offset, double pivot = 0) {
  OwnedImage out(in.width, in.height);
  for (int y = 0; y < in.height; ++y)
    for (int x = 0; x < in.width; ++x)
      out.at(x, y) = std::uint8_t(std::clamp(std::lround(pivot + gain * (in.at(x, y) - pivot) + offset), 0L, 255L));
  return out;
}

struct Features {
  std::vector<SurfKeypoint> kps;
  std::vector<SurfDescriptor> desc;
};

Features extract(SurfExtractor& surf, const OwnedImage& img) {
  Features f;
  f.kps.resize(std::size_t(surf.config().max_keypoints));
  f.desc.resize(f.kps.size());
  const int n = surf.extract(img.cview(), f.kps.data(), f.desc.data(), int(f.kps.size()));
  EXPECT_GE(n, 0);
  f.kps.resize(std::size_t(std::max(n, 0)));
  f.desc.resize(f.kps.size());
  return f;
}

bool same_keypoint(const SurfKeypoint& a, const SurfKeypoint& b) {  // bit for bit, padding aside
  return std::memcmp(&a.x, &b.x, sizeof a.x) == 0 && std::memcmp(&a.y, &b.y, sizeof a.y) == 0 &&
         std::memcmp(&a.scale, &b.scale, sizeof a.scale) == 0 &&
         std::memcmp(&a.response, &b.response, sizeof a.response) == 0 && a.laplacian == b.laplacian;
}

bool same_features(const Features& a, const Features& b) {
  if (a.kps.size() != b.kps.size()) return false;
  for (std::size_t i = 0; i < a.kps.size(); ++i)
    if (!same_keypoint(a.kps[i], b.kps[i]) || a.desc[i].v != b.desc[i].v) return false;
  return true;
}

double unit_distance(const SurfDescriptor& a, const SurfDescriptor& b) { return std::sqrt(surf_distance2(a, b)) / 127.0; }

int scalar_distance2(const SurfDescriptor& a, const SurfDescriptor& b) {
  int s = 0;
  for (int i = 0; i < 64; ++i) {
    const int d = int(a.v[std::size_t(i)]) - int(b.v[std::size_t(i)]);
    s += d * d;
  }
  return s;
}

TEST(IntegralImage, DeinterleavedEqualsTheTableByColumnParity) {
  for (int w : {1, 2, 7, 64, 65}) {
    const OwnedImage src = test::random_image(w, 9, unsigned(w), 1, 3);
    std::vector<std::uint32_t> full(std::size_t(w + 1) * 10), even(std::size_t(w / 2 + 1) * 10, 7u),
        odd(std::size_t((w + 1) / 2 + 1) * 10, 7u);
    ASSERT_TRUE(integral_image(src.cview(), make_view(full.data(), w + 1, 10)));
    const ImageU32 ev = make_view(even.data(), w / 2 + 1, 10);
    ImageU32 od = make_view(odd.data(), (w + 1) / 2, 10);
    od.stride = (w + 1) / 2 + 1;  // a padded stride
    ASSERT_TRUE(integral_image_deinterleaved(src.cview(), ev, od));
    for (int y = 0; y <= 9; ++y)
      for (int x = 0; x <= w; ++x)
        ASSERT_EQ(x % 2 ? od.at(x / 2, y) : ev.at(x / 2, y), full[std::size_t(y * (w + 1) + x)]) << w << " " << x << "," << y;
    if (w % 2 == 0) {
      EXPECT_FALSE(integral_image_deinterleaved(src.cview(), od, ev)) << w;  // swapped widths
    }
  }
}

TEST(Surf, ConfigErrorsNameTheField) {
  EXPECT_EQ(surf_config_error(SurfConfig{}), nullptr);
  SurfConfig c;
  c.octaves = 0;
  EXPECT_NE(std::strstr(surf_config_error(c), "octaves"), nullptr);
  c = {};
  c.init_sample = 3;
  EXPECT_NE(std::strstr(surf_config_error(c), "init_sample"), nullptr);
  c = {};
  c.max_keypoints = 0;
  EXPECT_NE(std::strstr(surf_config_error(c), "max_keypoints"), nullptr);
  c = {};
  c.min_response = -1;
  EXPECT_NE(std::strstr(surf_config_error(c), "min_response"), nullptr);
  SurfExtractor bad(kW, kH, c);
  EXPECT_NE(bad.error(), nullptr);
  OwnedImage img(kW, kH);
  SurfKeypoint kp[4];
  SurfDescriptor d[4];
  EXPECT_EQ(bad.extract(img.cview(), kp, d, 4), -1);
  SurfExtractor good(kW, kH, SurfConfig{});
  OwnedImage wrong(kW - 2, kH);
  EXPECT_EQ(good.extract(wrong.cview(), kp, d, 4), -1);
  EXPECT_EQ(good.extract(img.cview(), nullptr, d, 4), -1);
  EXPECT_EQ(good.extract(img.cview(), kp, d, 4), 0);  // flat image: nothing above the floor
}

TEST(Surf, GaussianBlobsAreFoundAtTheirCentreAndScale) {
  // Bright and dark blobs, off the sampling grid, sigmas over the three octaves.
  const std::vector<Blob> blobs = {{100.3, 110.6, 2.5, 90},  {250.7, 100.2, 3.5, -80}, {420.4, 120.9, 5.0, 70},
                                   {130.8, 330.1, 7.0, -60}, {330.2, 320.4, 9.0, 60},  {520.6, 300.7, 4.2, 80}};
  const OwnedImage img = render_blobs(blobs);
  SurfExtractor surf(kW, kH, SurfConfig{});
  const Features f = extract(surf, img);
  ASSERT_GE(f.kps.size(), blobs.size());
  for (const Blob& b : blobs) {
    // The strongest keypoint near the blob centre.
    const SurfKeypoint* best = nullptr;
    for (const SurfKeypoint& k : f.kps)
      if (std::hypot(k.x - b.x, k.y - b.y) < 2 * b.sigma && (best == nullptr || k.response > best->response)) best = &k;
    ASSERT_NE(best, nullptr) << "blob at " << b.x << "," << b.y;
    EXPECT_LT(std::hypot(best->x - b.x, best->y - b.y), 0.5 + 0.1 * b.sigma) << "blob sigma " << b.sigma;
    // Scale covariance: s is proportional to the blob's sigma, s = 0.74 sigma within 12 %.
    EXPECT_NEAR(best->scale, kScalePerBlobSigma * b.sigma, 0.12 * kScalePerBlobSigma * b.sigma)
        << "blob at " << b.x << "," << b.y;
    EXPECT_EQ(best->laplacian, b.amplitude > 0 ? -1 : 1);
  }
}

TEST(Surf, DeterministicAcrossCallsAndInstances) {
  const OwnedImage img = scene(3), other = scene(4);
  SurfExtractor a(kW, kH, SurfConfig{}), b(kW, kH, SurfConfig{});
  const Features fa = extract(a, img);
  extract(a, other);  // state from another image must not leak into the next call
  const Features fa2 = extract(a, img), fb = extract(b, img);
  ASSERT_GT(fa.kps.size(), 100u);
  EXPECT_TRUE(same_features(fa, fa2));
  EXPECT_TRUE(same_features(fa, fb));
}

TEST(Surf, FillsTheCapacitySpreadOverTheGrid) {
  const OwnedImage img = scene(5);
  SurfConfig cfg;
  SurfExtractor surf(kW, kH, cfg);
  const Features f = extract(surf, img);
  EXPECT_EQ(int(f.kps.size()), cfg.max_keypoints);
  EXPECT_GT(surf.last_candidates(), cfg.max_keypoints);
  std::vector<int> per_cell(std::size_t(cfg.grid_cols * cfg.grid_rows), 0);
  for (const SurfKeypoint& k : f.kps) {
    EXPECT_GE(k.x, cfg.border - 0.5f);
    EXPECT_LE(k.x, kW - 1 - cfg.border + 0.5f);
    ++per_cell[std::size_t(int(k.y) * cfg.grid_rows / kH * cfg.grid_cols + int(k.x) * cfg.grid_cols / kW)];
  }
  // Every cell contributes, none beyond its cap (+1: a refined position may cross into a neighbour).
  for (int n : per_cell) {
    EXPECT_GT(n, 0);
    EXPECT_LE(n, cfg.per_cell + 1);
  }
  // A capacity of 60 takes rank 0 (every cell's best, the first 48 of the full output) and the 12
  // strongest of rank 1.
  const int cells = cfg.grid_cols * cfg.grid_rows;
  std::vector<SurfKeypoint> few(60);
  std::vector<SurfDescriptor> few_desc(60);
  ASSERT_EQ(surf.extract(img.cview(), few.data(), few_desc.data(), 60), 60);
  for (int i = 0; i < cells; ++i) EXPECT_TRUE(same_keypoint(few[std::size_t(i)], f.kps[std::size_t(i)])) << i;
  std::vector<SurfKeypoint> rank1(f.kps.begin() + cells, f.kps.begin() + 2 * cells);
  std::stable_sort(rank1.begin(), rank1.end(), [](const SurfKeypoint& a, const SurfKeypoint& b) { return a.response > b.response; });
  for (int i = cells; i < 60; ++i) EXPECT_EQ(few[std::size_t(i)].response, rank1[std::size_t(i - cells)].response) << i;
}

TEST(Surf, LowContrastStillYieldsKeypoints) {
  const OwnedImage full = scene(6);
  const OwnedImage low = affine_intensity(full, 0.2, 0, 128);  // contrast x 0.2 about mid-gray
  SurfExtractor surf(kW, kH, SurfConfig{});
  const Features ff = extract(surf, full), fl = extract(surf, low);
  ASSERT_GE(ff.kps.size(), 300u);
  EXPECT_GE(double(fl.kps.size()), 0.8 * double(ff.kps.size()));
  // What a fixed threshold would do: one that keeps 300 keypoints at full contrast keeps almost none
  // at low contrast (det scales with contrast squared).
  std::vector<float> full_responses;
  for (const SurfKeypoint& k : ff.kps) full_responses.push_back(k.response);
  std::sort(full_responses.begin(), full_responses.end(), std::greater<float>());
  const float fixed = full_responses[299];
  const auto above = std::count_if(fl.kps.begin(), fl.kps.end(), [fixed](const SurfKeypoint& k) { return k.response >= fixed; });
  EXPECT_LT(above, 30);
  // And mostly the same blobs.
  int same = 0;
  for (const SurfKeypoint& a : fl.kps)
    for (const SurfKeypoint& b : ff.kps)
      if (std::hypot(a.x - b.x, a.y - b.y) < 1.5 && std::fabs(a.scale / b.scale - 1) < 0.2) {
        ++same;
        break;
      }
  EXPECT_GT(same, int(0.6 * double(fl.kps.size())));
}

TEST(Surf, DescriptorIgnoresOffsetAndGainAndTellsPatchesApart) {
  const OwnedImage img = scene(7);
  const OwnedImage brighter = affine_intensity(img, 0.6, 50);  // 0..255 -> 50..203: no clipping
  SurfExtractor surf(kW, kH, SurfConfig{});
  const Features f = extract(surf, img);
  ASSERT_GE(f.kps.size(), 300u);
  extract(surf, brighter);
  std::vector<SurfDescriptor> again(f.kps.size());
  ASSERT_TRUE(surf.describe(f.kps.data(), int(f.kps.size()), again.data()));

  std::vector<double> same, other;
  int nearest_is_self = 0;
  for (std::size_t i = 0; i < f.kps.size(); ++i) {
    same.push_back(unit_distance(f.desc[i], again[i]));
    int best = -1, best_d = 1 << 30;
    for (std::size_t j = 0; j < f.kps.size(); ++j) {
      const int d = surf_distance2(again[i], f.desc[j]);
      if (d < best_d) best_d = d, best = int(j);
      if (j != i && std::hypot(f.kps[i].x - f.kps[j].x, f.kps[i].y - f.kps[j].y) > 40)
        other.push_back(unit_distance(f.desc[i], f.desc[j]));
    }
    nearest_is_self += best == int(i);
  }
  std::sort(same.begin(), same.end());
  std::sort(other.begin(), other.end());
  const double same_median = same[same.size() / 2], other_median = other[other.size() / 2];
  EXPECT_LT(same_median, 0.06);
  EXPECT_LT(same[same.size() * 95 / 100], 0.15);
  EXPECT_GT(other_median, 0.5);
  EXPECT_GT(other[other.size() / 100], 4 * same_median);  // 1st percentile of different patches
  EXPECT_GT(nearest_is_self, int(0.95 * double(f.kps.size())));
  // Unit length before quantisation: |v| * 127 within rounding.
  for (const SurfDescriptor& d : f.desc) {
    const double norm = std::sqrt(double(scalar_distance2(d, SurfDescriptor{})));
    EXPECT_NEAR(norm, 127.0, 4.0);
  }
}

TEST(Surf, SimdDistanceEqualsScalarReference) {
  std::mt19937 rng(11);
  SurfDescriptor a, b;
  for (int n = 0; n < 20000; ++n) {
    for (int i = 0; i < 64; ++i) {
      const int mode = n % 4;  // random, extremes, near-equal, equal
      const int r = int(rng() % 256) - 128;
      a.v[std::size_t(i)] = std::int8_t(mode == 1 ? (rng() % 2 ? 127 : -128) : r);
      b.v[std::size_t(i)] = std::int8_t(mode == 1   ? (rng() % 2 ? 127 : -128)
                                        : mode == 2 ? std::clamp(r + int(rng() % 5) - 2, -128, 127)
                                        : mode == 3 ? r
                                                    : int(rng() % 256) - 128);
    }
    ASSERT_EQ(surf_distance2(a, b), scalar_distance2(a, b)) << n;
  }
  a.v.fill(-128);
  b.v.fill(127);
  EXPECT_EQ(surf_distance2(a, b), 64 * 255 * 255);
}

TEST(Surf, ExtractAllocatesNothing) {
  const OwnedImage img1 = scene(8), img2 = scene(9), blobs = render_blobs({{320, 240, 6, 80}});
  for (int init_sample : {1, 2}) {
    SurfConfig cfg;
    cfg.init_sample = init_sample;
    SurfExtractor surf(kW, kH, cfg);
    std::vector<SurfKeypoint> kps(std::size_t(cfg.max_keypoints));
    std::vector<SurfDescriptor> desc(kps.size());
    int total = 0;
    long allocations = 0;
    {
      test::AllocationScope scope;
      for (int round = 0; round < 2; ++round)
        for (const OwnedImage* img : {&img1, &img2, &blobs})
          total += surf.extract(img->cview(), kps.data(), desc.data(), int(kps.size()));
      total += surf.describe(kps.data(), 10, desc.data()) ? 1 : 0;
      allocations = scope.count();
    }
    EXPECT_EQ(allocations, 0) << "init_sample " << init_sample;
    EXPECT_GT(total, 4 * 300) << "init_sample " << init_sample;
  }
}

}  // namespace
}  // namespace dub4
