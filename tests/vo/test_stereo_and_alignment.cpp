// Stereo matching and sub-pixel alignment on images with a known shift.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "core/common/fixed_vector.h"
#include "core/features/fast.h"
#include "core/vo/stereo_matcher.h"
#include "core/vo/subpixel_alignment.h"

using namespace dub4;

namespace {

// Smooth, non-repeating texture (value noise over a hashed 4-px lattice, two octaves), evaluated at
// (x + dx, y + dy) so that shifted copies are exact.
double lattice(long i, long j) {
  std::uint64_t h = std::uint64_t(i) * 0x9E3779B97F4A7C15ull ^ std::uint64_t(j) * 0xC2B2AE3D27D4EB4Full;
  h ^= h >> 29;
  h *= 0xBF58476D1CE4E5B9ull;
  h ^= h >> 32;
  return double(h & 0xFFFF) / 65535.0;
}
double noise(double x, double y) {
  const double fx = std::floor(x), fy = std::floor(y), tx = x - fx, ty = y - fy;
  const long i = long(fx), j = long(fy);
  const double sx = tx * tx * (3 - 2 * tx), sy = ty * ty * (3 - 2 * ty);
  const double a = lattice(i, j), b = lattice(i + 1, j), c = lattice(i, j + 1), d = lattice(i + 1, j + 1);
  return a + (b - a) * sx + (c - a) * sy + (a - b - c + d) * sx * sy;
}
float texture(double x, double y) { return float(40 + 120 * noise(x / 4, y / 4) + 60 * noise(x / 9 + 100, y / 9)); }

std::vector<std::uint8_t> render(int W, int H, double dx, double dy) {
  std::vector<std::uint8_t> img(std::size_t(W) * H);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) img[std::size_t(y) * W + x] = std::uint8_t(std::lround(texture(x + dx, y + dy)));
  return img;
}

}  // namespace

TEST(StereoMatcher, RecoversAKnownSubPixelDisparity) {
  const int W = 320, H = 120;
  for (double d_true : {4.0, 7.3, 12.6, 30.45}) {
    const auto left = render(W, H, 0, 0), right = render(W, H, d_true, 0);  // right(x) = left(x + d)
    BoundedVector<Keypoint> kps(64);
    for (int x = 60; x < 300; x += 20)
      for (int y = 20; y < 100; y += 20) kps.push_back({float(x), float(y), 1});
    BoundedVector<StereoMatch> m(64);
    match_stereo(make_view<const std::uint8_t>(left.data(), W, H, 1), make_view<const std::uint8_t>(right.data(), W, H, 1),
                 kps, StereoConfig{}, m);
    ASSERT_GT(m.size(), kps.size() / 2) << "d = " << d_true;
    for (const auto& s : m) EXPECT_NEAR(s.disparity, d_true, 0.35) << "d = " << d_true;
  }
}

TEST(SubpixelAlignment, LucasKanadeFindsTheShiftWithoutPixelLocking) {
  const int W = 120, H = 120;
  const auto tmpl = render(W, H, 0, 0);
  double worst = 0;
  for (double s : {0.1, 0.25, 0.4, 0.5, 0.7}) {
    const auto img = render(W, H, -s, s * 0.6);  // content moves by (+s, -0.6 s)
    float x = 60, y = 60;
    AlignConfig cfg;
    ASSERT_TRUE(align_patch_2d(make_view<const std::uint8_t>(tmpl.data(), W, H, 1), 60, 60,
                               make_view<const std::uint8_t>(img.data(), W, H, 1), x, y, cfg));
    worst = std::max({worst, std::fabs(x - (60 + s)), std::fabs(y - (60 - 0.6 * s))});
    float x1 = 60;
    ASSERT_TRUE(align_patch_1d(make_view<const std::uint8_t>(tmpl.data(), W, H, 1), 60, 60,
                               make_view<const std::uint8_t>(render(W, H, -s, 0).data(), W, H, 1), x1, 60, cfg));
    worst = std::max(worst, std::fabs(x1 - (60 + s)));
  }
  EXPECT_LT(worst, 0.05);
}

TEST(SubpixelAlignment, GainAndOffsetDoNotShiftTheResult) {
  const int W = 120, H = 120;
  const auto tmpl = render(W, H, 0, 0);
  std::vector<std::uint8_t> img(tmpl.size());
  for (std::size_t i = 0; i < img.size(); ++i) img[i] = std::uint8_t(std::clamp(std::lround(0.8 * tmpl[i] + 20), 0L, 255L));
  float x = 60.3f, y = 59.8f;
  ASSERT_TRUE(align_patch_2d(make_view<const std::uint8_t>(tmpl.data(), W, H, 1), 60, 60,
                             make_view<const std::uint8_t>(img.data(), W, H, 1), x, y, AlignConfig{}));
  EXPECT_NEAR(x, 60, 0.05);
  EXPECT_NEAR(y, 60, 0.05);
}

TEST(Triangulation, DepthAndCovarianceFollowTheDisparity) {
  const StereoGeometry g{500, 500, 320, 240, 0.25};
  const Eigen::Vector3d p = triangulate(g, 420, 140, 12.5);
  EXPECT_NEAR(p.z(), 10.0, 1e-12);
  EXPECT_NEAR(p.x(), 2.0, 1e-12);
  EXPECT_NEAR(p.y(), -2.0, 1e-12);
  const Eigen::Matrix3d c = triangulation_covariance(g, 420, 140, 12.5, 0.5, 0.25);
  EXPECT_NEAR(std::sqrt(c(2, 2)), 10.0 * 0.25 / 12.5, 1e-9);  // sigma_z = z sigma_d / d
}
