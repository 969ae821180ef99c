// The stereo log on disk: round trips, atomic commit, and that every bad input names its file.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <vector>

#include "hal/log/pnm_io.h"
#include "hal/log/stereo_log.h"
#include "tests/hal/log_test_util.h"

namespace dub4 {
namespace {

namespace fs = std::filesystem;
using hal::Status;
using namespace test;

// Replaces the value of a top-level scalar `key:` line of a YAML file.
void set_yaml_scalar(const std::string& path, const std::string& key, const std::string& value) {
  std::string text = read_text(path);
  const auto at = text.find("\n" + key + ":");
  ASSERT_NE(at, std::string::npos) << key;
  const auto end = text.find('\n', at + 1);
  text.replace(at + 1, end - at - 1, key + ": " + value);
  write_text(path, text);
}

TEST(StereoLog, RoundTripRgbKeepsEverything) {
  TempDir tmp;
  const std::string dir = tmp.path("log");
  write_test_log(dir, 3, 3, true);
  EXPECT_TRUE(fs::exists(dir + "/left/000002.ppm"));

  hal::StereoLogReader reader;
  const Status s = hal::StereoLogReader::open(dir, reader);
  ASSERT_TRUE(s.ok) << s.message;
  const StereoCalib want = test_calib(), &got = reader.calib();
  EXPECT_EQ(got.width, want.width);
  EXPECT_EQ(got.height, want.height);
  EXPECT_EQ(got.fx, want.fx);
  EXPECT_EQ(got.fy, want.fy);
  EXPECT_EQ(got.cx, want.cx);
  EXPECT_EQ(got.cy, want.cy);
  EXPECT_EQ(got.baseline, want.baseline);
  EXPECT_TRUE(got.T_vehicle_camera.matrix().isApprox(want.T_vehicle_camera.matrix(), 1e-15));
  EXPECT_EQ(got.channel_wavelength_nm, want.channel_wavelength_nm);
  EXPECT_EQ(got.invariance_alpha, want.invariance_alpha);

  const hal::LogMeta wm = test_meta(), &gm = reader.meta();
  EXPECT_EQ(gm.condition, wm.condition);
  EXPECT_EQ(gm.seed, wm.seed);
  EXPECT_EQ(gm.world, wm.world);
  EXPECT_EQ(gm.route, wm.route);
  EXPECT_EQ(gm.source, wm.source);
  EXPECT_EQ(gm.params_hash, wm.params_hash);
  EXPECT_EQ(gm.lateral_s, wm.lateral_s);
  EXPECT_EQ(gm.lateral_offset, wm.lateral_offset);

  ASSERT_EQ(reader.frame_count(), 3);
  EXPECT_EQ(reader.channels(), 3);
  ASSERT_TRUE(reader.has_ground_truth());
  std::vector<std::uint8_t> left(kWidth * kHeight * 3), right(left.size());
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(reader.time(k), test_time(k), 1e-9);
    EXPECT_TRUE(reader.ground_truth(k).matrix().isApprox(test_pose(k).matrix(), 1e-9)) << k;
    const Status r = reader.read_frame(k, make_view(left.data(), kWidth, kHeight, 3),
                                       make_view(right.data(), kWidth, kHeight, 3));
    ASSERT_TRUE(r.ok) << r.message;
    EXPECT_EQ(left, test_image(k, 0, 3)) << k;
    EXPECT_EQ(right, test_image(k, 1, 3)) << k;
  }
}

TEST(StereoLog, RoundTripGrayWithoutGroundTruth) {
  TempDir tmp;
  const std::string dir = tmp.path("log");
  hal::LogMeta meta;  // defaults: empty strings and profile must survive too
  hal::StereoLogWriter writer;
  ASSERT_TRUE(writer.open(dir, test_calib(), meta, hal::FrameFormat::kPnm).ok);  // an old-format log
  ASSERT_TRUE(write_test_frames(writer, 2, 1, false).ok);
  ASSERT_TRUE(writer.commit().ok);
  EXPECT_TRUE(fs::exists(dir + "/right/000001.pgm"));
  EXPECT_FALSE(fs::exists(dir + "/groundtruth.txt"));

  hal::StereoLogReader reader;
  ASSERT_TRUE(hal::StereoLogReader::open(dir, reader).ok);
  EXPECT_EQ(reader.channels(), 1);
  EXPECT_FALSE(reader.has_ground_truth());
  EXPECT_EQ(reader.meta().route, "");
  EXPECT_EQ(reader.meta().condition, "unknown");
  EXPECT_TRUE(reader.meta().lateral_s.empty());
  std::vector<std::uint8_t> left(kWidth * kHeight), right(left.size());
  ASSERT_TRUE(reader.read_frame(1, make_view(left.data(), kWidth, kHeight), make_view(right.data(), kWidth, kHeight)).ok);
  EXPECT_EQ(left, test_image(1, 0, 1));
  EXPECT_EQ(right, test_image(1, 1, 1));
  // A gray log read into RGB buffers is the caller's mistake, not silent garbage.
  EXPECT_TRUE(fails_with(read_frame(dir, 0, 3), {"000000.pgm", "channels"}));
}

TEST(StereoLog, MissingCalibIsNamed) {
  TempDir tmp;
  const std::string dir = tmp.path("log");
  write_test_log(dir, 1, 3, false);
  fs::remove(dir + "/calib.yml");
  EXPECT_TRUE(fails_with(open_log(dir), {"calib.yml", "missing"}));
}

TEST(StereoLog, MalformedYamlIsAnErrorNotAnException) {
  TempDir tmp;
  const std::string dir = tmp.path("log");
  write_test_log(dir, 1, 3, false);
  write_text(dir + "/calib.yml", "%YAML:1.0\n---\nimage_width: [1, 2\n  K: {\n");
  EXPECT_TRUE(fails_with(open_log(dir), {"calib.yml"}));
  write_text(dir + "/calib.yml", "%YAML:1.0\n---\nimage_width: 24\n");
  EXPECT_TRUE(fails_with(open_log(dir), {"calib.yml", "image_height"}));
}

// Issue 14: inputs that made OpenCV's YAML reader throw std::length_error (16 bytes, SIGABRT), loop
// for ever (52 bytes) or overflow the stack (40 000 levels), as calib.yml and as meta.yml: each is
// an error naming the file and the line, at once.
TEST(StereoLog, Issue14YamlThatHungOrCrashedTheReaderIsRefused) {
  TempDir tmp;
  const std::string dir = tmp.path("log");
  write_test_log(dir, 1, 3, false);
  const std::string good_calib = read_text(dir + "/calib.yml"), good_meta = read_text(dir + "/meta.yml");
  const std::string cases[] = {
      "%YAML:1.\n a:d\n :",                                        // std::length_error
      "%YAML:1.0\n a:d\n :",                                       // the same with a valid header
      "%YAML:1.\n!!binary ., 15., 20., 25., 30., 35., 40. ]\n",    // the endless loop
      "%YAML:1.0\n!!binary ., 15., 20., 25., 30., 35., 40. ]\n",
      "%YAML:1.0\n---\na: " + std::string(40000, '[') + "\n",    // the stack overflow
      std::string("%YAML:1.0\n---\nimage_width: 24\0\n", 32),
  };
  const auto start = std::chrono::steady_clock::now();
  for (const char* file : {"/calib.yml", "/meta.yml"}) {
    for (const std::string& text : cases) {
      write_text(dir + file, text);
      const Status s = open_log(dir);
      EXPECT_TRUE(fails_with(s, {file + 1})) << text.substr(0, 60);
      EXPECT_TRUE(std::string(s.message).find("line ") != std::string::npos ||
                  std::string(s.message).find("not a YAML map") != std::string::npos)
          << s.message;
    }
    write_text(dir + "/calib.yml", good_calib);
    write_text(dir + "/meta.yml", good_meta);
    ASSERT_TRUE(open_log(dir).ok);
  }
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(60));  // native: 0.2 s; a hang never ends
  // From memory, as the fuzz targets call them.
  hal::LogCalib calib;
  hal::LogMeta meta;
  EXPECT_FALSE(hal::parse_calibration_text(cases[0], "mem", calib).ok);
  EXPECT_TRUE(hal::parse_calibration_text(good_calib, "mem", calib).ok);
  EXPECT_TRUE(hal::parse_meta_text(good_meta, "mem", meta).ok);
  EXPECT_TRUE(fails_with(hal::parse_meta_text(cases[4], "mem", meta), {"mem: malformed YAML", "nested deeper"}));
  // An oversized file is refused before it is parsed.
  write_text(dir + "/calib.yml", good_calib + std::string(std::size_t(5) << 20, '#'));
  EXPECT_TRUE(fails_with(open_log(dir), {"calib.yml", "larger than"}));
}

// Free text the writer quotes or escapes (':', '#', quotes, backslashes, tabs) reads back as written.
TEST(StereoLog, MetaTextRoundTripsThroughTheWriter) {
  TempDir tmp;
  const std::string dir = tmp.path("log");
  hal::LogMeta meta = test_meta();
  meta.source = "dub4-import kitti /data/a: b #1 \\x";
  meta.route = "r\t'q' [x] {y} - z";
  meta.condition = "caf\xc3\xa9";
  hal::StereoLogWriter writer;
  ASSERT_TRUE(writer.open(dir, test_calib(), meta).ok);
  ASSERT_TRUE(write_test_frames(writer, 1, 1, false).ok);
  ASSERT_TRUE(writer.commit().ok);
  hal::LogMeta back;
  const Status s = hal::read_meta(dir + "/meta.yml", back);
  ASSERT_TRUE(s.ok) << s.message;
  EXPECT_EQ(back.source, meta.source);
  EXPECT_EQ(back.route, meta.route);
  EXPECT_EQ(back.condition, meta.condition);
}

TEST(StereoLog, BadCalibValuesAreErrors) {
  TempDir tmp;
  const std::string dir = tmp.path("log"), calib = dir + "/calib.yml";
  write_test_log(dir, 1, 3, false);
  const std::string good = read_text(calib);
  ASSERT_TRUE(open_log(dir).ok);

  set_yaml_scalar(calib, "baseline", "-0.12");
  EXPECT_TRUE(fails_with(open_log(dir), {"calib.yml", "baseline"}));
  write_text(calib, good);
  // alpha of another camera: 0.30 is in (0, 1) but does not fit 465/535/610 nm.
  set_yaml_scalar(calib, "invariance_alpha", "0.30");
  EXPECT_TRUE(fails_with(open_log(dir), {"calib.yml", "invariance_alpha"}));
  write_text(calib, good);
  set_yaml_scalar(calib, "image_width", "25.5");
  EXPECT_TRUE(fails_with(open_log(dir), {"calib.yml", "image_width"}));
  write_text(calib, good);
  set_yaml_scalar(calib, "image_width", "32");  // valid calib, but the images are 24 wide
  EXPECT_TRUE(fails_with(open_log(dir), {"left/000000.ppm", "image is 24x16, calib says 32x16"}));
}

TEST(StereoLog, WriterRefusesInconsistentCalib) {
  TempDir tmp;
  StereoCalib calib = test_calib();
  calib.invariance_alpha = 0.46;  // the usual default, but not these wavelengths'
  hal::StereoLogWriter writer;
  EXPECT_TRUE(fails_with(writer.open(tmp.path("log"), calib, test_meta()), {"invariance_alpha"}));
  EXPECT_FALSE(fs::exists(tmp.path("log.partial")));
}

TEST(StereoLog, TruncatedImageIsNamed) {
  TempDir tmp;
  const std::string dir = tmp.path("log"), image = dir + "/right/000001.ppm";
  write_test_log(dir, 2, 3, false);
  const std::string header = "P6\n24 16\n255\n";
  fs::resize_file(image, header.size() + 1000);
  EXPECT_TRUE(fails_with(read_frame(dir, 1, 3), {"right/000001.ppm", "truncated", "1000 of 1152 pixel bytes"}));
  EXPECT_TRUE(read_frame(dir, 0, 3).ok);
}

TEST(StereoLog, WrongImageSizeIsNamed) {
  TempDir tmp;
  const std::string dir = tmp.path("log");
  write_test_log(dir, 3, 3, false);
  std::vector<std::uint8_t> small(8 * 6 * 3, 9);
  ASSERT_TRUE(hal::write_pnm(dir + "/left/000002.ppm", make_view<const std::uint8_t>(small.data(), 8, 6, 3)).ok);
  EXPECT_TRUE(fails_with(read_frame(dir, 2, 3), {"left/000002.ppm", "image is 8x6, calib says 24x16"}));
  ASSERT_TRUE(hal::write_pnm(dir + "/left/000000.ppm", make_view<const std::uint8_t>(small.data(), 8, 6, 3)).ok);
  EXPECT_TRUE(fails_with(open_log(dir), {"left/000000.ppm", "image is 8x6"}));
}

TEST(StereoLog, TimesMustMatchFramesAndIncrease) {
  TempDir tmp;
  const std::string dir = tmp.path("log"), times = dir + "/times.txt";
  write_test_log(dir, 3, 1, false);
  const std::string good = read_text(times);
  write_text(times, good + "101.0\n");
  EXPECT_TRUE(fails_with(open_log(dir), {"left/ has 3 frames, right/ 3, times.txt 4"}));
  write_text(times, "0.0\n0.2\n0.1\n");
  EXPECT_TRUE(fails_with(open_log(dir), {"times.txt:3", "not after"}));
  write_text(times, "0.0\n0.1 0.2\n0.3\n");
  EXPECT_TRUE(fails_with(open_log(dir), {"times.txt:2"}));
  write_text(times, good);
  EXPECT_TRUE(open_log(dir).ok);
}

TEST(StereoLog, GroundTruthMustMatchTimes) {
  TempDir tmp;
  const std::string dir = tmp.path("log"), gt = dir + "/groundtruth.txt";
  write_test_log(dir, 2, 1, true);
  std::string text = read_text(gt);
  ASSERT_TRUE(open_log(dir).ok);
  write_text(gt, "# t x y z qx qy qz qw\n100.0 0 0 0 0 0 0 1\n100.06 1 2 3 0 0 0 1\n");
  EXPECT_TRUE(fails_with(open_log(dir), {"groundtruth.txt:3", "does not match"}));
  write_text(gt, "100.0 0 0 0 0 0 0 1\n100.0501 1 2 3 0 0 1\n");
  EXPECT_TRUE(fails_with(open_log(dir), {"groundtruth.txt:2"}));
  write_text(gt, "100.0 0 0 0 0 0 0 1\n");
  EXPECT_TRUE(fails_with(open_log(dir), {"groundtruth.txt", "1 poses for 2 frames"}));
}

TEST(StereoLog, FramesMustBeContiguous) {
  TempDir tmp;
  const std::string dir = tmp.path("log");
  write_test_log(dir, 3, 3, false);
  fs::rename(dir + "/right/000001.ppm", dir + "/right/000003.ppm");
  EXPECT_TRUE(fails_with(open_log(dir), {"right", "frame 000001 is missing"}));
  fs::rename(dir + "/right/000003.ppm", dir + "/right/000001.ppm");
  write_text(dir + "/left/notes.txt", "stray");
  EXPECT_TRUE(fails_with(open_log(dir), {"left/notes.txt"}));
}

TEST(StereoLog, PngFramesNeedADecoder) {
  TempDir tmp;
  const std::string dir = tmp.path("log");
  write_test_log(dir, 1, 1, false);
  fs::rename(dir + "/left/000000.pgm", dir + "/left/000000.png");
  EXPECT_TRUE(fails_with(open_log(dir), {"left/000000.png", "PPM/PGM only"}));
}

}  // namespace
}  // namespace dub4
