// dub4-place's inputs: JPEG through libjpeg (tools/common/jpeg_io), image folders in name order, and
// stereo logs sampled by ground-truth distance (tools/place/image_sequence). Damaged or unexpected
// input is an error naming the file.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "tests/hal/log_test_util.h"
#include "tools/common/jpeg_io.h"
#include "tools/common/png_io.h"
#include "tools/place/image_sequence.h"

namespace dub4 {
namespace {

namespace fs = std::filesystem;
using hal::Status;
using test::fails_with;
using test::TempDir;

// A smooth pattern (JPEG keeps it within a few levels).
std::vector<std::uint8_t> pattern(int w, int h, int channels, int seed) {
  std::vector<std::uint8_t> px(std::size_t(w) * h * channels);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < channels; ++c)
        px[(std::size_t(y) * w + x) * channels + c] = std::uint8_t(40 + 2 * x + y + 30 * c + seed);
  return px;
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void spit(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out << bytes;
}

TEST(JpegIo, WritesAndReadsGrayAndRgb) {
  TempDir tmp;
  const host::JpegDecoder jpeg;
  for (int channels : {1, 3}) {
    const int w = 48, h = 32;
    const auto px = pattern(w, h, channels, 0);
    const std::string path = tmp.path("a" + std::to_string(channels) + ".jpg");
    const Status ws = host::write_jpeg(path, make_view(px.data(), w, h, channels), 95);
    ASSERT_TRUE(ws.ok) << ws.message;
    EXPECT_TRUE(jpeg.handles(path));
    int pw = 0, ph = 0, pc = 0;
    const Status ps = jpeg.probe(path, pw, ph, pc);
    ASSERT_TRUE(ps.ok) << ps.message;
    EXPECT_EQ(pw, w);
    EXPECT_EQ(ph, h);
    EXPECT_EQ(pc, channels);
    std::vector<std::uint8_t> back(px.size());
    const Status ds = jpeg.decode(path, make_view(back.data(), w, h, channels));
    ASSERT_TRUE(ds.ok) << ds.message;
    int worst = 0;
    for (std::size_t i = 0; i < px.size(); ++i) worst = std::max(worst, std::abs(int(back[i]) - int(px[i])));
    EXPECT_LE(worst, 6) << channels << " channels";
    // A buffer of the wrong shape is refused, not overrun.
    std::vector<std::uint8_t> small(std::size_t(w) * h);
    if (channels == 3) {
      EXPECT_TRUE(fails_with(jpeg.decode(path, make_view(small.data(), w, h, 1)), {path.c_str(), "buffer is"}));
    }
  }
  EXPECT_TRUE(jpeg.handles("X.JPEG"));
  EXPECT_FALSE(jpeg.handles("x.png"));
}

TEST(JpegIo, DamagedFilesAreErrorsNamingTheFile) {
  TempDir tmp;
  const host::JpegDecoder jpeg;
  const int w = 64, h = 48;
  const auto px = pattern(w, h, 3, 5);
  const std::string good = tmp.path("good.jpg");
  ASSERT_TRUE(host::write_jpeg(good, make_view(px.data(), w, h, 3)).ok);
  const std::string bytes = slurp(good);
  std::vector<std::uint8_t> out(px.size());
  const ImageU8 view = make_view(out.data(), w, h, 3);

  const std::string truncated = tmp.path("truncated.jpg");  // the header survives, the scan does not
  spit(truncated, bytes.substr(0, bytes.size() / 2));
  EXPECT_TRUE(fails_with(jpeg.decode(truncated, view), {"truncated.jpg", "JPEG"}));

  const std::string garbage = tmp.path("garbage.jpg");
  spit(garbage, "this is not a JPEG file at all, only text");
  int pw, ph, pc;
  EXPECT_TRUE(fails_with(jpeg.probe(garbage, pw, ph, pc), {"garbage.jpg", "JPEG"}));

  const std::string empty = tmp.path("empty.jpg");
  spit(empty, "");
  EXPECT_TRUE(fails_with(jpeg.probe(empty, pw, ph, pc), {"empty.jpg"}));

  EXPECT_TRUE(fails_with(jpeg.probe(tmp.path("missing.jpg"), pw, ph, pc), {"missing.jpg", "missing"}));
}

TEST(ImageSequence, FolderInNameOrderWithPngAndJpeg) {
  TempDir tmp;
  const std::string dir = tmp.path("seq");
  fs::create_directories(dir);
  const auto px = pattern(40, 30, 3, 1);
  const ConstImageU8 v = make_view<const std::uint8_t>(px.data(), 40, 30, 3);
  // Byte order of the names: "a10" < "a2" < "b".
  ASSERT_TRUE(host::write_png(dir + "/b.png", v).ok);
  ASSERT_TRUE(host::write_jpeg(dir + "/a2.jpeg", v).ok);
  ASSERT_TRUE(host::write_png(dir + "/a10.PNG", v).ok);
  spit(dir + "/.hidden", "skipped");
  place::ImageSequence seq;
  const Status s = place::ImageSequence::open(dir, 2, seq);
  ASSERT_TRUE(s.ok) << s.message;
  ASSERT_EQ(seq.size(), 3);
  EXPECT_FALSE(seq.from_log());
  EXPECT_EQ(fs::path(seq.name(0)).filename(), "a10.PNG");
  EXPECT_EQ(fs::path(seq.name(1)).filename(), "a2.jpeg");
  EXPECT_EQ(fs::path(seq.name(2)).filename(), "b.png");
  place::OwnedImage img;
  for (int i = 0; i < 3; ++i) {
    const Status r = seq.read(i, img);
    ASSERT_TRUE(r.ok) << r.message;
    EXPECT_EQ(img.width, 40);
    EXPECT_EQ(img.height, 30);
    EXPECT_EQ(img.channels, 3);
  }
  EXPECT_TRUE(fails_with(seq.read(3, img), {"no image 3"}));
}

TEST(ImageSequence, RefusesWhatIsNotAnImageFolder) {
  TempDir tmp;
  place::ImageSequence seq;
  EXPECT_TRUE(fails_with(place::ImageSequence::open(tmp.path("nothing"), 2, seq), {"nothing", "missing directory"}));
  const std::string empty = tmp.path("empty");
  fs::create_directories(empty);
  EXPECT_TRUE(fails_with(place::ImageSequence::open(empty, 2, seq), {"empty", "no images"}));
  const std::string mixed = tmp.path("mixed");
  fs::create_directories(mixed + "/sub");
  EXPECT_TRUE(fails_with(place::ImageSequence::open(mixed, 2, seq), {"sub", "not an image file"}));
  fs::remove(mixed + "/sub");
  spit(mixed + "/notes.txt", "x");
  EXPECT_TRUE(fails_with(place::ImageSequence::open(mixed, 2, seq), {"notes.txt", "not an image file"}));
  // A corrupt image is found when it is read, and named.
  const std::string bad = tmp.path("bad");
  fs::create_directories(bad);
  spit(bad + "/000.png", "\x89PNG\r\n\x1a\n but then nothing sensible");
  ASSERT_TRUE(place::ImageSequence::open(bad, 2, seq).ok);
  place::OwnedImage img;
  EXPECT_TRUE(fails_with(seq.read(0, img), {"000.png", "PNG"}));
}

// A log that drives 0.7 m per frame along x: with 2 m spacing, frames 0 (0 m), 3 (2.1 m), 6 (4.2 m),
// 9 (6.3 m), 12 (8.4 m) and 15 (10.5 m) of 16 (the first frame at or past each multiple of 2 m).
TEST(ImageSequence, LogSampledByGroundTruthDistance) {
  TempDir tmp;
  const std::string dir = tmp.path("log"), no_gt = tmp.path("log-without-gt");
  for (const std::string& d : {dir, no_gt}) {
    hal::StereoLogWriter writer;
    ASSERT_TRUE(writer.open(d, test::test_calib(), test::test_meta(), hal::FrameFormat::kCompressed).ok);
    for (int f = 0; f < 16; ++f) {
      const auto left = test::test_image(f, 0, 3), right = test::test_image(f, 1, 3);
      Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
      pose.translation() = Eigen::Vector3d(0.7 * f, 0, 0);
      const Status s = writer.write_frame(1.0 + 0.04 * f, make_view(left.data(), test::kWidth, test::kHeight, 3),
                                          make_view(right.data(), test::kWidth, test::kHeight, 3),
                                          d == dir ? &pose : nullptr);
      ASSERT_TRUE(s.ok) << s.message;
    }
    ASSERT_TRUE(writer.commit().ok);
  }
  EXPECT_TRUE(place::is_log_dir(dir));
  place::ImageSequence seq;
  Status s = place::ImageSequence::open(dir, 2, seq);
  ASSERT_TRUE(s.ok) << s.message;
  EXPECT_TRUE(seq.from_log());
  const std::vector<int> want = {0, 3, 6, 9, 12, 15};
  ASSERT_EQ(seq.size(), int(want.size()));
  for (int i = 0; i < seq.size(); ++i) {
    EXPECT_EQ(seq.log_frame(i), want[std::size_t(i)]);
    EXPECT_NEAR(seq.log_distance_m(i), 0.7 * want[std::size_t(i)], 1e-9);
  }
  // The image is the log's left image of that frame.
  place::OwnedImage img;
  ASSERT_TRUE(seq.read(2, img).ok);
  EXPECT_EQ(img.pixels, test::test_image(6, 0, 3));
  // Spacing 0: every frame. A log without ground truth cannot be sampled by distance.
  ASSERT_TRUE(place::ImageSequence::open(dir, 0, seq).ok);
  EXPECT_EQ(seq.size(), 16);
  EXPECT_TRUE(fails_with(place::ImageSequence::open(no_gt, 2, seq), {"log-without-gt", "groundtruth.txt", "--spacing 0"}));
  ASSERT_TRUE(place::ImageSequence::open(no_gt, 0, seq).ok);
  EXPECT_EQ(seq.size(), 16);
}

}  // namespace
}  // namespace dub4
