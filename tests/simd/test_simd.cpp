// SIMD on both architectures (issue 16, docs/ECU.md): the universal intrinsics compile to NEON on
// aarch64 and to SSE2 (or wider) on x86-64, and the vectorised kernels that had no scalar reference
// elsewhere are checked against one here: the 15x7 SAD of stereo matching and VO (bit-exact), the
// SURF Hessian responses, and the illumination-invariant image (float, within the tolerances stated
// below). The other kernels' references: FAST (tests/features/test_fast.cpp, brute force,
// bit-exact), Hamming (test_brief.cpp), blur, integral image, grayscale and pyramid
// (test_image_ops.cpp, bit-exact), SURF descriptor distance (test_surf.cpp, exact), ACF channels
// (tests/patch, within one 8-bit step of a double reference) and the int8 patch detector (exact).
// This binary runs under QEMU too (scripts/cross-aarch64.sh --test), where these are the NEON paths.
#include <gtest/gtest.h>

#include <opencv2/core/hal/intrin.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "core/common/simd_target.h"
#include "core/features/surf.h"
#include "core/image/illumination_invariant.h"
#include "core/vo/patch_sad.h"
#include "tests/features/feature_test_images.h"

namespace dub4 {
namespace {

using test::OwnedImage;

TEST(SimdTarget, UniversalIntrinsicsCompileToThisMachinesVectorUnit) {
  const SimdTarget t = simd_target();
  // Core and this test are built with the same flags: their macros must agree.
  EXPECT_EQ(t.neon, CV_NEON != 0);
  EXPECT_EQ(t.sse2, CV_SSE2 != 0);
  EXPECT_TRUE(t.simd128) << t.name;
  EXPECT_GE(t.vector_bytes, 16) << t.name;
#if defined(__aarch64__)
  EXPECT_TRUE(t.neon) << "aarch64 without NEON universal intrinsics: " << t.name;
  EXPECT_TRUE(t.simd128_f64) << "aarch64 NEON has float64x2";
  EXPECT_FALSE(t.sse2);
  EXPECT_STREQ(t.name, "NEON");
#elif defined(__x86_64__)
  EXPECT_TRUE(t.sse2) << "x86-64 without SSE2 universal intrinsics: " << t.name;
  EXPECT_FALSE(t.neon);
  EXPECT_NE(std::string(t.name), "none");
#else
  GTEST_SKIP() << "neither aarch64 nor x86-64: " << t.name;
#endif
  // 16 lanes of uint8 in the 128-bit types on either: the kernels' loop steps assume it.
  EXPECT_EQ(int(cv::v_uint8x16::nlanes), 16);
  EXPECT_EQ(int(cv::v_float32x4::nlanes), 4);
}

// --- SAD: bit-exact ------------------------------------------------------------------------------

unsigned scalar_sad(const OwnedImage& a, int xa, int ya, const OwnedImage& b, int xb, int yb, SadWindow w) {
  const int x0 = w == SadWindow::kRightHalf ? 0 : -7, x1 = w == SadWindow::kLeftHalf ? 0 : 7;
  unsigned s = 0;
  for (int dy = -3; dy <= 3; ++dy)
    for (int dx = x0; dx <= x1; ++dx) s += unsigned(std::abs(int(a.at(xa + dx, ya + dy)) - int(b.at(xb + dx, yb + dy))));
  return s;
}

TEST(PatchSad, EqualsTheScalarSumForEveryWindowOnRandomAndExtremeImages) {
  constexpr int kW = 97, kH = 41;  // odd sizes and a row padding: no alignment is assumed
  for (unsigned seed : {1u, 2u, 3u}) {
    OwnedImage a = test::random_image(kW, kH, seed, 1, 5), b = test::random_image(kW, kH, seed + 100, 1, 3);
    if (seed == 3) {  // saturated differences: every |a - b| = 255
      for (int y = 0; y < kH; ++y)
        for (int x = 0; x < kW; ++x) a.at(x, y) = (x + y) % 2 ? 255 : 0, b.at(x, y) = 255 - a.at(x, y);
    }
    int checked = 0;
    for (int ya = 3; ya < kH - 3; ya += 2)
      for (int xa = 7; xa + 9 <= kW; xa += 3) {
        const int xb = std::clamp(xa + int(seed) * 5 - 9, 7, kW - 9), yb = std::clamp(ya + int(seed) - 2, 3, kH - 4);
        for (SadWindow w : {SadWindow::kFull, SadWindow::kLeftHalf, SadWindow::kRightHalf}) {
          const unsigned got = sad_15x7(a.pixels.data(), a.stride, xa, ya, b.pixels.data(), b.stride, xb, yb, w);
          ASSERT_EQ(got, scalar_sad(a, xa, ya, b, xb, yb, w)) << "seed " << seed << " at " << xa << "," << ya << " window " << int(w);
          ++checked;
        }
      }
    EXPECT_GT(checked, 500);
  }
  // The saturated case reaches the largest sum a 15x7 window can have.
  OwnedImage a(32, 8), b(32, 8);
  std::fill(b.pixels.begin(), b.pixels.end(), 255);
  EXPECT_EQ(sad_15x7(a.pixels.data(), a.stride, 7, 3, b.pixels.data(), b.stride, 7, 3), 15u * 7u * 255u);
}

// --- SURF responses: det of the box-filter Hessian ------------------------------------------------

// Box sums from a 64-bit integral image: an independent, plainly scalar path.
struct Integral {
  int w, h;
  std::vector<std::int64_t> s;  // (w + 1) x (h + 1)
  explicit Integral(const OwnedImage& img) : w(img.width), h(img.height), s(std::size_t(w + 1) * (h + 1), 0) {
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) at(x + 1, y + 1) = img.at(x, y) + at(x, y + 1) + at(x + 1, y) - at(x, y);
  }
  std::int64_t& at(int x, int y) { return s[std::size_t(y) * (w + 1) + x]; }
  std::int64_t at(int x, int y) const { return s[std::size_t(y) * (w + 1) + x]; }
  // Pixels x in [x0, x1), y in [y0, y1).
  std::int64_t box(int x0, int y0, int x1, int y1) const { return at(x1, y1) - at(x0, y1) - at(x1, y0) + at(x0, y0); }
};

struct Hessian {
  double dxx, dyy, dxy;  // normalised by 255 L^2
  double det() const { return dxx * dyy - 0.81 * dxy * dxy; }
  double magnitude() const { return std::fabs(dxx * dyy) + 0.81 * dxy * dxy; }
};

// surf.h's filters at pixel (x, y), size L = 3 l: Dxx = lobes +1 -2 +1 of width l over 2 l - 1 rows,
// Dyy transposed, Dxy = four l x l quadrants around a one-pixel cross, TL + BR - TR - BL.
Hessian reference_hessian(const Integral& ii, int x, int y, int L) {
  const int l = L / 3, h = (L - 1) / 2, m = (l - 1) / 2;
  const std::int64_t dxx = ii.box(x - h, y - l + 1, x + h + 1, y + l) - 3 * ii.box(x - m, y - l + 1, x + m + 1, y + l);
  const std::int64_t dyy = ii.box(x - l + 1, y - h, x + l, y + h + 1) - 3 * ii.box(x - l + 1, y - m, x + l, y + m + 1);
  const std::int64_t dxy = ii.box(x - l, y - l, x, y) + ii.box(x + 1, y + 1, x + l + 1, y + l + 1) -
                           ii.box(x + 1, y - l, x + l + 1, y) - ii.box(x - l, y + 1, x, y + l + 1);
  const double s = 1.0 / (255.0 * L * L);
  return {double(dxx) * s, double(dyy) * s, double(dxy) * s};
}

// Every keypoint's response is det at its discrete maximum, computed by the vectorised row kernel in
// float: it must equal the double-precision det of the same filter at a sample within half a sample
// of the refined position, to |got - want| <= 1e-6 (|Dxx Dyy| + 0.81 Dxy^2): a few float roundings
// of the products (2^-24 each), far below any real difference between two filters or positions.
TEST(SurfResponses, EqualTheDoublePrecisionHessianAtTheirSample) {
  constexpr int kW = 320, kH = 240;
  const OwnedImage img = test::textured_image(kW, kH, 11, 5, 8);
  const Integral ii(img);
  for (int init_sample : {1, 2}) {
    SurfConfig cfg;
    cfg.init_sample = init_sample;
    cfg.max_keypoints = 200;
    SurfExtractor surf(kW, kH, cfg);
    std::vector<SurfKeypoint> kps(200);
    std::vector<SurfDescriptor> desc(200);
    const int n = surf.extract(img.cview(), kps.data(), desc.data(), 200);
    ASSERT_GT(n, 50) << "init_sample " << init_sample;
    int matched = 0;
    for (int i = 0; i < n; ++i) {
      const SurfKeypoint& kp = kps[std::size_t(i)];
      bool found = false;
      double nearest = 1e30;
      for (int o = 0; o < cfg.octaves && !found; ++o) {
        const int step = init_sample << o;
        for (int k = 0; k < cfg.scales && !found; ++k) {
          const int L = 3 * ((2 << o) * (k + 1) + 1);
          for (int sy : {int(std::floor(kp.y / step)), int(std::ceil(kp.y / step))})
            for (int sx : {int(std::floor(kp.x / step)), int(std::ceil(kp.x / step))}) {
              const int x = sx * step, y = sy * step;
              const int h = (L - 1) / 2;  // the filter covers pixels [x - h, x + h]
              if (x - h < 0 || y - h < 0 || x + h + 1 > kW || y + h + 1 > kH) continue;
              const Hessian hs = reference_hessian(ii, x, y, L);
              const double err = std::fabs(double(kp.response) - hs.det());
              nearest = std::min(nearest, err);
              if (err <= 1e-6 * hs.magnitude()) found = true;
            }
        }
      }
      EXPECT_TRUE(found) << "keypoint " << i << " at " << kp.x << "," << kp.y << " scale " << kp.scale << " response "
                         << kp.response << ": no filter sample within tolerance (nearest " << nearest << ")";
      matched += found;
    }
    EXPECT_EQ(matched, n);
  }
}

// --- The illumination-invariant image ------------------------------------------------------------

// Float image: log(R2 + f) - a log(R1 + f) - (1 - a) log(R3 + f) per pixel, against double. Within
// 4e-6 absolute: the float logs (|log| <= 5.6, half an ulp 2.4e-7 each) and two products and
// differences, each rounded once. The 8-bit image: round(128 + gain F) from fixed-point tables,
// within one step of the double value's rounding and equal to it for at least 99 % of pixels.
TEST(IlluminationInvariantKernel, FloatAndEightBitImagesMatchADoubleReference) {
  constexpr int kW = 203, kH = 37;
  const OwnedImage rgb = test::random_image(kW, kH, 5, 3, 7);
  InvariantConfig cfg;
  cfg.alpha = 0.4742;
  std::vector<float> f(std::size_t(kW) * kH);
  illumination_invariant(rgb.cview(), make_view(f.data(), kW, kH), cfg);
  const float gain = 21.5f;
  const InvariantTables tables = make_invariant_tables(cfg, gain);
  OwnedImage u8(kW, kH);
  ASSERT_TRUE(illumination_invariant_u8(rgb.cview(), u8.view(), cfg, tables));
  double worst = 0;
  int exact = 0, off_by_one = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const double lm = std::log(double(rgb.at(x, y, cfg.channel_mid)) + cfg.floor);
      const double ls = std::log(double(rgb.at(x, y, cfg.channel_short)) + cfg.floor);
      const double ll = std::log(double(rgb.at(x, y, cfg.channel_long)) + cfg.floor);
      const double want = lm - cfg.alpha * ls - (1 - cfg.alpha) * ll;
      worst = std::max(worst, std::fabs(double(f[std::size_t(y) * kW + x]) - want));
      const double want8 = std::clamp(std::round(128 + double(gain) * want), 0.0, 255.0);
      const int d = std::abs(int(u8.at(x, y)) - int(want8));
      ASSERT_LE(d, 1) << x << "," << y;
      exact += d == 0;
      off_by_one += d == 1;
    }
  EXPECT_LE(worst, 4e-6);
  EXPECT_GE(exact, (kW * kH * 99) / 100) << off_by_one << " pixels one step off";
}

}  // namespace
}  // namespace dub4
