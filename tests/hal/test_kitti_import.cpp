// PNG decoding (host) and the KITTI importer, on the 51-frame KITTI excerpt in tests/data and on small hand-made sequences.
#include <gtest/gtest.h>
#include <png.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <vector>

#include "hal/log/stereo_log.h"
#include "tests/hal/log_test_util.h"
#include "tools/common/kitti_import.h"
#include "tools/common/png_io.h"

namespace dub4 {
namespace {

namespace fs = std::filesystem;
using hal::Status;
using namespace test;

const std::string kExcerpt = DUB4_TEST_DATA_DIR "/kitti-excerpt";

std::vector<std::uint8_t> decode_png(const std::string& path, int width, int height, int channels) {
  std::vector<std::uint8_t> pixels(std::size_t(width) * height * channels);
  const Status s = host::PngDecoder().decode(path, make_view(pixels.data(), width, height, channels));
  EXPECT_TRUE(s.ok) << s.message;
  return pixels;
}

// libpng's simplified writer makes the PNG kinds our own writer never produces (alpha, 16-bit, palette).
void write_png_as(const std::string& path, int width, int height, png_uint_32 format, const void* pixels,
                  const void* colormap = nullptr, int colormap_entries = 0) {
  png_image image;
  std::memset(&image, 0, sizeof(image));
  image.version = PNG_IMAGE_VERSION;
  image.width = png_uint_32(width);
  image.height = png_uint_32(height);
  image.format = format;
  image.colormap_entries = png_uint_32(colormap_entries);
  ASSERT_TRUE(png_image_write_to_file(&image, path.c_str(), 0, pixels, 0, colormap)) << image.message;
}

TEST(Png, GrayAndRgbRoundTripExactly) {
  TempDir tmp;
  for (int channels : {1, 3}) {
    const auto pixels = test_image(2, 1, channels);
    const std::string path = tmp.path("round" + std::to_string(channels) + ".png");
    ASSERT_TRUE(host::write_png(path, make_view(pixels.data(), kWidth, kHeight, channels)).ok);
    int w = 0, h = 0, c = 0;
    ASSERT_TRUE(host::PngDecoder().probe(path, w, h, c).ok);
    EXPECT_EQ(w, kWidth);
    EXPECT_EQ(h, kHeight);
    EXPECT_EQ(c, channels);
    EXPECT_EQ(decode_png(path, kWidth, kHeight, channels), pixels);
  }
}

TEST(Png, AlphaSixteenBitAndPaletteBecomeEightBitGrayOrRgb) {
  TempDir tmp;
  const std::uint8_t rgba[] = {10, 20, 30, 255, 40, 50, 60, 0};
  write_png_as(tmp.path("rgba.png"), 2, 1, PNG_FORMAT_RGBA, rgba);
  EXPECT_EQ(decode_png(tmp.path("rgba.png"), 2, 1, 3), (std::vector<std::uint8_t>{10, 20, 30, 40, 50, 60}));

  const std::uint16_t gray16[] = {0xAB12, 0x0180};
  write_png_as(tmp.path("gray16.png"), 2, 1, PNG_FORMAT_LINEAR_Y, gray16);
  EXPECT_EQ(decode_png(tmp.path("gray16.png"), 2, 1, 1), (std::vector<std::uint8_t>{0xAB, 0x01}));

  const std::uint8_t palette[] = {200, 0, 0, 0, 0, 200};
  const std::uint8_t indices[] = {1, 0, 1};
  write_png_as(tmp.path("palette.png"), 3, 1, PNG_FORMAT_RGB_COLORMAP, indices, palette, 2);
  EXPECT_EQ(decode_png(tmp.path("palette.png"), 3, 1, 3),
            (std::vector<std::uint8_t>{0, 0, 200, 200, 0, 0, 0, 0, 200}));
}

TEST(Png, TruncatedFileIsAnErrorNamingIt) {
  TempDir tmp;
  const std::string path = tmp.path("cut.png");
  std::vector<std::uint8_t> noise(64 * 64);
  for (std::size_t i = 0; i < noise.size(); ++i) noise[i] = std::uint8_t((i * 2654435761u) >> 13);
  ASSERT_TRUE(host::write_png(path, make_view<const std::uint8_t>(noise.data(), 64, 64)).ok);
  fs::resize_file(path, fs::file_size(path) / 2);
  std::vector<std::uint8_t> out(noise.size());
  EXPECT_TRUE(fails_with(host::PngDecoder().decode(path, make_view(out.data(), 64, 64)), {"cut.png", "PNG"}));
  fs::resize_file(path, 20);  // inside the header chunk
  int w, h, c;
  EXPECT_TRUE(fails_with(host::PngDecoder().probe(path, w, h, c), {"cut.png"}));
  EXPECT_TRUE(fails_with(host::PngDecoder().probe(tmp.path("none.png"), w, h, c), {"none.png", "missing"}));
}

TEST(StereoLogReader, ReadsPngFramesWithADecoder) {
  TempDir tmp;
  const std::string dir = tmp.path("log");
  write_test_log(dir, 1, 3, false);
  for (const char* side : {"left", "right"}) {
    const auto pixels = test_image(0, std::strcmp(side, "left") == 0 ? 0 : 1, 3);
    ASSERT_TRUE(host::write_png(dir + "/" + side + "/000000.png", make_view(pixels.data(), kWidth, kHeight, 3)).ok);
    fs::remove(dir + "/" + side + "/000000.ppm");
  }
  const host::PngDecoder png;
  hal::StereoLogReader reader;
  ASSERT_TRUE(hal::StereoLogReader::open(dir, reader, &png).ok);
  std::vector<std::uint8_t> left(kWidth * kHeight * 3), right(left.size());
  ASSERT_TRUE(reader.read_frame(0, make_view(left.data(), kWidth, kHeight, 3), make_view(right.data(), kWidth, kHeight, 3)).ok);
  EXPECT_EQ(left, test_image(0, 0, 3));
  EXPECT_EQ(right, test_image(0, 1, 3));
}

TEST(KittiImport, ExcerptBecomesALogWithVehicleGroundTruth) {
  TempDir tmp;
  const std::string out = tmp.path("kitti-log");
  const Status s = host::import_kitti(kExcerpt, out);
  ASSERT_TRUE(s.ok) << s.message;
  hal::StereoLogReader reader;
  const Status o = hal::StereoLogReader::open(out, reader);  // PGM: no PNG decoder needed
  ASSERT_TRUE(o.ok) << o.message;
  ASSERT_EQ(reader.frame_count(), 51);
  EXPECT_EQ(reader.channels(), 1);
  const StereoCalib& calib = reader.calib();
  EXPECT_EQ(calib.width, 1226);
  EXPECT_EQ(calib.height, 370);
  EXPECT_NEAR(calib.baseline, 0.537, 1e-3);
  EXPECT_NEAR(calib.fx, 707.0912, 1e-9);
  EXPECT_NEAR(calib.cx, 601.8873, 1e-9);
  EXPECT_NEAR(calib.cy, 183.1104, 1e-9);
  EXPECT_TRUE(calib.T_vehicle_camera.linear().isApprox(camera_to_vehicle_axes()));
  EXPECT_NEAR(calib.T_vehicle_camera.translation().z(), -1.65, 1e-12);
  EXPECT_DOUBLE_EQ(reader.time(0), 0.0);
  EXPECT_NEAR(reader.time(50), 5.0, 1e-9);
  EXPECT_EQ(reader.meta().condition, "real");
  EXPECT_EQ(reader.meta().route, "kitti");
  EXPECT_EQ(reader.meta().source.rfind("kitti:/", 0), 0u) << reader.meta().source;

  ASSERT_TRUE(reader.has_ground_truth());
  EXPECT_TRUE(reader.ground_truth(0).matrix().isApprox(Eigen::Matrix4d::Identity(), 1e-6));
  // The excerpt drives about 60 m straight ahead: vehicle X grows, Y and Z stay small.
  const Eigen::Isometry3d& last = reader.ground_truth(50);
  EXPECT_GT(last.translation().x(), 55.0);
  EXPECT_LT(last.translation().x(), 65.0);
  EXPECT_LT(std::abs(last.translation().y()), 3.0);
  EXPECT_LT(std::abs(last.translation().z()), 3.0);
  EXPECT_LT(Eigen::AngleAxisd(last.linear()).angle(), 0.1);
  for (int k = 1; k <= 50; ++k)
    EXPECT_GT(reader.ground_truth(k).translation().x(), reader.ground_truth(k - 1).translation().x()) << k;

  std::vector<std::uint8_t> left(1226 * 370), right(left.size());
  ASSERT_TRUE(reader.read_frame(50, make_view(left.data(), 1226, 370), make_view(right.data(), 1226, 370)).ok);
  EXPECT_EQ(left, decode_png(kExcerpt + "/image_l/000050.png", 1226, 370, 1));
  EXPECT_EQ(right, decode_png(kExcerpt + "/image_r/000050.png", 1226, 370, 1));
}

// A two-frame sequence in KITTI's own layout: labelled calib.txt, image_0/image_1, times.txt.
void make_kitti_sequence(const std::string& dir) {
  fs::create_directories(dir + "/image_0");
  fs::create_directories(dir + "/image_1");
  write_text(dir + "/calib.txt",
             "P0: 20 0 12 0 0 20 8 0 0 0 1 0\n"
             "P1: 20 0 12 -10 0 20 8 0 0 0 1 0\n"
             "P2: 20 0 12 1 0 20 8 0 0 0 1 0\n"
             "Tr: 1 0 0 0 0 1 0 0 0 0 1 0\n");
  write_text(dir + "/times.txt", "1.000000e-01\n2.050000e-01\n");
  for (int k = 0; k < 2; ++k)
    for (const char* side : {"image_0", "image_1"}) {
      const auto pixels = test_image(k, side[6] - '0', 1);
      const std::string path = dir + "/" + side + "/00000" + std::to_string(k) + ".png";
      ASSERT_TRUE(host::write_png(path, make_view(pixels.data(), kWidth, kHeight)).ok);
    }
}

TEST(KittiImport, ReadsKittiOwnLayoutAndTimes) {
  TempDir tmp;
  const std::string kitti = tmp.path("seq"), out = tmp.path("log");
  make_kitti_sequence(kitti);
  const Status s = host::import_kitti(kitti, out);
  ASSERT_TRUE(s.ok) << s.message;
  hal::StereoLogReader reader;
  ASSERT_TRUE(hal::StereoLogReader::open(out, reader).ok);
  EXPECT_EQ(reader.frame_count(), 2);
  EXPECT_DOUBLE_EQ(reader.calib().baseline, 0.5);
  EXPECT_DOUBLE_EQ(reader.time(1), 0.205);
  EXPECT_FALSE(reader.has_ground_truth());

  // Bare lines, as in the excerpt: the first two are P0 and P1, a third must not replace P1.
  write_text(kitti + "/calib.txt",
             "20 0 12 0 0 20 8 0 0 0 1 0\n20 0 12 -8 0 20 8 0 0 0 1 0\n20 0 12 -30 0 20 8 0 0 0 1 0\n");
  ASSERT_TRUE(host::import_kitti(kitti, out).ok);
  ASSERT_TRUE(hal::StereoLogReader::open(out, reader).ok);
  EXPECT_DOUBLE_EQ(reader.calib().baseline, 0.4);
}

TEST(KittiImport, BadInputsNameTheirFile) {
  TempDir tmp;
  const std::string kitti = tmp.path("seq"), out = tmp.path("log");
  fs::create_directories(kitti);
  EXPECT_TRUE(fails_with(host::import_kitti(kitti, out), {"calib.txt", "missing"}));
  make_kitti_sequence(kitti);
  write_text(kitti + "/poses.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n");
  EXPECT_TRUE(fails_with(host::import_kitti(kitti, out), {"poses.txt", "1 poses for 2 frames"}));
  write_text(kitti + "/poses.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n2 0 0 0 0 1 0 0 0 0 1 0\n");
  EXPECT_TRUE(fails_with(host::import_kitti(kitti, out), {"poses.txt:2", "orthonormal"}));
  fs::remove(kitti + "/poses.txt");
  write_text(kitti + "/times.txt", "0.1\n");
  EXPECT_TRUE(fails_with(host::import_kitti(kitti, out), {"times.txt", "1 times for 2 frames"}));
  write_text(kitti + "/calib.txt", "P0: 20 0 12 0 0 20 8 0 0 0 1\n");
  EXPECT_TRUE(fails_with(host::import_kitti(kitti, out), {"calib.txt:1", "12 numbers"}));
  EXPECT_FALSE(fs::exists(out));
  EXPECT_TRUE(fails_with(host::import_kitti(tmp.path("nowhere"), out), {"nowhere", "missing"}));
}

}  // namespace
}  // namespace dub4
