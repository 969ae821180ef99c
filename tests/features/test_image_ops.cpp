// Grayscale, blur, integral image and pyramid against naive references.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "core/image/blur.h"
#include "core/image/grayscale.h"
#include "core/image/integral_image.h"
#include "core/image/pyramid.h"
#include "feature_test_images.h"

namespace dub4 {
namespace {

using test::OwnedImage;
using test::random_image;

TEST(Grayscale, WithinOneOfFloatBt601) {
  // Odd width exercises the scalar tail; row padding exercises the stride.
  const OwnedImage rgb = random_image(67, 13, 1, 3, 5);
  OwnedImage gray(67, 13, 1, 3);
  ASSERT_TRUE(rgb_to_gray(rgb.cview(), gray.view()));
  for (int y = 0; y < 13; ++y)
    for (int x = 0; x < 67; ++x) {
      const double ref = 0.299 * rgb.at(x, y, 0) + 0.587 * rgb.at(x, y, 1) + 0.114 * rgb.at(x, y, 2);
      ASSERT_LE(std::abs(ref - gray.at(x, y)), 1.0) << x << "," << y;
    }
}

TEST(Grayscale, ExtremesAndPassthrough) {
  OwnedImage rgb(20, 2, 3);
  std::fill(rgb.pixels.begin(), rgb.pixels.begin() + 60, 255);  // row 0 white, row 1 black
  OwnedImage gray(20, 2);
  ASSERT_TRUE(to_gray(rgb.cview(), gray.view()));
  for (int x = 0; x < 20; ++x) {
    EXPECT_EQ(gray.at(x, 0), 255);
    EXPECT_EQ(gray.at(x, 1), 0);
  }
  const OwnedImage src = random_image(33, 7, 2, 1, 3);
  OwnedImage copy(33, 7);
  ASSERT_TRUE(to_gray(src.cview(), copy.view()));
  for (int y = 0; y < 7; ++y)
    for (int x = 0; x < 33; ++x) ASSERT_EQ(copy.at(x, y), src.at(x, y));
  OwnedImage wrong(32, 7);
  EXPECT_FALSE(rgb_to_gray(rgb.cview(), wrong.view()));
  EXPECT_FALSE(copy_gray(rgb.cview(), copy.view()));  // 3 channels
}

std::vector<int> taps(BlurKernel kind, int r) {
  std::vector<int> w(std::size_t(2 * r + 1), 1);
  if (kind == BlurKernel::binomial)
    for (int k = 0; k <= 2 * r; ++k) {  // C(2r, k)
      double c = 1;
      for (int i = 1; i <= k; ++i) c = c * (2 * r - k + i) / i;
      w[std::size_t(k)] = int(std::lround(c));
    }
  return w;
}

OwnedImage naive_blur(const OwnedImage& src, BlurKernel kind, int r) {
  const std::vector<int> w = taps(kind, r);
  int total = 0;
  for (int a : w) total += a;
  const long norm = long(total) * total;
  OwnedImage out(src.width, src.height);
  for (int y = 0; y < src.height; ++y)
    for (int x = 0; x < src.width; ++x) {
      long acc = 0;
      for (int j = -r; j <= r; ++j)
        for (int i = -r; i <= r; ++i) {
          const int sx = std::clamp(x + i, 0, src.width - 1), sy = std::clamp(y + j, 0, src.height - 1);
          acc += long(w[std::size_t(i + r)]) * w[std::size_t(j + r)] * src.at(sx, sy);
        }
      out.at(x, y) = std::uint8_t((acc + norm / 2) / norm);
    }
  return out;
}

TEST(Blur, MatchesNaiveConvolutionExactly) {
  std::vector<std::uint16_t> scratch(blur_scratch_size(200));
  const std::array<std::array<int, 2>, 4> sizes = {{{77, 23}, {64, 9}, {5, 3}, {1, 1}}};
  for (const auto& wh : sizes)
    for (BlurKernel kind : {BlurKernel::box, BlurKernel::binomial})
      for (int r = 0; r <= kMaxBlurRadius; ++r) {
        const OwnedImage src = random_image(wh[0], wh[1], unsigned(wh[0] * 10 + r), 1, 7);
        OwnedImage dst(wh[0], wh[1], 1, 2);
        ASSERT_TRUE(blur(src.cview(), dst.view(), {kind, r}, scratch));
        const OwnedImage ref = naive_blur(src, kind, r);
        for (int y = 0; y < wh[1]; ++y)
          for (int x = 0; x < wh[0]; ++x)
            ASSERT_EQ(int(dst.at(x, y)), int(ref.at(x, y)))
                << "kind " << int(kind) << " r " << r << " size " << wh[0] << "x" << wh[1] << " at " << x << "," << y;
      }
}

TEST(Blur, RejectsBadArguments) {
  const OwnedImage src = random_image(40, 10, 3);
  OwnedImage dst(40, 10);
  std::vector<std::uint16_t> small(blur_scratch_size(40, 2) - 1), enough(blur_scratch_size(40, 2));
  EXPECT_FALSE(blur(src.cview(), dst.view(), {BlurKernel::binomial, 2}, small));
  EXPECT_TRUE(blur(src.cview(), dst.view(), {BlurKernel::binomial, 2}, enough));
  EXPECT_FALSE(blur(src.cview(), dst.view(), {BlurKernel::binomial, 5}, enough));
  OwnedImage other(39, 10);
  EXPECT_FALSE(blur(src.cview(), other.view(), {BlurKernel::box, 1}, enough));
}

TEST(IntegralImage, BoxSumsMatchBruteForce) {
  const OwnedImage src = random_image(53, 31, 4, 1, 3);
  std::vector<std::uint32_t> buf(54 * 32, 0xdeadbeef);
  const ImageU32 ii = make_view(buf.data(), 54, 32);
  ASSERT_TRUE(integral_image(src.cview(), ii));
  std::mt19937 rng(5);
  for (int n = 0; n < 2000; ++n) {
    int x0 = int(rng() % 54), x1 = int(rng() % 54), y0 = int(rng() % 32), y1 = int(rng() % 32);
    if (x0 > x1) std::swap(x0, x1);
    if (y0 > y1) std::swap(y0, y1);
    std::uint32_t ref = 0;
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) ref += src.at(x, y);
    ASSERT_EQ(box_sum(as_const(ii), x0, y0, x1, y1), ref) << x0 << "," << y0 << "," << x1 << "," << y1;
  }
  EXPECT_EQ(box_sum(as_const(ii), 0, 0, 53, 31), [&] {
    std::uint32_t s = 0;
    for (int y = 0; y < 31; ++y)
      for (int x = 0; x < 53; ++x) s += src.at(x, y);
    return s;
  }());
  std::vector<std::uint32_t> wrong(53 * 31);
  EXPECT_FALSE(integral_image(src.cview(), make_view(wrong.data(), 53, 31)));
}

TEST(Pyramid, LevelSizesAndStorage) {
  EXPECT_EQ(pyramid_storage_size(640, 480, 1), 0u);
  EXPECT_EQ(pyramid_storage_size(640, 480, 4), 320u * 240 + 160 * 120 + 80 * 60);
  EXPECT_EQ(pyramid_storage_size(101, 77, 3), 50u * 38 + 25 * 19);
  EXPECT_EQ(pyramid_storage_size(8, 8, 5), 0u);  // 8 >> 4 = 0: rejected
  const OwnedImage base = random_image(101, 77, 6);
  std::vector<std::uint8_t> storage(pyramid_storage_size(101, 77, 4));
  Pyramid pyr;
  ASSERT_TRUE(build_pyramid(base.cview(), 4, storage, pyr));
  ASSERT_EQ(pyr.count, 4);
  const std::array<std::array<int, 2>, 4> expect = {{{101, 77}, {50, 38}, {25, 19}, {12, 9}}};
  for (int l = 0; l < 4; ++l) {
    EXPECT_EQ(pyr.levels[l].width, expect[l][0]);
    EXPECT_EQ(pyr.levels[l].height, expect[l][1]);
  }
  EXPECT_EQ(pyr.levels[0].data, base.pixels.data());  // the base is viewed, not copied
  std::vector<std::uint8_t> small(storage.size() - 1);
  EXPECT_FALSE(build_pyramid(base.cview(), 4, small, pyr));
  EXPECT_EQ(pyr.count, 0);
}

TEST(Pyramid, EachLevelIsTheRoundedMeanOfTwoByTwo) {
  const OwnedImage base = random_image(90, 41, 7, 1, 4);  // 45 columns: SIMD body plus tail
  std::vector<std::uint8_t> storage(pyramid_storage_size(90, 41, 3));
  Pyramid pyr;
  ASSERT_TRUE(build_pyramid(base.cview(), 3, storage, pyr));
  for (int l = 1; l < 3; ++l) {
    const ConstImageU8 up = pyr.levels[l - 1], lv = pyr.levels[l];
    for (int y = 0; y < lv.height; ++y)
      for (int x = 0; x < lv.width; ++x) {
        const int sum = up.at(2 * x, 2 * y) + up.at(2 * x + 1, 2 * y) + up.at(2 * x, 2 * y + 1) +
                        up.at(2 * x + 1, 2 * y + 1);
        ASSERT_EQ(int(lv.at(x, y)), (sum + 2) / 4) << "level " << l << " at " << x << "," << y;
      }
  }
  OwnedImage odd(45, 20);
  EXPECT_TRUE(downsample_half(base.cview(), odd.view()));
  OwnedImage wrong(46, 20);
  EXPECT_FALSE(downsample_half(base.cview(), wrong.view()));
}

}  // namespace
}  // namespace dub4
