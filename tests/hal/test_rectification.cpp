// Raw stereo rigs: distortion inverse, Bouguet rectification against ideal projections, remap of a
// rendered raw pair, no allocation on the frame path, the raw_stereo calib.yml and RectifyingSource.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <random>
#include <vector>

#include "core/camera/rectification.h"
#include "hal/camera/rectifying_source.h"
#include "hal/log/stereo_log.h"
#include "tests/hal/log_test_util.h"
#include "tests/hal/rectify_test_util.h"

// Counts every heap allocation of this test binary (operator new goes through malloc; glibc lets a
// program replace malloc and keeps the original as __libc_malloc), so the frame path can be shown to
// make none. noinline keeps GCC from pairing the inlined new/delete and warning about free().
extern "C" void* __libc_malloc(std::size_t);
namespace {
std::atomic<long> g_allocations{0};
}
extern "C" void* malloc(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(n);
}
[[gnu::noinline]] void* operator new(std::size_t n) {
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
[[gnu::noinline]] void operator delete(void* p) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace dub4 {
namespace {

using hal::Status;
using namespace test;

struct Rectified {
  RawStereoRig rig = euroc_like_rig();
  StereoRectification rect;
  Rectified() {
    const char* problem = compute_rectification(rig, rect);
    EXPECT_EQ(problem, nullptr) << problem;
  }
};

Eigen::Vector2d project_rectified(const StereoCalib& c, const Eigen::Vector3d& p) {
  return {c.fx * p.x() / p.z() + c.cx, c.fy * p.y() / p.z() + c.cy};
}

bool inside(const RawStereoRig& rig, const Eigen::Vector2d& px) {
  return px.x() >= 0 && px.y() >= 0 && px.x() <= rig.width - 1 && px.y() <= rig.height - 1;
}

TEST(Distortion, InverseRoundTripsWithinOneMicroPixel) {
  const RawStereoRig rig = euroc_like_rig();
  double worst = 0;
  for (const PinholeDistorted* cam : {&rig.left, &rig.right})
    for (double v = 0; v <= rig.height - 1; v += 7.9)
      for (double u = 0; u <= rig.width - 1; u += 7.3) {
        const Eigen::Vector2d raw(u, v);
        worst = std::max(worst, (project_distorted(*cam, unproject_distorted(*cam, raw)) - raw).norm());
      }
  EXPECT_LT(worst, 1e-6);
  // The corners are where the distortion is strongest: x' differs from x by many pixels there.
  const Eigen::Vector3d corner = unproject_distorted(rig.left, Eigen::Vector2d(0, 0));
  EXPECT_GT((Eigen::Vector2d(rig.left.fx * corner.x() + rig.left.cx, rig.left.fy * corner.y() + rig.left.cy)).norm(),
            20.0);
}

TEST(Rectification, RotationsMakeCamerasParallelWithBaselineAlongX) {
  const Rectified r;
  const Eigen::Matrix3d R = r.rig.T_right_left.linear();
  const Eigen::Vector3d t = r.rig.T_right_left.translation();
  // Rectified right = rectified left - (B, 0, 0), with the same orientation.
  EXPECT_LT((r.rect.R_rect_right * R * r.rect.R_rect_left.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_LT((r.rect.R_rect_right * t - Eigen::Vector3d(-0.11, 0, 0)).norm(), 1e-12);
  // Bouguet splits the rotation: each camera turns by half of the 1.5 degrees plus the alignment of
  // the baseline (1.24 degrees off +x, up to 0.75 more after the half turn): at most 2.75 degrees.
  EXPECT_LT(Eigen::AngleAxisd(r.rect.R_rect_left).angle() * 180 / M_PI, 2.75);
  EXPECT_LT(Eigen::AngleAxisd(r.rect.R_rect_right).angle() * 180 / M_PI, 2.75);

  const StereoCalib& c = r.rect.calib;
  EXPECT_EQ(hal::validate_log_calib(c), nullptr);
  EXPECT_EQ(c.width, 752);
  EXPECT_EQ(c.height, 480);
  EXPECT_EQ(c.fx, c.fy);
  EXPECT_NEAR(c.baseline, 0.11, 1e-12);
  const Eigen::Matrix4d expected =
      r.rig.T_vehicle_left.matrix() *
      (Eigen::Matrix4d() << r.rect.R_rect_left.transpose(), Eigen::Vector3d::Zero(), Eigen::RowVector3d::Zero(), 1)
          .finished();
  EXPECT_LT((c.T_vehicle_camera.matrix() - expected).norm(), 1e-12);
}

TEST(Rectification, RectifiedPointsLieOnOneRowAndMatchTheIdealProjection) {
  const Rectified r;
  const StereoCalib& c = r.rect.calib;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0), depth(1.0, 25.0);
  int checked = 0;
  double worst_row = 0, worst_ideal = 0, worst_disparity = 0;
  for (int k = 0; k < 4000; ++k) {
    const double z = depth(rng);
    const Eigen::Vector3d X_left(unit(rng) * 0.85 * z, unit(rng) * 0.55 * z, z);
    const Eigen::Vector3d X_right = r.rig.T_right_left * X_left;
    const Eigen::Vector2d raw_left = project_distorted(r.rig.left, X_left);
    const Eigen::Vector2d raw_right = project_distorted(r.rig.right, X_right);
    if (!inside(r.rig, raw_left) || !inside(r.rig, raw_right)) continue;
    const Eigen::Vector2d left = rectify_point(r.rig, r.rect, StereoSide::left, raw_left);
    const Eigen::Vector2d right = rectify_point(r.rig, r.rect, StereoSide::right, raw_right);
    const Eigen::Vector3d X_rect = r.rect.R_rect_left * X_left;
    worst_row = std::max(worst_row, std::abs(left.y() - right.y()));
    worst_ideal = std::max(worst_ideal, (left - project_rectified(c, X_rect)).norm());
    worst_ideal = std::max(worst_ideal, (right - project_rectified(c, r.rect.R_rect_right * X_right)).norm());
    worst_disparity = std::max(worst_disparity, std::abs(left.x() - right.x() - c.fx * c.baseline / X_rect.z()));
    ++checked;
  }
  EXPECT_GT(checked, 1500);
  EXPECT_LT(worst_row, 0.1);
  EXPECT_LT(worst_ideal, 0.1);
  EXPECT_LT(worst_disparity, 0.1);
  std::printf("rectified %d points: row %.2e px, ideal %.2e px, disparity %.2e px\n", checked, worst_row, worst_ideal,
              worst_disparity);
}

TEST(Rectification, EveryRectifiedPixelSeesBothRawImagesAndTheRegionIsTight) {
  const Rectified r;
  double min_x = 1e9, max_x = -1e9, min_y = 1e9, max_y = -1e9;
  for (StereoSide side : {StereoSide::left, StereoSide::right}) {
    RectifyMaps maps;
    build_rectify_maps(r.rig, r.rect, side, maps);
    ASSERT_EQ(maps.map_x.size(), std::size_t(752 * 480));
    for (std::size_t i = 0; i < maps.map_x.size(); ++i) {
      ASSERT_TRUE(inside(r.rig, Eigen::Vector2d(maps.map_x[i], maps.map_y[i]))) << "pixel " << i;
      min_x = std::min<double>(min_x, maps.map_x[i]);
      max_x = std::max<double>(max_x, maps.map_x[i]);
      min_y = std::min<double>(min_y, maps.map_y[i]);
      max_y = std::max<double>(max_y, maps.map_y[i]);
    }
  }
  // The tight direction reaches the raw border (up to the 0.25 px inset), not a needlessly cropped view.
  const double slack_x = std::min(min_x, r.rig.width - 1 - max_x), slack_y = std::min(min_y, r.rig.height - 1 - max_y);
  EXPECT_LT(std::min(slack_x, slack_y), 1.0);
}

TEST(Rectification, RejectsUnusableRigs) {
  RawStereoRig rig = euroc_like_rig();
  StereoRectification rect;
  rig.T_right_left.translation() = Eigen::Vector3d(0, -0.11, 0);  // a vertical pair
  EXPECT_STRNE(compute_rectification(rig, rect), nullptr);
  rig = euroc_like_rig();
  rig.T_right_left.translation() = Eigen::Vector3d(0.11, 0, 0);  // right camera on the left
  EXPECT_STRNE(compute_rectification(rig, rect), nullptr);
  rig = euroc_like_rig();
  rig.T_right_left.linear() *= 1.01;
  EXPECT_STREQ(validate_raw_rig(rig), "T_right_left is not a rigid transform");
  rig = euroc_like_rig();
  rig.left.k1 = -1.5;  // folds over inside the image
  rig.left.k2 = 0;
  EXPECT_STREQ(compute_rectification(rig, rect), "distortion not invertible inside the image");
}

// A textured plane (Gaussian dots) at depth kPlaneZ in the rectified frame, rendered into both raw
// images through the distortion model; remapping must put each dot where K_rect projects it.
constexpr double kPlaneZ = 2.5, kDotSpacing = 0.3, kDotSigmaPx = 2.0;

double plane_intensity(double x, double y, double sigma) {
  const double dx = x - kDotSpacing * std::round(x / kDotSpacing), dy = y - kDotSpacing * std::round(y / kDotSpacing);
  return 20.0 + 200.0 * std::exp(-(dx * dx + dy * dy) / (2 * sigma * sigma));
}

std::vector<std::uint8_t> render_raw(const Rectified& r, StereoSide side) {
  const PinholeDistorted& cam = side == StereoSide::left ? r.rig.left : r.rig.right;
  const double offset = side == StereoSide::left ? 0.0 : r.rect.calib.baseline;  // camera centre, rectified-left x
  const double sigma = kDotSigmaPx * kPlaneZ / r.rect.calib.fx;
  std::vector<std::uint8_t> image(std::size_t(r.rig.width) * r.rig.height);
  for (int v = 0; v < r.rig.height; ++v)
    for (int u = 0; u < r.rig.width; ++u) {
      const Eigen::Vector3d d = r.rect.rotation(side) * unproject_distorted(cam, Eigen::Vector2d(u, v));
      const double s = kPlaneZ / d.z();
      image[std::size_t(v) * r.rig.width + u] =
          std::uint8_t(std::lround(plane_intensity(offset + s * d.x(), s * d.y(), sigma)));
    }
  return image;
}

TEST(Remap, RenderedDotsLandWherePredicted) {
  const Rectified r;
  const StereoCalib& c = r.rect.calib;
  double worst = 0;
  int dots = 0;
  for (StereoSide side : {StereoSide::left, StereoSide::right}) {
    const std::vector<std::uint8_t> raw = render_raw(r, side);
    RectifyMaps maps;
    build_rectify_maps(r.rig, r.rect, side, maps);
    std::vector<std::uint8_t> out(raw.size());
    remap_bilinear(make_view<const std::uint8_t>(raw.data(), c.width, c.height), maps.map_x.data(), maps.map_y.data(),
                   make_view(out.data(), c.width, c.height));
    const double offset = side == StereoSide::left ? 0.0 : c.baseline;
    for (int i = -8; i <= 8; ++i)
      for (int j = -5; j <= 5; ++j) {
        const double u0 = c.fx * (i * kDotSpacing - offset) / kPlaneZ + c.cx,
                     v0 = c.fy * j * kDotSpacing / kPlaneZ + c.cy;
        const int radius = int(std::ceil(4 * kDotSigmaPx));
        const int ui = int(std::lround(u0)), vi = int(std::lround(v0));
        if (ui - radius < 0 || vi - radius < 0 || ui + radius >= c.width || vi + radius >= c.height) continue;
        double sum = 0, su = 0, sv = 0;
        for (int y = vi - radius; y <= vi + radius; ++y)
          for (int x = ui - radius; x <= ui + radius; ++x) {
            const double w = std::max(0.0, double(out[std::size_t(y) * c.width + x]) - 20.0);
            sum += w;
            su += w * x;
            sv += w * y;
          }
        ASSERT_GT(sum, 1000.0) << "no dot at " << u0 << ", " << v0;
        worst = std::max(worst, std::hypot(su / sum - u0, sv / sum - v0));
        ++dots;
      }
  }
  EXPECT_GT(dots, 120);
  EXPECT_LT(worst, 0.15);
  std::printf("%d dots, worst centroid error %.3f px\n", dots, worst);
}

TEST(Remap, InterpolatesBilinearlyAndZeroesOutsideSamples) {
  const std::vector<std::uint8_t> src = {0, 100, 200, 50, 150, 250};  // 3 x 2
  const std::vector<float> map_x = {0.5f, 2.0f, 1.0f, -0.01f, 2.01f, NAN, 1.25f};
  const std::vector<float> map_y = {0.5f, 1.0f, 0.0f, 0.0f, 1.0f, 0.0f, 1.01f};
  std::vector<std::uint8_t> out(7, 9);
  remap_bilinear(make_view(src.data(), 3, 2), map_x.data(), map_y.data(), make_view(out.data(), 7, 1));
  EXPECT_EQ(out, (std::vector<std::uint8_t>{75, 250, 100, 0, 0, 0, 0}));

  // Three channels behave as three gray images.
  std::vector<std::uint8_t> rgb(18);
  for (std::size_t i = 0; i < 6; ++i)
    for (int ch = 0; ch < 3; ++ch) rgb[i * 3 + ch] = std::uint8_t(src[i] / (ch + 1));
  std::vector<std::uint8_t> rgb_out(21);
  remap_bilinear(make_view<const std::uint8_t>(rgb.data(), 3, 2, 3), map_x.data(), map_y.data(),
                 make_view(rgb_out.data(), 7, 1, 3));
  EXPECT_EQ(rgb_out[0], 75);
  EXPECT_EQ(rgb_out[1], 38);  // (0 + 50 + 25 + 75) / 4 = 37.5, rounded
  EXPECT_EQ(rgb_out[5], 250 / 3);
  EXPECT_EQ(rgb_out[9], 0);
}

TEST(Remap, AllocatesNothing) {
  const Rectified r;
  RectifyMaps maps;
  build_rectify_maps(r.rig, r.rect, StereoSide::left, maps);
  std::vector<std::uint8_t> src(std::size_t(r.rig.width) * r.rig.height * 3, 77), dst(src.size());
  const long before = g_allocations.load();
  for (int channels : {1, 3})
    remap_bilinear(make_view<const std::uint8_t>(src.data(), r.rig.width, r.rig.height, channels), maps.map_x.data(),
                   maps.map_y.data(), make_view(dst.data(), r.rig.width, r.rig.height, channels));
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_EQ(dst[1000], 77);
}

TEST(RawCalib, RoundTripsAndRectifiesOnRead) {
  TempDir tmp;
  const Rectified r;
  const std::string path = tmp.path("calib.yml");
  const std::array<double, 3> wavelengths{610.0, 535.0, 465.0};
  const double alpha = invariance_alpha_from_wavelengths(465.0, 535.0, 610.0);
  ASSERT_TRUE(hal::write_raw_calib(path, r.rig, wavelengths, alpha).ok);
  EXPECT_NE(read_text(path).find("model: raw_stereo"), std::string::npos);
  hal::LogCalib lc;
  const Status s = hal::read_log_calib(path, lc);
  ASSERT_TRUE(s.ok) << s.message;
  EXPECT_TRUE(lc.raw);
  EXPECT_EQ(lc.rig.width, 752);
  EXPECT_DOUBLE_EQ(lc.rig.right.k2, r.rig.right.k2);
  EXPECT_DOUBLE_EQ(lc.rig.left.p1, r.rig.left.p1);
  EXPECT_DOUBLE_EQ(lc.rig.right.cx, r.rig.right.cx);
  EXPECT_LT((lc.rig.T_right_left.matrix() - r.rig.T_right_left.matrix()).norm(), 1e-12);
  EXPECT_LT((lc.rig.T_vehicle_left.matrix() - r.rig.T_vehicle_left.matrix()).norm(), 1e-12);
  EXPECT_NEAR(lc.calib.fx, r.rect.calib.fx, 1e-9);
  EXPECT_NEAR(lc.calib.cy, r.rect.calib.cy, 1e-9);
  EXPECT_EQ(lc.calib.channel_wavelength_nm, wavelengths);
  // The plain reader sees the rectified calibration of the same size.
  StereoCalib plain;
  ASSERT_TRUE(hal::read_calib(path, plain).ok);
  EXPECT_NEAR(plain.baseline, 0.11, 1e-12);

  ASSERT_TRUE(hal::write_calib(tmp.path("rect.yml"), test_calib()).ok);
  ASSERT_TRUE(hal::read_log_calib(tmp.path("rect.yml"), lc).ok);
  EXPECT_FALSE(lc.raw);
  EXPECT_EQ(lc.calib.fx, test_calib().fx);
}

TEST(RawCalib, BadFilesAreErrorsNamingTheFileAndKey) {
  TempDir tmp;
  const Rectified r;
  const std::string path = tmp.path("calib.yml");
  ASSERT_TRUE(hal::write_raw_calib(path, r.rig, {620.0, 540.0, 470.0}, r.rect.calib.invariance_alpha).ok);
  const std::string good = read_text(path);
  hal::LogCalib lc;
  auto with = [&](const std::string& from, const std::string& to) {
    std::string text = good;
    text.replace(text.find(from), from.size(), to);
    write_text(path, text);
    return hal::read_log_calib(path, lc);
  };
  EXPECT_TRUE(fails_with(with("model: raw_stereo", "model: fisheye"), {path.c_str(), "unknown model 'fisheye'"}));
  EXPECT_TRUE(fails_with(with("right_distortion", "right_distort"), {path.c_str(), "right_distortion"}));
  EXPECT_TRUE(fails_with(with("T_right_left", "T_left_right"), {path.c_str(), "T_right_left"}));
  EXPECT_TRUE(fails_with(with("invariance_alpha: ", "invariance_alpha: 0.9 #"), {path.c_str(), "eq. 2.46"}));
  RawStereoRig vertical = r.rig;
  vertical.T_right_left.translation() = Eigen::Vector3d(0, -0.11, 0);
  EXPECT_TRUE(fails_with(hal::write_raw_calib(path, vertical, {620.0, 540.0, 470.0}, r.rect.calib.invariance_alpha),
                         {path.c_str(), "not written"}));
}

// A raw log: rendered raw frames, raw_stereo calib.yml.
void write_raw_log(const std::string& dir, const Rectified& r, const std::vector<std::uint8_t> (&raw)[2], int frames) {
  hal::StereoLogWriter writer;
  hal::LogMeta meta;
  ASSERT_TRUE(writer.open(dir, r.rect.calib, meta).ok);
  for (int k = 0; k < frames; ++k)
    ASSERT_TRUE(writer
                    .write_frame(0.1 * k, make_view<const std::uint8_t>(raw[0].data(), r.rig.width, r.rig.height),
                                 make_view<const std::uint8_t>(raw[1].data(), r.rig.width, r.rig.height))
                    .ok);
  ASSERT_TRUE(writer.commit().ok);
  const auto& c = r.rect.calib;
  ASSERT_TRUE(hal::write_raw_calib(dir + "/calib.yml", r.rig, c.channel_wavelength_nm, c.invariance_alpha).ok);
}

TEST(RectifyingSource, RectifiesRawLogsWithoutAllocating) {
  TempDir tmp;
  const Rectified r;
  const std::vector<std::uint8_t> raw[2] = {render_raw(r, StereoSide::left), render_raw(r, StereoSide::right)};
  write_raw_log(tmp.path("log"), r, raw, 2);

  hal::RectifyingSource source;
  const Status s = hal::RectifyingSource::open(tmp.path("log"), source);
  ASSERT_TRUE(s.ok) << s.message;
  EXPECT_TRUE(source.rectifying());
  EXPECT_EQ(source.frame_count(), 2);
  EXPECT_NEAR(source.calib().fx, r.rect.calib.fx, 1e-9);
  const int w = r.rig.width, h = r.rig.height;
  std::vector<std::uint8_t> left(raw[0].size()), right(left.size());
  const long before = g_allocations.load();
  ASSERT_TRUE(source.read_frame(1, make_view(left.data(), w, h), make_view(right.data(), w, h)).ok);
  EXPECT_EQ(g_allocations.load() - before, 0);

  for (int side = 0; side < 2; ++side) {
    RectifyMaps maps;
    build_rectify_maps(r.rig, r.rect, side == 0 ? StereoSide::left : StereoSide::right, maps);
    std::vector<std::uint8_t> expected(raw[side].size());
    remap_bilinear(make_view<const std::uint8_t>(raw[side].data(), w, h), maps.map_x.data(), maps.map_y.data(),
                   make_view(expected.data(), w, h));
    EXPECT_EQ(side == 0 ? left : right, expected);
  }
  std::vector<std::uint8_t> small(10);
  EXPECT_TRUE(fails_with(source.read_frame(0, make_view(small.data(), 5, 2), make_view(right.data(), w, h)),
                         {tmp.path("log").c_str(), "buffer is 5x2x1"}));
}

TEST(RectifyingSource, PassesRectifiedLogsThrough) {
  TempDir tmp;
  write_test_log(tmp.path("log"), 3, 3, true);
  hal::RectifyingSource source;
  ASSERT_TRUE(hal::RectifyingSource::open(tmp.path("log"), source).ok);
  EXPECT_FALSE(source.rectifying());
  EXPECT_EQ(source.calib().fx, test_calib().fx);
  EXPECT_TRUE(source.log().has_ground_truth());
  std::vector<std::uint8_t> left(kWidth * kHeight * 3), right(left.size());
  ASSERT_TRUE(
      source.read_frame(2, make_view(left.data(), kWidth, kHeight, 3), make_view(right.data(), kWidth, kHeight, 3)).ok);
  EXPECT_EQ(left, test_image(2, 0, 3));
  EXPECT_EQ(right, test_image(2, 1, 3));
}

TEST(RectifyingSource, MissingLogIsAnErrorNamingIt) {
  TempDir tmp;
  hal::RectifyingSource source;
  EXPECT_TRUE(fails_with(hal::RectifyingSource::open(tmp.path("none"), source), {"none/calib.yml", "missing"}));
}

}  // namespace
}  // namespace dub4
