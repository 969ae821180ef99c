// The writer never leaves a half log under the final name; PGM/PPM headers; no heap per frame read.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <new>
#include <vector>

#include "hal/log/pnm_io.h"
#include "hal/log/stereo_log.h"
#include "tests/hal/log_test_util.h"

// Counts every operator new in this test binary, to prove read_frame does not allocate. Not inlined:
// GCC would otherwise see malloc'd memory reach free via delete and warn about a mismatch.
static std::atomic<long> g_allocations{0};
[[gnu::noinline]] void* operator new(std::size_t size) {
  ++g_allocations;
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
[[gnu::noinline]] void operator delete(void* p) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete(void* p, std::size_t) noexcept { std::free(p); }
// The nothrow forms too (std::stable_sort's temporary buffer): counted, and paired with free for ASan.
[[gnu::noinline]] void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  ++g_allocations;
  return std::malloc(size ? size : 1);
}
[[gnu::noinline]] void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }

namespace dub4 {
namespace {

namespace fs = std::filesystem;
using hal::Status;
using namespace test;

int frame_count(const std::string& dir) {
  hal::StereoLogReader reader;
  const Status s = hal::StereoLogReader::open(dir, reader);
  return s ? reader.frame_count() : -1;
}

TEST(StereoLogWriter, BadFrameAbortsAndLeavesNothing) {
  TempDir tmp;
  const std::string dir = tmp.path("log");
  hal::StereoLogWriter writer;
  ASSERT_TRUE(writer.open(dir, test_calib(), test_meta()).ok);
  ASSERT_TRUE(write_test_frames(writer, 1, 3, false).ok);
  std::vector<std::uint8_t> small(8 * 6 * 3);
  const ConstImageU8 view = make_view<const std::uint8_t>(small.data(), 8, 6, 3);
  EXPECT_TRUE(fails_with(writer.write_frame(200.0, view, view), {"image is 8x6, calib says 24x16"}));
  EXPECT_FALSE(fs::exists(dir));
  EXPECT_FALSE(fs::exists(dir + ".partial"));
  EXPECT_TRUE(fails_with(writer.commit(), {"not open"}));
  EXPECT_FALSE(fs::exists(dir));
}

TEST(StereoLogWriter, IoErrorNamesTheFileAndLeavesNothing) {
  TempDir tmp;
  const std::string dir = tmp.path("log");
  hal::StereoLogWriter writer;
  ASSERT_TRUE(writer.open(dir, test_calib(), test_meta()).ok);
  // A directory where the image file must go makes fopen fail, as a read-only or broken disk would.
  fs::create_directories(dir + ".partial/right/000000.d4i");
  EXPECT_TRUE(fails_with(write_test_frames(writer, 1, 3, false), {"right/000000.d4i"}));
  EXPECT_FALSE(fs::exists(dir));
  EXPECT_FALSE(fs::exists(dir + ".partial"));
}

TEST(StereoLogWriter, GroundTruthMustBeAllOrNone) {
  TempDir tmp;
  const std::string dir = tmp.path("log");
  hal::StereoLogWriter writer;
  ASSERT_TRUE(writer.open(dir, test_calib(), test_meta()).ok);
  ASSERT_TRUE(write_test_frames(writer, 2, 1, true).ok);
  const auto image = test_image(2, 0, 1);
  const ConstImageU8 view = make_view(image.data(), kWidth, kHeight);
  ASSERT_TRUE(writer.write_frame(test_time(2), view, view, nullptr).ok);
  EXPECT_TRUE(fails_with(writer.commit(), {"2 of 3 frames had ground truth"}));
  EXPECT_FALSE(fs::exists(dir));
  EXPECT_FALSE(fs::exists(dir + ".partial"));
}

TEST(StereoLogWriter, CommitReplacesAnExistingLog) {
  TempDir tmp;
  const std::string dir = tmp.path("log");
  write_test_log(dir, 2, 3, false);
  write_test_log(dir, 3, 3, true);
  EXPECT_EQ(frame_count(dir), 3);
  EXPECT_TRUE(fs::exists(dir + "/groundtruth.txt"));
  EXPECT_FALSE(fs::exists(dir + ".old"));
  EXPECT_FALSE(fs::exists(dir + ".partial"));
}

TEST(StereoLogWriter, AbortedOrFailedWriterKeepsTheOldLog) {
  TempDir tmp;
  const std::string dir = tmp.path("log");
  write_test_log(dir, 2, 3, false);
  {
    hal::StereoLogWriter writer;  // destroyed without commit, as when the program is interrupted
    ASSERT_TRUE(writer.open(dir, test_calib(), test_meta()).ok);
    ASSERT_TRUE(write_test_frames(writer, 3, 3, false).ok);
    EXPECT_TRUE(fs::exists(dir + ".partial/left/000002.d4i"));  // the default format
  }
  EXPECT_FALSE(fs::exists(dir + ".partial"));
  EXPECT_EQ(frame_count(dir), 2);
  {
    hal::StereoLogWriter writer;
    ASSERT_TRUE(writer.open(dir, test_calib(), test_meta()).ok);
    ASSERT_TRUE(write_test_frames(writer, 1, 1, true).ok);
    const auto image = test_image(1, 0, 3);  // RGB after gray: an error
    const ConstImageU8 view = make_view(image.data(), kWidth, kHeight, 3);
    EXPECT_FALSE(writer.write_frame(test_time(1), view, view).ok);
  }
  EXPECT_EQ(frame_count(dir), 2);
  EXPECT_FALSE(fs::exists(dir + ".partial"));
  EXPECT_TRUE(read_frame(dir, 1, 3).ok);
}

TEST(StereoLogWriter, StalePartialIsReplaced) {
  TempDir tmp;
  const std::string dir = tmp.path("log");
  fs::create_directories(dir + ".partial/left");
  write_text(dir + ".partial/left/999999.ppm", "left over from a crash");
  write_test_log(dir, 1, 1, false);
  EXPECT_EQ(frame_count(dir), 1);
  EXPECT_FALSE(fs::exists(dir + "/left/999999.ppm"));
}

TEST(StereoLogWriter, AddedFileIsPublishedWithTheLogAndOwnNamesAreRefused) {
  TempDir tmp;
  const std::string dir = tmp.path("log");
  hal::StereoLogWriter writer;
  ASSERT_TRUE(writer.open(dir, test_calib(), test_meta()).ok);
  ASSERT_TRUE(write_test_frames(writer, 2, 1, true).ok);
  ASSERT_TRUE(writer.add_file("route.txt", "street 1 + 0 10\n").ok);
  EXPECT_FALSE(fs::exists(dir + "/route.txt"));  // not before the commit
  ASSERT_TRUE(writer.commit().ok);
  std::ifstream in(dir + "/route.txt");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, "street 1 + 0 10\n");
  EXPECT_EQ(frame_count(dir), 2);  // the reader takes the extra file in its stride
  for (const char* bad : {"meta.yml", "groundtruth.txt", "left", "../route.txt", "sub/route.txt", ".hidden", ""}) {
    hal::StereoLogWriter w;
    ASSERT_TRUE(w.open(tmp.path("other"), test_calib(), test_meta()).ok);
    EXPECT_TRUE(fails_with(w.add_file(bad, "x"), {"cannot be added"})) << bad;
    EXPECT_FALSE(fs::exists(tmp.path("other") + ".partial")) << bad;
  }
}

TEST(Pnm, HeaderWithCommentsIsRead) {
  TempDir tmp;
  const std::string path = tmp.path("hand.pgm");
  write_text(path, std::string("P5\n# written by hand\n3 # width\n2\n255\n") + "abcdef");
  int width = 0, height = 0, channels = 0;
  ASSERT_TRUE(hal::probe_pnm(path, width, height, channels).ok);
  EXPECT_EQ(width, 3);
  EXPECT_EQ(height, 2);
  EXPECT_EQ(channels, 1);
  hal::PnmFile file;
  ASSERT_TRUE(file.open(path.c_str()).ok);
  std::uint8_t pixels[6] = {};
  ASSERT_TRUE(file.read_pixels(make_view(pixels, 3, 2)).ok);
  EXPECT_EQ(std::string(pixels, pixels + 6), "abcdef");
}

TEST(Pnm, UnsupportedFilesAreNamed) {
  TempDir tmp;
  int w, h, c;
  write_text(tmp.path("ascii.pgm"), "P2\n2 1\n255\n0 1\n");
  EXPECT_TRUE(fails_with(hal::probe_pnm(tmp.path("ascii.pgm"), w, h, c), {"ascii.pgm", "P5/P6"}));
  write_text(tmp.path("deep.pgm"), "P5\n2 1\n65535\n\1\2\3\4");
  EXPECT_TRUE(fails_with(hal::probe_pnm(tmp.path("deep.pgm"), w, h, c), {"deep.pgm", "maxval is 65535"}));
  EXPECT_TRUE(fails_with(hal::probe_pnm(tmp.path("absent.ppm"), w, h, c), {"absent.ppm", "missing"}));
}

TEST(StereoLogReader, ReadFrameDoesNotAllocate) {
  for (const hal::FrameFormat format : {hal::FrameFormat::kPnm, hal::FrameFormat::kCompressed}) {
    TempDir tmp;
    const std::string dir = tmp.path("log");
    write_test_log(dir, 2, 3, false, format);
    hal::StereoLogReader reader;
    ASSERT_TRUE(hal::StereoLogReader::open(dir, reader).ok);
    std::vector<std::uint8_t> left(kWidth * kHeight * 3), right(left.size());
    const ImageU8 lv = make_view(left.data(), kWidth, kHeight, 3), rv = make_view(right.data(), kWidth, kHeight, 3);
    const long before = g_allocations.load();
    const bool ok = reader.read_frame(1, lv, rv).ok;
    const bool out_of_range_fails = !reader.read_frame(5, lv, rv).ok;
    const long after = g_allocations.load();
    EXPECT_TRUE(ok);
    EXPECT_TRUE(out_of_range_fails);
    EXPECT_EQ(after, before) << (format == hal::FrameFormat::kPnm ? "PPM" : "d4i");
    EXPECT_EQ(left, test_image(1, 0, 3));
    EXPECT_EQ(right, test_image(1, 1, 3));
    // The counter works: a vector allocates.
    std::vector<int> probe(10);
    EXPECT_GT(g_allocations.load(), after);
  }
}

}  // namespace
}  // namespace dub4
