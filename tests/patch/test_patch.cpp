// ACF channels, the linear SVM and the int8 patch detectors (core/patch, thesis §6.2.3).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>
#include <vector>

#include "core/patch/acf.h"
#include "core/patch/linear_svm.h"
#include "core/patch/patch_detector.h"
#include "tests/vo/alloc_counter.h"

namespace dub4 {
namespace {

constexpr double kPi = 3.14159265358979323846;

// ---------------------------------------------------------------------------------------------
// A slow reference of the ACF channels, in double, straight from the definitions in acf.h / acf.cpp:
// sRGB -> linear -> XYZ (sRGB matrix, its own white) -> L*u*v*, bytes over L* 0..100, u* -84..176,
// v* -135..108; gradient of L* / 100 by central differences (one-sided at the borders); S the mean
// of M over the (clipped) (2r+1)^2 box; N = gain * 255 * M / (S + eps); orientation bins centred on
// k * 30 degrees, exact ties at 45 / 135 degrees going to bins 2 / 4 (away from the x axis, as acf.cpp
// counts them); 4x4 cell means rounded and clamped. `ambiguous` marks the cells with a pixel within
// 1e-5 rad of a bin boundary (not an exact tie), where float and double may bin differently.
struct RefImage {
  int w, h, channels;
  std::vector<std::uint8_t> px;  // interleaved, R G B order (or gray)
};

double srgb_lin(int v) {
  const double c = v / 255.0;
  return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
}
double lstar(double y) { return y > 216.0 / 24389.0 ? 116.0 * std::cbrt(y) - 16.0 : 24389.0 / 27.0 * y; }

std::uint8_t ref_byte(double v) { return std::uint8_t(std::lround(std::clamp(v, 0.0, 255.0))); }

std::vector<std::uint8_t> reference_acf(const RefImage& im, const AcfConfig& cfg,
                                        std::vector<bool>* ambiguous = nullptr) {
  const double M[3][3] = {{0.4124564, 0.3575761, 0.1804375},
                          {0.2126729, 0.7151522, 0.0721750},
                          {0.0193339, 0.1191920, 0.9503041}};
  const double xn = M[0][0] + M[0][1] + M[0][2], yn = M[1][0] + M[1][1] + M[1][2], zn = M[2][0] + M[2][1] + M[2][2];
  const double un = 4 * xn / (xn + 15 * yn + 3 * zn), vn = 9 * yn / (xn + 15 * yn + 3 * zn);
  const int w = im.w, h = im.h, cw = w / 4, ch = h / 4;
  std::vector<double> L(std::size_t(w) * h), U(L.size()), V(L.size());
  for (int i = 0; i < w * h; ++i) {
    if (im.channels == 1) {
      L[i] = lstar(srgb_lin(im.px[i]));
      U[i] = 84.0 * 255 / 260;
      V[i] = 135.0 * 255 / 243;
      L[i] *= 2.55;
      continue;
    }
    const double r = srgb_lin(im.px[3 * i]), g = srgb_lin(im.px[3 * i + 1]), b = srgb_lin(im.px[3 * i + 2]);
    const double X = M[0][0] * r + M[0][1] * g + M[0][2] * b, Y = M[1][0] * r + M[1][1] * g + M[1][2] * b,
                 Z = M[2][0] * r + M[2][1] * g + M[2][2] * b;
    const double d = X + 15 * Y + 3 * Z, l = lstar(Y);
    const double u = d > 0 ? 13 * l * (4 * X / d - un) : 0.0, v = d > 0 ? 13 * l * (9 * Y / d - vn) : 0.0;
    L[i] = l * 2.55;
    U[i] = (u + 84) * 255 / 260;
    V[i] = (v + 135) * 255 / 243;
  }
  auto Lu = [&](int x, int y) { return L[std::size_t(y) * w + x] / 255.0; };  // L* / 100
  std::vector<double> gx(L.size()), gy(L.size()), mag(L.size());
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double dx = x == 0 ? Lu(1, y) - Lu(0, y)
                        : x == w - 1 ? Lu(w - 1, y) - Lu(w - 2, y)
                                     : 0.5 * (Lu(x + 1, y) - Lu(x - 1, y));
      const double dy = y == 0 ? Lu(x, 1) - Lu(x, 0)
                        : y == h - 1 ? Lu(x, h - 1) - Lu(x, h - 2)
                                     : 0.5 * (Lu(x, y + 1) - Lu(x, y - 1));
      const std::size_t i = std::size_t(y) * w + x;
      gx[i] = dx, gy[i] = dy, mag[i] = std::hypot(dx, dy);
    }
  const int r = cfg.smooth_radius;
  std::vector<std::uint8_t> out(std::size_t(cw) * ch * kAcfChannels);
  if (ambiguous) ambiguous->assign(std::size_t(cw) * ch, false);
  for (int cy = 0; cy < ch; ++cy)
    for (int cx = 0; cx < cw; ++cx) {
      double sum[kAcfChannels] = {};
      for (int y = 4 * cy; y < 4 * cy + 4; ++y)
        for (int x = 4 * cx; x < 4 * cx + 4; ++x) {
          const std::size_t i = std::size_t(y) * w + x;
          double s = 0;
          int count = 0;
          for (int yy = std::max(0, y - r); yy <= std::min(h - 1, y + r); ++yy)
            for (int xx = std::max(0, x - r); xx <= std::min(w - 1, x + r); ++xx, ++count)
              s += mag[std::size_t(yy) * w + xx];
          const double n = cfg.magnitude_gain * 255.0 * mag[i] / (s / count + cfg.norm_eps);
          double theta = std::atan2(gy[i], gx[i]);
          if (theta < 0) theta += kPi;
          if (theta >= kPi) theta -= kPi;
          int bin = int(std::floor(theta / (kPi / 6) + 0.5)) % 6;
          if (gx[i] != 0 && std::fabs(gx[i]) == std::fabs(gy[i])) {
            bin = gx[i] * gy[i] > 0 ? 2 : 4;
          } else if (mag[i] > 0 && ambiguous) {
            const double t = theta / (kPi / 6) + 0.5, frac = t - std::floor(t);
            if (std::min(frac, 1 - frac) * (kPi / 6) < 1e-5) (*ambiguous)[std::size_t(cy) * cw + cx] = true;
          }
          sum[0] += L[i], sum[1] += U[i], sum[2] += V[i], sum[3] += n, sum[4 + bin] += n;
        }
      for (int k = 0; k < kAcfChannels; ++k)
        out[(std::size_t(cy) * cw + cx) * kAcfChannels + k] = ref_byte(sum[k] / 16.0);
    }
  return out;
}

// A smooth colour pattern with noise and a few hard edges, R G B order.
RefImage test_image(int w, int h, std::uint32_t seed) {
  RefImage im{w, h, 3, std::vector<std::uint8_t>(std::size_t(w) * h * 3)};
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> noise(-12, 12);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const bool box = x > w / 3 && x < 2 * w / 3 && y > h / 4 && y < h / 2;
      const int base[3] = {int(128 + 90 * std::sin(x * 0.11)), int(128 + 90 * std::cos(y * 0.07 + x * 0.03)),
                           box ? 230 : int(60 + 0.5 * x)};
      for (int c = 0; c < 3; ++c)
        im.px[(std::size_t(y) * w + x) * 3 + c] = std::uint8_t(std::clamp(base[c] + noise(rng), 0, 255));
    }
  return im;
}

ConstImageU8 view_of(const RefImage& im) { return make_view<const std::uint8_t>(im.px.data(), im.w, im.h, im.channels); }

std::vector<std::uint8_t> run_acf(const RefImage& im, bool rgb_order = true, const AcfConfig& cfg = {}) {
  AcfExtractor acf(im.w, im.h, cfg);
  std::vector<std::uint8_t> out(AcfExtractor::output_bytes(im.w, im.h));
  const AcfView v = acf.compute(view_of(im), rgb_order, out.data());
  EXPECT_FALSE(v.empty());
  EXPECT_EQ(v.cells_w, im.w / 4);
  EXPECT_EQ(v.cells_h, im.h / 4);
  return out;
}

// Channels [k0, k1) of every cell within one byte; cells marked in `skip_bins` skip channels 4..9.
void expect_within_one(const std::vector<std::uint8_t>& got, const std::vector<std::uint8_t>& want,
                       const std::vector<bool>& skip_bins = {}, int k0 = 0, int k1 = kAcfChannels) {
  ASSERT_EQ(got.size(), want.size());
  int worst = 0, off = 0;
  for (std::size_t i = 0; i < got.size(); ++i) {
    const int k = int(i % kAcfChannels);
    if (k < k0 || k >= k1) continue;
    if (k >= 4 && !skip_bins.empty() && skip_bins[i / kAcfChannels]) continue;
    const int d = std::abs(int(got[i]) - int(want[i]));
    worst = std::max(worst, d);
    off += d != 0;
    if (d > 1) ADD_FAILURE() << "byte " << i << " (cell " << i / kAcfChannels << ", channel " << i % kAcfChannels
                             << "): " << int(got[i]) << " vs reference " << int(want[i]);
    if (d > 1 && off > 20) return;
  }
  EXPECT_LE(worst, 1);
}

TEST(Acf, MatchesScalarReference) {
  // Width and height not multiples of 4: the remainder pixels still feed the gradients and S.
  const RefImage im = test_image(83, 61, 7);
  std::vector<bool> amb;
  AcfConfig cfg;
  cfg.magnitude_gain = 0.25f;  // keeps most gradient cells off the clamp, so the test sees them
  auto ref = reference_acf(im, cfg, &amb);
  expect_within_one(run_acf(im, true, cfg), ref, amb);
  EXPECT_LE(std::count(amb.begin(), amb.end(), true), 2);
  cfg = AcfConfig{};
  ref = reference_acf(im, cfg, &amb);
  expect_within_one(run_acf(im, true, cfg), ref, amb);
  cfg.smooth_radius = 2;
  cfg.norm_eps = 0.02f;
  cfg.magnitude_gain = 0.1f;
  ref = reference_acf(im, cfg, &amb);
  expect_within_one(run_acf(im, true, cfg), ref, amb);
}

TEST(Acf, LargeImageMatchesReference) {
  const RefImage im = test_image(160, 120, 11);
  AcfConfig cfg;
  cfg.magnitude_gain = 0.3f;
  std::vector<bool> amb;
  const auto ref = reference_acf(im, cfg, &amb);
  expect_within_one(run_acf(im, true, cfg), ref, amb);
  EXPECT_LE(std::count(amb.begin(), amb.end(), true), 4);
}

TEST(Acf, UniformImageHasNoGradientAndKnownColour) {
  RefImage im{40, 32, 3, std::vector<std::uint8_t>(40 * 32 * 3)};
  for (int i = 0; i < 40 * 32; ++i) im.px[3 * i] = 200, im.px[3 * i + 1] = 100, im.px[3 * i + 2] = 50;
  const auto out = run_acf(im);
  const auto ref = reference_acf(im, {});
  for (std::size_t c = 0; c < out.size() / kAcfChannels; ++c) {
    for (int k = 3; k < kAcfChannels; ++k) EXPECT_EQ(out[c * kAcfChannels + k], 0) << "cell " << c << " channel " << k;
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(out[c * kAcfChannels + k], out[k]);
      EXPECT_NEAR(out[c * kAcfChannels + k], ref[k], 1);
    }
  }
  // Hand values: sRGB (200, 100, 50) is L* 53.63, u* 80.09, v* 39.89 (CIE formulas, D65).
  EXPECT_NEAR(out[0], 53.63 * 2.55, 1.0);
  EXPECT_NEAR(out[1], (80.09 + 84) * 255 / 260, 1.0);
  EXPECT_NEAR(out[2], (39.89 + 135) * 255 / 243, 1.0);
  // Gray: u* = v* = 0 maps to the neutral bytes; white is L 255, black L 0.
  for (int v : {0, 255}) {
    std::fill(im.px.begin(), im.px.end(), std::uint8_t(v));
    const auto g = run_acf(im);
    EXPECT_EQ(g[0], v == 0 ? 0 : 255);
    EXPECT_NEAR(g[1], 84.0 * 255 / 260, 0.51);
    EXPECT_NEAR(g[2], 135.0 * 255 / 243, 0.51);
  }
}

// An edge along x = x_edge (vertical) or y = y_edge (horizontal) between two gray levels.
RefImage edge_image(int w, int h, bool vertical, int at) {
  RefImage im{w, h, 3, std::vector<std::uint8_t>(std::size_t(w) * h * 3)};
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const bool bright = vertical ? x >= at : y >= at;
      for (int c = 0; c < 3; ++c) im.px[(std::size_t(y) * w + x) * 3 + c] = bright ? 180 : 60;
    }
  return im;
}

TEST(Acf, EdgesPutEnergyInTheirOrientationBin) {
  AcfConfig cfg;
  cfg.magnitude_gain = 0.2f;
  for (bool vertical : {true, false}) {
    const int w = 48, h = 40, at = vertical ? 22 : 18;
    const auto out = run_acf(edge_image(w, h, vertical, at), true, cfg);
    const int cw = w / 4, ch = h / 4;
    // A vertical edge has a horizontal gradient: bin 0 (0 degrees), channel 4. A horizontal edge:
    // bin 3 (90 degrees), channel 7.
    const int want = vertical ? 4 : 7;
    int edge_cells = 0;
    for (int cy = 0; cy < ch; ++cy)
      for (int cx = 0; cx < cw; ++cx) {
        const std::uint8_t* c = &out[(std::size_t(cy) * cw + cx) * kAcfChannels];
        const int pos = vertical ? cx : cy;
        if (pos == at / 4) {  // the cell holding the edge pixels at - 1 and at
          EXPECT_GT(c[3], 20) << cx << "," << cy;
          EXPECT_EQ(c[want], c[3]) << cx << "," << cy;
          ++edge_cells;
        }
        for (int k = 4; k < kAcfChannels; ++k) {
          if (k != want) {
            EXPECT_EQ(c[k], 0) << "cell " << cx << "," << cy << " channel " << k;
          }
        }
        if (std::abs(pos - at / 4) > 1) {
          EXPECT_EQ(c[3], 0) << cx << "," << cy;
        }
        EXPECT_EQ(c[0], pos < at / 4 ? out[0] : pos > at / 4 ? out[(std::size_t(ch - 1) * cw + cw - 1) * kAcfChannels]
                                                              : c[0]);
      }
    EXPECT_EQ(edge_cells, vertical ? ch : cw);
  }
}

TEST(Acf, BgrMatchesRgb) {
  const RefImage rgb = test_image(64, 48, 3);
  RefImage bgr = rgb;
  for (std::size_t i = 0; i < bgr.px.size(); i += 3) std::swap(bgr.px[i], bgr.px[i + 2]);
  EXPECT_EQ(run_acf(rgb, true), run_acf(bgr, false));
  EXPECT_NE(run_acf(rgb, true), run_acf(bgr, true));  // the order matters
}

TEST(Acf, GrayInputMatchesEqualChannels) {
  const RefImage colour = test_image(64, 48, 5);
  RefImage gray{64, 48, 1, std::vector<std::uint8_t>(64 * 48)};
  RefImage gray3{64, 48, 3, std::vector<std::uint8_t>(64 * 48 * 3)};
  for (int i = 0; i < 64 * 48; ++i) {
    gray.px[i] = colour.px[3 * i + 1];
    for (int c = 0; c < 3; ++c) gray3.px[3 * i + c] = gray.px[i];
  }
  AcfConfig cfg;
  cfg.magnitude_gain = 0.25f;
  const auto g1 = run_acf(gray, true, cfg), g3 = run_acf(gray3, true, cfg);
  std::vector<bool> amb;
  const auto ref = reference_acf(gray, cfg, &amb);
  expect_within_one(g1, ref, amb);
  expect_within_one(g3, ref, amb);
  // Gray levels make exact 45-degree gradients common; the two paths' L differ in the last float
  // bits, so only channels 0..3 are compared between them.
  expect_within_one(g1, g3, {}, 0, 4);
  for (std::size_t c = 0; c < g1.size() / kAcfChannels; ++c) {
    EXPECT_EQ(g1[c * kAcfChannels + 1], 82);   // round(84 * 255 / 260)
    EXPECT_EQ(g1[c * kAcfChannels + 2], 142);  // round(135 * 255 / 243)
  }
}

TEST(Acf, StrideAndBadInput) {
  const RefImage im = test_image(40, 36, 9);
  // The same pixels in a wider buffer.
  std::vector<std::uint8_t> wide(std::size_t(36) * 50 * 3, 77);
  for (int y = 0; y < 36; ++y) std::memcpy(&wide[std::size_t(y) * 50 * 3], &im.px[std::size_t(y) * 40 * 3], 40 * 3);
  ConstImageU8 strided{wide.data(), 40, 36, 3, 50 * 3};
  AcfExtractor acf(40, 36);
  std::vector<std::uint8_t> out(AcfExtractor::output_bytes(40, 36), 0xAB);
  ASSERT_FALSE(acf.compute(strided, true, out.data()).empty());
  EXPECT_EQ(out, run_acf(im));

  std::vector<std::uint8_t> untouched(out.size(), 0xCD);
  const RefImage small = test_image(36, 36, 1);
  EXPECT_TRUE(acf.compute(view_of(small), true, untouched.data()).empty());  // wrong size
  RefImage two{40, 36, 2, std::vector<std::uint8_t>(40 * 36 * 2)};
  EXPECT_TRUE(acf.compute(view_of(two), true, untouched.data()).empty());  // 2 channels
  EXPECT_TRUE(acf.compute(view_of(im), true, nullptr).empty());
  EXPECT_TRUE(std::all_of(untouched.begin(), untouched.end(), [](std::uint8_t b) { return b == 0xCD; }));
  AcfExtractor tiny(3, 3);
  EXPECT_EQ(tiny.cells_w(), 0);
  const RefImage t3{3, 3, 3, std::vector<std::uint8_t>(27)};
  EXPECT_TRUE(tiny.compute(view_of(t3), true, untouched.data()).empty());
  EXPECT_EQ(AcfExtractor::buffer_bytes(3, 3), 0u);
  EXPECT_GT(AcfExtractor::buffer_bytes(640, 480), AcfExtractor::buffer_bytes(320, 240));
}

TEST(Acf, ComputeAllocatesNothing) {
  const RefImage im = test_image(128, 96, 2);
  RefImage gray{128, 96, 1, std::vector<std::uint8_t>(128 * 96, 90)};
  AcfExtractor acf(128, 96);
  std::vector<std::uint8_t> out(AcfExtractor::output_bytes(128, 96));
  long n = 0;
  {
    test::AllocationScope scope;
    acf.compute(view_of(im), true, out.data());
    acf.compute(view_of(im), false, out.data());
    acf.compute(view_of(gray), true, out.data());
    n = scope.count();
  }
  EXPECT_EQ(n, 0);
}

// ---------------------------------------------------------------------------------------------
// Linear SVM.

struct Dataset {
  int dim;
  std::vector<float> x;
  std::vector<std::int8_t> y;
  int n() const { return int(y.size()); }
};

// Two Gaussian clouds around +-mu (per dimension), n_pos and n_neg points.
Dataset clouds(int dim, int n_pos, int n_neg, float mu, float sigma, std::uint32_t seed) {
  Dataset d{dim, {}, {}};
  std::mt19937 rng(seed);
  std::normal_distribution<float> g(0.0f, sigma);
  for (int i = 0; i < n_pos + n_neg; ++i) {
    const bool pos = i < n_pos;
    for (int j = 0; j < dim; ++j) d.x.push_back((pos ? mu : -mu) * (j % 2 ? 0.5f : 1.0f) + 0.3f + g(rng));
    d.y.push_back(pos ? 1 : -1);
  }
  return d;
}

TEST(LinearSvm, SeparatesSeparableSet) {
  const Dataset d = clouds(12, 40, 120, 1.0f, 0.25f, 1);
  SvmConfig cfg;
  cfg.C = 1.0;
  const LinearSvm svm = train_linear_svm(d.x.data(), d.y.data(), d.n(), d.dim, cfg);
  ASSERT_EQ(int(svm.w.size()), d.dim);
  EXPECT_GE(svm.epochs, 1);
  for (int i = 0; i < d.n(); ++i) {
    const float s = svm.score(&d.x[std::size_t(i) * d.dim]);
    EXPECT_GT(s * d.y[i], 0.0f) << "sample " << i;
  }
}

// At the optimum of min 1/2 |w~|^2 + sum C_i max(0, 1 - y_i w~ . x~_i)^2 (w~ = (w, b / B), x~ = (x, B))
// the gradient vanishes: w~ = sum 2 C_i max(0, 1 - y_i w~ . x~_i) y_i x~_i.
TEST(LinearSvm, ReachesThePrimalOptimum) {
  const Dataset d = clouds(6, 30, 90, 0.4f, 0.5f, 4);  // overlapping: many margin violations
  SvmConfig cfg;
  cfg.C = 0.5;
  cfg.tolerance = 1e-7;
  cfg.max_epochs = 5000;
  cfg.bias_feature = 2.0;
  const LinearSvm svm = train_linear_svm(d.x.data(), d.y.data(), d.n(), d.dim, cfg);
  ASSERT_EQ(int(svm.w.size()), d.dim);
  EXPECT_LT(svm.epochs, cfg.max_epochs);
  const int n_pos = 30, n_neg = 90;
  const double c_pos = cfg.C * n_neg / n_pos;
  std::vector<double> grad(std::size_t(d.dim) + 1, 0.0);
  for (int i = 0; i < d.n(); ++i) {
    const double margin = 1.0 - d.y[i] * double(svm.score(&d.x[std::size_t(i) * d.dim]));
    if (margin <= 0) continue;
    const double c = d.y[i] > 0 ? c_pos : cfg.C;
    for (int j = 0; j < d.dim; ++j) grad[std::size_t(j)] += 2 * c * margin * d.y[i] * d.x[std::size_t(i) * d.dim + j];
    grad[std::size_t(d.dim)] += 2 * c * margin * d.y[i] * cfg.bias_feature;
  }
  for (int j = 0; j < d.dim; ++j) EXPECT_NEAR(grad[std::size_t(j)], svm.w[std::size_t(j)], 1e-3) << j;
  EXPECT_NEAR(grad[std::size_t(d.dim)], svm.bias / cfg.bias_feature, 1e-3);
}

TEST(LinearSvm, IsDeterministic) {
  const Dataset d = clouds(20, 25, 200, 0.5f, 0.6f, 2);
  SvmConfig cfg;
  const LinearSvm a = train_linear_svm(d.x.data(), d.y.data(), d.n(), d.dim, cfg);
  const LinearSvm b = train_linear_svm(d.x.data(), d.y.data(), d.n(), d.dim, cfg);
  ASSERT_FALSE(a.w.empty());
  EXPECT_EQ(a.w, b.w);
  EXPECT_EQ(a.bias, b.bias);
  EXPECT_EQ(a.epochs, b.epochs);
  cfg.seed = 99;
  cfg.tolerance = 1e-3;
  cfg.max_epochs = 10;  // stopped early, the visiting order shows
  const LinearSvm c = train_linear_svm(d.x.data(), d.y.data(), d.n(), d.dim, cfg);
  cfg.seed = 1;
  const LinearSvm e = train_linear_svm(d.x.data(), d.y.data(), d.n(), d.dim, cfg);
  EXPECT_NE(c.w, e.w);
}

TEST(LinearSvm, BalancedWeightingFavoursTheFewPositives) {
  // 8 positives among 400 negatives, overlapping: with equal C the positives are given up.
  const Dataset d = clouds(4, 8, 400, 0.35f, 0.5f, 3);
  SvmConfig cfg;
  cfg.C = 0.1;
  cfg.positive_weight = 1.0;
  const LinearSvm plain = train_linear_svm(d.x.data(), d.y.data(), d.n(), d.dim, cfg);
  cfg.positive_weight = 0;  // balanced: C_pos = C * 400 / 8
  const LinearSvm balanced = train_linear_svm(d.x.data(), d.y.data(), d.n(), d.dim, cfg);
  cfg.positive_weight = 50.0;  // the same, given explicitly
  const LinearSvm explicit50 = train_linear_svm(d.x.data(), d.y.data(), d.n(), d.dim, cfg);
  ASSERT_FALSE(plain.w.empty());
  EXPECT_EQ(balanced.w, explicit50.w);
  int pos_plain = 0, pos_bal = 0;
  for (int i = 0; i < 8; ++i) {
    pos_plain += plain.score(&d.x[std::size_t(i) * d.dim]) > 0;
    pos_bal += balanced.score(&d.x[std::size_t(i) * d.dim]) > 0;
  }
  EXPECT_GE(pos_bal, 7);
  EXPECT_LT(pos_plain, pos_bal);
  EXPECT_GT(balanced.bias, plain.bias);
}

TEST(LinearSvm, RejectsBadInput) {
  const Dataset d = clouds(3, 5, 5, 1.0f, 0.1f, 5);
  SvmConfig cfg;
  EXPECT_TRUE(train_linear_svm(d.x.data(), d.y.data(), 0, d.dim, cfg).w.empty());
  EXPECT_TRUE(train_linear_svm(d.x.data(), d.y.data(), d.n(), 0, cfg).w.empty());
  EXPECT_TRUE(train_linear_svm(d.x.data(), d.y.data() + 5, 5, d.dim, cfg).w.empty());  // negatives only
  std::vector<std::int8_t> bad = d.y;
  bad[2] = 0;
  EXPECT_TRUE(train_linear_svm(d.x.data(), bad.data(), d.n(), d.dim, cfg).w.empty());
  cfg.C = 0;
  EXPECT_TRUE(train_linear_svm(d.x.data(), d.y.data(), d.n(), d.dim, cfg).w.empty());
}

// ---------------------------------------------------------------------------------------------
// Patch detectors.

struct RandomAcf {
  int cw, ch;
  std::vector<std::uint8_t> data;
  AcfView view() const { return AcfView{data.data(), cw, ch}; }
};
RandomAcf random_acf(int cw, int ch, std::uint32_t seed) {
  RandomAcf a{cw, ch, std::vector<std::uint8_t>(std::size_t(cw) * ch * kAcfChannels)};
  std::mt19937 rng(seed);
  for (auto& b : a.data) b = std::uint8_t(rng() & 0xFF);
  return a;
}
PatchDetector random_detector(int cells_w, int cells_h, std::uint32_t seed) {
  PatchDetector d;
  d.cells_w = std::uint8_t(cells_w);
  d.cells_h = std::uint8_t(cells_h);
  d.scale = 0.001f;
  d.bias = -0.5f;
  std::mt19937 rng(seed);
  for (int i = 0; i < d.weight_count(); ++i) d.w[std::size_t(i)] = std::int8_t(int(rng() % 255) - 127);
  return d;
}
std::int64_t scalar_response(const AcfView& a, const PatchDetector& d, int cx, int cy) {
  std::int64_t s = 0;
  for (int r = 0; r < d.cells_h; ++r)
    for (int c = 0; c < d.cells_w; ++c)
      for (int k = 0; k < kAcfChannels; ++k)
        s += std::int64_t(d.w[std::size_t((r * d.cells_w + c) * kAcfChannels + k)]) * a.cell(cx + c, cy + r)[k];
  return s;
}

TEST(PatchDetector, ResponseEqualsScalarReference) {
  const RandomAcf acf = random_acf(60, 45, 1);
  for (auto [w, h] : {std::pair{16, 16}, std::pair{8, 32}, std::pair{5, 3}, std::pair{1, 1}, std::pair{3, 7}}) {
    const PatchDetector d = random_detector(w, h, std::uint32_t(w * 100 + h));
    for (auto [cx, cy] : {std::pair{0, 0}, std::pair{60 - w, 45 - h}, std::pair{7, 3}, std::pair{13, 11}})
      EXPECT_EQ(detector_response(acf.view(), d, cx, cy), scalar_response(acf.view(), d, cx, cy))
          << w << "x" << h << " at " << cx << "," << cy;
  }
  // Extremes: all weights -127 / 127 against all-255 bytes: no overflow in the int16 products.
  RandomAcf full{16, 16, std::vector<std::uint8_t>(16 * 16 * kAcfChannels, 255)};
  PatchDetector d;
  d.w.fill(-127);
  EXPECT_EQ(detector_response(full.view(), d, 0, 0), -127 * 255 * kPatchMaxWeights);
  d.w.fill(127);
  EXPECT_EQ(detector_response(full.view(), d, 0, 0), 127 * 255 * kPatchMaxWeights);
  EXPECT_EQ(detector_response(full.view(), d, 1, 0), 0);  // window outside the view
}

TEST(PatchDetector, QuantisedScoreTracksSvmScore) {
  const int cw = 16, ch = 16, n = cw * ch * kAcfChannels;
  LinearSvm svm;
  std::mt19937 rng(3);
  std::normal_distribution<float> g(0.0f, 0.02f);
  svm.w.resize(std::size_t(n));
  for (auto& w : svm.w) w = g(rng);
  svm.bias = -0.7f;
  const PatchDetector d = quantise_detector(svm, cw, ch);
  EXPECT_EQ(d.cells_w, cw);
  EXPECT_EQ(d.cells_h, ch);
  EXPECT_EQ(d.bias, svm.bias);
  float wmax = 0;
  for (float w : svm.w) wmax = std::max(wmax, std::fabs(w));
  EXPECT_FLOAT_EQ(d.scale, wmax / 127.0f / 255.0f);
  const RandomAcf acf = random_acf(40, 30, 4);
  std::vector<float> f(static_cast<std::size_t>(n));
  for (auto [cx, cy] : {std::pair{0, 0}, std::pair{24, 14}, std::pair{9, 5}}) {
    acf_patch_features(acf.view(), cx, cy, cw, ch, f.data());
    for (int r = 0; r < ch; ++r)  // the detector's order
      EXPECT_FLOAT_EQ(f[std::size_t(r * cw * kAcfChannels + 3 * kAcfChannels + 7)],
                      acf.view().cell(cx + 3, cy + r)[7] / 255.0f);
    const float want = svm.score(f.data()), got = detector_score(acf.view(), d, cx, cy);
    // Each weight is off by at most half a step: |error| <= sum a_i / 255 * step / 2.
    double bound = 0;
    for (float a : f) bound += a * (wmax / 127.0) / 2;
    EXPECT_LE(std::fabs(got - want), bound + 1e-4);
    EXPECT_NEAR(got, want, 0.02 * std::fabs(want) + 0.02);  // in practice the errors cancel
  }
  // Wrong size or zero weights: a detector that scores only its bias (or nothing).
  const PatchDetector bad = quantise_detector(svm, 8, 8);
  EXPECT_EQ(bad.scale, 0.0f);
  LinearSvm zero;
  zero.w.assign(8 * 32 * kAcfChannels, 0.0f);
  zero.bias = 0.25f;
  const PatchDetector z = quantise_detector(zero, 8, 32);
  EXPECT_EQ(z.scale, 0.0f);
  EXPECT_EQ(detector_score(acf.view(), z, 1, 0), 0.25f);
}

// A one-cell detector on channel 0: its response at (cx, cy) is w * channel 0 of that cell.
PatchDetector one_cell_detector() {
  PatchDetector d;
  d.cells_w = d.cells_h = 1;
  d.scale = 1.0f;
  d.bias = 0;
  d.w[0] = 1;
  return d;
}

TEST(PatchDetector, ParabolaRefinement) {
  RandomAcf acf{12, 9, std::vector<std::uint8_t>(12 * 9 * kAcfChannels, 0)};
  auto set = [&acf](int cx, int cy, std::uint8_t v) { acf.data[(std::size_t(cy) * 12 + cx) * kAcfChannels] = v; };
  set(5, 4, 100);
  set(4, 4, 10);
  set(6, 4, 60);
  set(5, 3, 80);
  set(5, 5, 80);
  const PatchDetector d = one_cell_detector();
  const PatchHit hit = detect_patch(acf.view(), d, 0, 0, 11, 8);
  ASSERT_TRUE(hit.found);
  EXPECT_EQ(hit.cx, 5);
  EXPECT_EQ(hit.cy, 4);
  EXPECT_EQ(hit.score, 100.0f);
  const float dx = 0.5f * (10 - 60) / (10 - 200 + 60.0f);  // towards the larger neighbour
  EXPECT_NEAR(hit.u, 4 * (5 + dx) + 2 - 0.5f, 1e-4);
  EXPECT_NEAR(hit.v, 4 * 4 + 2 - 0.5f, 1e-4);  // symmetric neighbours: no offset
  EXPECT_GT(dx, 0.0f);

  // At the view's border the missing neighbour leaves that axis unrefined.
  std::fill(acf.data.begin(), acf.data.end(), 0);
  set(0, 8, 50);
  set(1, 8, 40);
  set(0, 7, 45);
  const PatchHit edge = detect_patch(acf.view(), d, -3, -3, 20, 20);
  EXPECT_EQ(edge.cx, 0);
  EXPECT_EQ(edge.cy, 8);
  EXPECT_FLOAT_EQ(edge.u, 1.5f);
  EXPECT_FLOAT_EQ(edge.v, 4 * 8 + 1.5f);
}

TEST(PatchDetector, SecondBestAndClipping) {
  const RandomAcf acf = random_acf(70, 70, 8);  // 16x16 windows: 55 x 55 positions fit
  const PatchDetector d = random_detector(16, 16, 9);
  auto brute = [&](int x0, int y0, int x1, int y1, int excl) {
    x0 = std::max(x0, 0), y0 = std::max(y0, 0), x1 = std::min(x1, 70 - 16), y1 = std::min(y1, 70 - 16);
    std::int64_t best = INT64_MIN, second = INT64_MIN;
    int bx = 0, by = 0;
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const std::int64_t s = scalar_response(acf.view(), d, x, y);
        if (s > best) best = s, bx = x, by = y;
      }
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x)
        if (std::max(std::abs(x - bx), std::abs(y - by)) >= excl)
          second = std::max(second, scalar_response(acf.view(), d, x, y));
    return std::tuple{best, bx, by, second};
  };
  struct Case {
    int x0, y0, x1, y1, excl;
  };
  for (const Case c : {Case{10, 12, 22, 24, 3}, Case{-5, -8, 8, 6, 2}, Case{45, 40, 80, 90, 4}, Case{-100, -100, 100, 100, 5},
                       Case{20, 20, 20, 20, 0}, Case{0, 0, 54, 54, 60}}) {
    const PatchHit hit = detect_patch(acf.view(), d, c.x0, c.y0, c.x1, c.y1, c.excl);
    const auto [best, bx, by, second] = brute(c.x0, c.y0, c.x1, c.y1, c.excl);
    ASSERT_TRUE(hit.found);
    EXPECT_EQ(hit.cx, bx);
    EXPECT_EQ(hit.cy, by);
    EXPECT_FLOAT_EQ(hit.score, d.scale * float(best) + d.bias);
    EXPECT_GE(hit.cx, std::max(c.x0, 0));
    EXPECT_LE(hit.cx, std::min(c.x1, 70 - 16));
    if (c.excl > 0 && second != INT64_MIN) {
      EXPECT_FLOAT_EQ(hit.second, d.scale * float(second) + d.bias);
      EXPECT_LE(hit.second, hit.score);
    } else {
      EXPECT_EQ(hit.second, -1e30f);
    }
  }
  // Ranges with no position inside the view.
  EXPECT_FALSE(detect_patch(acf.view(), d, 55, 0, 60, 10).found);
  EXPECT_FALSE(detect_patch(acf.view(), d, -10, -10, -1, 5).found);
  EXPECT_FALSE(detect_patch(acf.view(), d, 10, 10, 9, 12).found);
  EXPECT_FALSE(detect_patch(AcfView{}, d, 0, 0, 10, 10).found);
  const RandomAcf small = random_acf(10, 40, 1);  // narrower than the window
  EXPECT_FALSE(detect_patch(small.view(), d, 0, 0, 10, 10).found);
}

TEST(PatchDetector, SecondBestOverLargeRanges) {
  // More than the 4096 positions detect_patch keeps on its stack: the second pass recomputes.
  const RandomAcf acf = random_acf(72, 72, 12);
  PatchDetector d = one_cell_detector();
  d.w[0] = 0, d.w[4] = 1;  // channel 4
  const PatchHit hit = detect_patch(acf.view(), d, 0, 0, 71, 71, 6);
  std::int64_t best = -1, second = -1;
  int bx = 0, by = 0;
  for (int y = 0; y < 72; ++y)
    for (int x = 0; x < 72; ++x)
      if (acf.view().cell(x, y)[4] > best) best = acf.view().cell(x, y)[4], bx = x, by = y;
  for (int y = 0; y < 72; ++y)
    for (int x = 0; x < 72; ++x)
      if (std::max(std::abs(x - bx), std::abs(y - by)) >= 6) second = std::max<std::int64_t>(second, acf.view().cell(x, y)[4]);
  EXPECT_EQ(hit.cx, bx);
  EXPECT_EQ(hit.cy, by);
  EXPECT_EQ(hit.second, float(second));
}

TEST(PatchDetector, TallWindowsAndTilesMatchBruteForce) {
  // 1 x 250 cells does not fit detect_patch's widened tile (scored from the bytes instead); 3 x 60 and
  // 16 x 16 over wide ranges take several tiles.
  const RandomAcf acf = random_acf(90, 260, 31);
  for (auto [w, h] : {std::pair{1, 250}, std::pair{3, 60}, std::pair{16, 16}}) {
    const PatchDetector d = random_detector(w, h, std::uint32_t(7 * w + h));
    const int x0 = 2, y0 = 1, x1 = 90 - w, y1 = std::min(260 - h, 40);
    const PatchHit hit = detect_patch(acf.view(), d, x0, y0, x1, y1, 2);
    std::int64_t best = INT64_MIN;
    int bx = 0, by = 0;
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const std::int64_t s = scalar_response(acf.view(), d, x, y);
        if (s > best) best = s, bx = x, by = y;
      }
    EXPECT_EQ(hit.cx, bx) << w << "x" << h;
    EXPECT_EQ(hit.cy, by) << w << "x" << h;
    EXPECT_FLOAT_EQ(hit.score, d.scale * float(best) + d.bias);
  }
}

// The whole chain: an image of noise with a textured patch planted in it, its ACF, an SVM trained on
// the patch's window (and darker / lighter copies) against windows elsewhere, the int8 detector.
TEST(PatchDetector, FindsPlantedPatch) {
  const int W = 256, H = 192;
  std::mt19937 rng(21);
  RefImage patch{64, 64, 3, std::vector<std::uint8_t>(64 * 64 * 3)};
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      const int v = ((x / 8 + y / 12) % 3) * 80 + 30, s = (x * x + y * 3) % 97;
      patch.px[(std::size_t(y) * 64 + x) * 3] = std::uint8_t(v);
      patch.px[(std::size_t(y) * 64 + x) * 3 + 1] = std::uint8_t(std::min(255, s * 2));
      patch.px[(std::size_t(y) * 64 + x) * 3 + 2] = std::uint8_t(255 - v);
    }
  auto noise_image = [&](std::uint32_t seed) {
    RefImage im{W, H, 3, std::vector<std::uint8_t>(std::size_t(W) * H * 3)};
    std::mt19937 r(seed);
    for (auto& b : im.px) b = std::uint8_t(r() % 256);
    return im;
  };
  auto plant = [&](RefImage im, int px, int py, int gain_pct) {
    for (int y = 0; y < 64; ++y)
      for (int x = 0; x < 64; ++x)
        for (int c = 0; c < 3; ++c)
          im.px[(std::size_t(py + y) * W + px + x) * 3 + c] =
              std::uint8_t(std::min(255, patch.px[(std::size_t(y) * 64 + x) * 3 + c] * gain_pct / 100));
    return im;
  };
  AcfExtractor acf(W, H);
  std::vector<std::uint8_t> buf(AcfExtractor::output_bytes(W, H));
  const int n = 16 * 16 * kAcfChannels;
  std::vector<float> x;
  std::vector<std::int8_t> y;
  auto add = [&](const AcfView& v, int cx, int cy, std::int8_t label) {
    x.resize(x.size() + std::size_t(n));
    acf_patch_features(v, cx, cy, 16, 16, &x[x.size() - std::size_t(n)]);
    y.push_back(label);
  };
  const int pcx = 20, pcy = 14;  // the patch's top-left cell in training
  for (int gain : {70, 100, 130}) {
    const RefImage im = plant(noise_image(std::uint32_t(gain)), pcx * 4, pcy * 4, gain);
    const AcfView v = acf.compute(view_of(im), true, buf.data());
    add(v, pcx, pcy, 1);
    for (int k = 0; k < 40; ++k) {
      int cx, cy;
      do {
        cx = int(rng() % (W / 4 - 16 + 1)), cy = int(rng() % (H / 4 - 16 + 1));
      } while (std::abs(cx - pcx) < 3 && std::abs(cy - pcy) < 3);
      add(v, cx, cy, -1);
    }
  }
  SvmConfig cfg;
  cfg.C = 0.1;
  const LinearSvm svm = train_linear_svm(x.data(), y.data(), int(y.size()), n, cfg);
  ASSERT_EQ(int(svm.w.size()), n);
  const PatchDetector d = quantise_detector(svm, 16, 16);

  // A new noise image, the patch planted elsewhere: found at its cell, well above the rest.
  const int tcx = 31, tcy = 20;
  const RefImage test = plant(noise_image(777), tcx * 4, tcy * 4, 90);
  const AcfView v = acf.compute(view_of(test), true, buf.data());
  const PatchHit hit = detect_patch(v, d, tcx - 6, tcy - 6, tcx + 6, tcy + 6, 3);
  ASSERT_TRUE(hit.found);
  EXPECT_EQ(hit.cx, tcx);
  EXPECT_EQ(hit.cy, tcy);
  EXPECT_GT(hit.score, 0.0f);
  EXPECT_LT(hit.second, hit.score - 0.5f);
  EXPECT_NEAR(hit.u, tcx * 4 + 31.5f, 1.0f);
  EXPECT_NEAR(hit.v, tcy * 4 + 31.5f, 1.0f);

  // Planted half a cell (2 pixels) right and down: the refinement moves u, v towards the truth.
  const RefImage shifted = plant(noise_image(778), tcx * 4 + 2, tcy * 4 + 2, 90);
  const AcfView vs = acf.compute(view_of(shifted), true, buf.data());
  const PatchHit hs = detect_patch(vs, d, tcx - 6, tcy - 6, tcx + 6, tcy + 6);
  ASSERT_TRUE(hs.found);
  EXPECT_LE(std::abs(hs.cx - tcx), 1);
  EXPECT_LE(std::abs(hs.cy - tcy), 1);
  EXPECT_NEAR(hs.u, tcx * 4 + 2 + 31.5f, 1.5f);
  EXPECT_NEAR(hs.v, tcy * 4 + 2 + 31.5f, 1.5f);
  EXPECT_NE(hs.u, 4.0f * hs.cx + 31.5f);  // refined, not the cell's own centre

  // No allocation in the search.
  long allocs = 0;
  {
    test::AllocationScope scope;
    detect_patch(v, d, tcx - 10, tcy - 10, tcx + 10, tcy + 10, 3);
    detector_response(v, d, tcx, tcy);
    allocs = scope.count();
  }
  EXPECT_EQ(allocs, 0);
}

}  // namespace
}  // namespace dub4
