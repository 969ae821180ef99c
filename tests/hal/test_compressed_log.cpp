// Logs of compressed frames (log format 2, NNNNNN.d4i): the writer's default, exact round trips, and
// truncated, corrupt, wrong-size and foreign frame files as errors naming the file. Old logs
// (format 1: PPM/PGM, meta.yml without log_format) keep reading: tests/hal/test_stereo_log.cpp.
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <vector>

#include "hal/log/compressed_frame.h"
#include "hal/log/stereo_log.h"
#include "tests/hal/log_test_util.h"

namespace dub4 {
namespace {

namespace fs = std::filesystem;
using hal::FrameFormat;
using hal::Status;
using namespace test;

TEST(CompressedLog, WriterDefaultIsCompressedAndRoundTripsExactly) {
  for (int channels : {3, 1}) {
    TempDir tmp;
    const std::string dir = tmp.path("log");
    hal::StereoLogWriter writer;
    ASSERT_TRUE(writer.open(dir, test_calib(), test_meta()).ok);  // no format given: compressed
    ASSERT_TRUE(write_test_frames(writer, 3, channels, true).ok);
    ASSERT_TRUE(writer.commit().ok);
    EXPECT_TRUE(fs::exists(dir + "/left/000002.d4i"));
    EXPECT_FALSE(fs::exists(dir + "/left/000002.ppm"));
    EXPECT_NE(read_text(dir + "/meta.yml").find("log_format: 2"), std::string::npos);

    hal::StereoLogReader reader;
    const Status s = hal::StereoLogReader::open(dir, reader);
    ASSERT_TRUE(s.ok) << s.message;
    EXPECT_EQ(reader.meta().log_format, 2);
    EXPECT_EQ(reader.channels(), channels);
    ASSERT_EQ(reader.frame_count(), 3);
    std::vector<std::uint8_t> left(std::size_t(kWidth) * kHeight * channels), right(left.size());
    for (int k = 0; k < 3; ++k) {
      const Status r = reader.read_frame(k, make_view(left.data(), kWidth, kHeight, channels),
                                         make_view(right.data(), kWidth, kHeight, channels));
      ASSERT_TRUE(r.ok) << r.message;
      EXPECT_EQ(left, test_image(k, 0, channels)) << k;
      EXPECT_EQ(right, test_image(k, 1, channels)) << k;
    }
    EXPECT_TRUE(fails_with(read_frame(dir, 0, channels == 3 ? 1 : 3), {"000000.d4i", "channels"}));
  }
}

TEST(CompressedLog, OldFormatLogSaysSoAndStillReads) {
  TempDir tmp;
  const std::string dir = tmp.path("log");
  write_test_log(dir, 2, 3, false, FrameFormat::kPnm);
  EXPECT_TRUE(fs::exists(dir + "/left/000001.ppm"));
  hal::StereoLogReader reader;
  ASSERT_TRUE(hal::StereoLogReader::open(dir, reader).ok);
  EXPECT_EQ(reader.meta().log_format, 1);
  // Logs written before log_format existed have no such key: format 1.
  std::string meta = read_text(dir + "/meta.yml");
  const auto at = meta.find("log_format:");
  ASSERT_NE(at, std::string::npos);
  meta.erase(at, meta.find('\n', at) + 1 - at);
  write_text(dir + "/meta.yml", meta);
  ASSERT_TRUE(hal::StereoLogReader::open(dir, reader).ok);
  EXPECT_EQ(reader.meta().log_format, 1);
  EXPECT_TRUE(read_frame(dir, 1, 3).ok);
}

TEST(CompressedLog, NewerLogFormatIsRefused) {
  TempDir tmp;
  const std::string dir = tmp.path("log");
  write_test_log(dir, 1, 3, false, FrameFormat::kCompressed);
  std::string meta = read_text(dir + "/meta.yml");
  const auto at = meta.find("log_format: 2");
  ASSERT_NE(at, std::string::npos);
  meta.replace(at, 13, "log_format: 3");
  write_text(dir + "/meta.yml", meta);
  EXPECT_TRUE(fails_with(open_log(dir), {"meta.yml", "log_format 3 is newer"}));
  meta.replace(at, 13, "log_format: x");
  write_text(dir + "/meta.yml", meta);
  EXPECT_TRUE(fails_with(open_log(dir), {"meta.yml", "log_format"}));
}

TEST(CompressedLog, TruncatedFrameIsNamed) {
  TempDir tmp;
  const std::string dir = tmp.path("log"), image = dir + "/right/000001.d4i";
  write_test_log(dir, 2, 3, false, FrameFormat::kCompressed);
  const auto size = fs::file_size(image);
  fs::resize_file(image, size - 5);
  EXPECT_TRUE(fails_with(read_frame(dir, 1, 3), {"right/000001.d4i", "truncated", "of " }));
  fs::resize_file(image, 20);  // inside the header
  EXPECT_TRUE(fails_with(read_frame(dir, 1, 3), {"right/000001.d4i", "shorter than a compressed-frame header"}));
  fs::resize_file(image, 0);
  EXPECT_TRUE(fails_with(read_frame(dir, 1, 3), {"right/000001.d4i"}));
  EXPECT_TRUE(read_frame(dir, 0, 3).ok);
}

TEST(CompressedLog, CorruptFrameIsNamed) {
  TempDir tmp;
  const std::string dir = tmp.path("log"), image = dir + "/left/000001.d4i";
  write_test_log(dir, 2, 3, false, FrameFormat::kCompressed);
  const std::string good = read_text(image);
  for (std::size_t at : {good.size() - 1, good.size() / 2, std::size_t(40), std::size_t(9)}) {
    std::string bad = good;
    bad[at] = char(bad[at] ^ 0x10);
    write_text(image, bad);
    const Status s = read_frame(dir, 1, 3);
    EXPECT_TRUE(fails_with(s, {"left/000001.d4i"})) << at;
  }
  std::string bad = good;
  bad[good.size() / 2] = char(bad[good.size() / 2] ^ 1);
  write_text(image, bad);
  EXPECT_TRUE(fails_with(read_frame(dir, 1, 3), {"left/000001.d4i", "checksum mismatch"}));
  write_text(image, good + "x");  // trailing bytes
  EXPECT_TRUE(fails_with(read_frame(dir, 1, 3), {"left/000001.d4i", "after the frame"}));
  write_text(image, "P6\n24 16\n255\n" + std::string(1152, 'a'));  // a PPM under the .d4i name
  EXPECT_TRUE(fails_with(read_frame(dir, 1, 3), {"left/000001.d4i", "bad magic"}));
  write_text(image, good);
  EXPECT_TRUE(read_frame(dir, 1, 3).ok);
}

TEST(CompressedLog, WrongSizeFrameIsNamed) {
  TempDir tmp;
  const std::string dir = tmp.path("log");
  write_test_log(dir, 3, 3, false, FrameFormat::kCompressed);
  lossless::Encoder encoder;
  std::vector<std::uint8_t> scratch;
  std::vector<std::uint8_t> small(8 * 6 * 3, 9);
  ASSERT_TRUE(hal::write_compressed_frame(dir + "/left/000002.d4i", make_view<const std::uint8_t>(small.data(), 8, 6, 3),
                                          encoder, scratch).ok);
  EXPECT_TRUE(fails_with(read_frame(dir, 2, 3), {"left/000002.d4i", "image is 8x6, calib says 24x16"}));
  ASSERT_TRUE(hal::write_compressed_frame(dir + "/left/000000.d4i", make_view<const std::uint8_t>(small.data(), 8, 6, 3),
                                          encoder, scratch).ok);
  EXPECT_TRUE(fails_with(open_log(dir), {"left/000000.d4i", "image is 8x6"}));
  const auto first = test_image(0, 0, 3);
  ASSERT_TRUE(hal::write_compressed_frame(dir + "/left/000000.d4i", make_view(first.data(), kWidth, kHeight, 3), encoder,
                                          scratch).ok);
  ASSERT_TRUE(open_log(dir).ok);
  // A frame of the right size but gray, in an RGB log.
  const auto gray = test_image(1, 0, 1);
  ASSERT_TRUE(hal::write_compressed_frame(dir + "/right/000001.d4i", make_view(gray.data(), kWidth, kHeight, 1), encoder,
                                          scratch).ok);
  EXPECT_TRUE(fails_with(read_frame(dir, 1, 3), {"right/000001.d4i", "1 channels, expected 3"}));
  // A file far larger than any frame of the log's size is refused before it is read.
  const auto third = test_image(2, 0, 3);
  ASSERT_TRUE(hal::write_compressed_frame(dir + "/left/000002.d4i", make_view(third.data(), kWidth, kHeight, 3), encoder,
                                          scratch).ok);
  write_text(dir + "/right/000002.d4i", std::string(2 << 20, 'z'));
  EXPECT_TRUE(fails_with(read_frame(dir, 2, 3), {"right/000002.d4i", "more than any frame"}));
}

TEST(CompressedLog, FramesOfBothFormatsMixRead) {
  // A log whose frames were partly recompressed (e.g. by a conversion interrupted and resumed)
  // reads frame by frame by extension.
  TempDir tmp;
  const std::string dir = tmp.path("log");
  write_test_log(dir, 2, 3, false, FrameFormat::kPnm);
  lossless::Encoder encoder;
  std::vector<std::uint8_t> scratch;
  for (const char* side : {"left", "right"}) {
    const auto image = test_image(1, side[0] == 'l' ? 0 : 1, 3);
    ASSERT_TRUE(hal::write_compressed_frame(dir + "/" + side + "/000001.d4i", make_view(image.data(), kWidth, kHeight, 3),
                                            encoder, scratch).ok);
    fs::remove(dir + "/" + side + "/000001.ppm");
  }
  hal::StereoLogReader reader;
  ASSERT_TRUE(hal::StereoLogReader::open(dir, reader).ok);
  std::vector<std::uint8_t> left(kWidth * kHeight * 3), right(left.size());
  for (int k = 0; k < 2; ++k) {
    ASSERT_TRUE(reader.read_frame(k, make_view(left.data(), kWidth, kHeight, 3), make_view(right.data(), kWidth, kHeight, 3)).ok);
    EXPECT_EQ(left, test_image(k, 0, 3));
    EXPECT_EQ(right, test_image(k, 1, 3));
  }
}

}  // namespace
}  // namespace dub4
