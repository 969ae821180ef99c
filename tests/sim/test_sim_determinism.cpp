// Same parameters give a byte-identical log (compressed frames included: the codec is deterministic);
// a different traverse seed gives a different one. Rendered frames survive the lossless codec
// exactly, and a cache of old-format (PPM) logs is still read rather than rendered again.
#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>
#include <iterator>
#include <map>

#include "core/image/lossless_codec.h"
#include "hal/log/stereo_log.h"
#include "sim_test_util.h"
#include "tools/sim/render_log.h"

namespace fs = std::filesystem;
using namespace dub4::sim;

namespace {

std::map<std::string, std::string> read_tree(const std::string& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    std::ifstream in(e.path(), std::ios::binary);
    files[fs::relative(e.path(), dir).string()] =
        std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  return files;
}

RenderRequest small_request(const std::string& condition, std::uint64_t seed, const std::string& out) {
  RenderRequest r;
  r.condition = condition;
  r.length_m = 4;
  r.seed = seed;
  r.out_dir = out;
  return r;
}

}  // namespace

TEST(SimDeterminism, SameSeedGivesByteIdenticalLog) {
  for (const char* cond : {"sunny-morning", "rain", "night"}) {
    const std::string a = simtest::temp_dir(std::string("det_a_") + cond), b = simtest::temp_dir(std::string("det_b_") + cond);
    RenderResult ra, rb;
    ASSERT_TRUE(render_log(small_request(cond, 7, a), ra)) << cond;
    ASSERT_TRUE(render_log(small_request(cond, 7, b), rb)) << cond;
    ASSERT_GT(ra.frames, 3);
    const auto fa = read_tree(a), fb = read_tree(b);
    ASSERT_EQ(fa.size(), fb.size());
    ASSERT_GE(fa.size(), std::size_t(2 * ra.frames + 4));  // images, calib, meta, times, ground truth
    for (const auto& [name, bytes] : fa) {
      ASSERT_TRUE(fb.count(name)) << name;
      EXPECT_TRUE(bytes == fb.at(name)) << cond << ": " << name << " differs";
    }
    fs::remove_all(a);
    fs::remove_all(b);
  }
}

TEST(SimDeterminism, OtherSeedGivesOtherTraverseSameTown) {
  const std::string a = simtest::temp_dir("seed_a"), b = simtest::temp_dir("seed_b");
  RenderResult ra, rb;
  ASSERT_TRUE(render_log(small_request("overcast", 1, a), ra));
  ASSERT_TRUE(render_log(small_request("overcast", 2, b), rb));
  const auto fa = read_tree(a), fb = read_tree(b);
  EXPECT_NE(fa.at("left/000000.d4i"), fb.at("left/000000.d4i"));
  EXPECT_NE(fa.at("groundtruth.txt"), fb.at("groundtruth.txt"));
  EXPECT_EQ(fa.at("calib.yml"), fb.at("calib.yml"));
  fs::remove_all(a);
  fs::remove_all(b);
}

TEST(SimDeterminism, RenderedLogIsCachedByParameters) {
  const std::string a = simtest::temp_dir("cache");
  RenderResult r1, r2, r3;
  ASSERT_TRUE(render_log(small_request("overcast", 3, a), r1));
  EXPECT_FALSE(r1.cached);
  ASSERT_TRUE(render_log(small_request("overcast", 3, a), r2));
  EXPECT_TRUE(r2.cached);
  EXPECT_EQ(r2.frames, r1.frames);
  ASSERT_TRUE(render_log(small_request("fog", 3, a), r3));  // other parameters: rendered anew
  EXPECT_FALSE(r3.cached);
  fs::remove_all(a);
}

// Reads every frame of a log into memory (left then right per frame).
std::vector<std::vector<std::uint8_t>> read_frames(const std::string& dir) {
  dub4::hal::StereoLogReader reader;
  const dub4::hal::Status s = dub4::hal::StereoLogReader::open(dir, reader);
  EXPECT_TRUE(s.ok) << s.message;
  std::vector<std::vector<std::uint8_t>> frames;
  if (!s) return frames;
  const auto& c = reader.calib();
  for (int i = 0; i < reader.frame_count(); ++i) {
    std::vector<std::uint8_t> l(std::size_t(c.width) * c.height * reader.channels()), r(l.size());
    const auto st = reader.read_frame(i, dub4::make_view(l.data(), c.width, c.height, reader.channels()),
                                      dub4::make_view(r.data(), c.width, c.height, reader.channels()));
    EXPECT_TRUE(st.ok) << st.message;
    frames.push_back(std::move(l));
    frames.push_back(std::move(r));
  }
  return frames;
}

TEST(SimLogCodec, RenderedFramesRoundTripExactly) {
  // Straight from the renderer, under conditions that differ in noise, contrast and colour.
  for (const char* cond : {"overcast", "night", "fog", "sunny-morning"}) {
    const auto f = simtest::render_one(cond, 60, 5);
    const auto calib = default_rig_calib();
    for (const auto* image : {&f.left, &f.right}) {
      dub4::lossless::Encoder enc;
      std::vector<std::uint8_t> data(dub4::lossless::max_encoded_bytes(calib.width, calib.height, 3));
      std::size_t size = 0;
      ASSERT_EQ(enc.encode(dub4::make_view(image->data(), calib.width, calib.height, 3), data.data(), data.size(), size),
                dub4::lossless::Error::kNone);
      // Lossless on sensor noise: well below raw, but not below the noise's entropy (about 2 bits).
      EXPECT_LT(enc.last_bits_per_sample(), 4.5) << cond;
      EXPECT_GT(enc.last_bits_per_sample(), 1.0) << cond;
      std::vector<std::uint8_t> back(image->size(), 0);
      dub4::lossless::Decoder dec(calib.width, 3);
      ASSERT_EQ(dec.decode(data.data(), size, dub4::make_view(back.data(), calib.width, calib.height, 3)),
                dub4::lossless::Error::kNone);
      EXPECT_TRUE(back == *image) << cond;
    }
  }
}

TEST(SimLogCodec, RenderedLogReadsBackTheRenderedPixels) {
  // The log as render_log writes it (compressed) and the same frames written as PPM read the same.
  const std::string dir = simtest::temp_dir("codec_log"), ppm = simtest::temp_dir("codec_ppm");
  RenderResult r;
  ASSERT_TRUE(render_log(small_request("rain", 9, dir), r));
  ASSERT_TRUE(std::filesystem::exists(dir + "/left/000000.d4i"));
  const auto frames = read_frames(dir);
  ASSERT_EQ(frames.size(), std::size_t(2 * r.frames));
  dub4::hal::StereoLogReader reader;
  ASSERT_TRUE(dub4::hal::StereoLogReader::open(dir, reader));
  dub4::hal::StereoLogWriter writer;
  const auto& c = reader.calib();
  ASSERT_TRUE(writer.open(ppm, c, reader.meta(), dub4::hal::FrameFormat::kPnm));
  for (int i = 0; i < reader.frame_count(); ++i)
    ASSERT_TRUE(writer.write_frame(reader.time(i), dub4::make_view(frames[2 * i].data(), c.width, c.height, 3),
                                   dub4::make_view(frames[2 * i + 1].data(), c.width, c.height, 3),
                                   &reader.ground_truth(i)));
  ASSERT_TRUE(writer.commit());
  EXPECT_TRUE(read_frames(ppm) == frames);
  // The PPM log is 3 to 4 times the size of the compressed one.
  std::uintmax_t bytes[2] = {0, 0};
  for (int k = 0; k < 2; ++k)
    for (const auto& e : fs::recursive_directory_iterator(k == 0 ? dir : ppm))
      if (e.is_regular_file()) bytes[k] += e.file_size();
  EXPECT_LT(bytes[0] * 2, bytes[1]);
  fs::remove_all(dir);
  fs::remove_all(ppm);
}

TEST(SimLogCodec, OldFormatCacheIsStillRead) {
  // A render cache (dub4 demo's .cache/demo) from before compressed frames: the same parameters in
  // meta.yml, PPM frames. render_log reuses it as it is; reading it gives the pixels it had.
  const std::string dir = simtest::temp_dir("old_cache"), fresh = simtest::temp_dir("old_cache_fresh");
  RenderResult r;
  ASSERT_TRUE(render_log(small_request("night", 4, fresh), r));
  const auto frames = read_frames(fresh);
  dub4::hal::StereoLogReader reader;
  ASSERT_TRUE(dub4::hal::StereoLogReader::open(fresh, reader));
  const auto& c = reader.calib();
  dub4::hal::StereoLogWriter writer;
  ASSERT_TRUE(writer.open(dir, c, reader.meta(), dub4::hal::FrameFormat::kPnm));
  for (int i = 0; i < reader.frame_count(); ++i)
    ASSERT_TRUE(writer.write_frame(reader.time(i), dub4::make_view(frames[2 * i].data(), c.width, c.height, 3),
                                   dub4::make_view(frames[2 * i + 1].data(), c.width, c.height, 3),
                                   &reader.ground_truth(i)));
  ASSERT_TRUE(writer.commit());
  // Like a log written before log_format existed.
  std::string meta = read_tree(dir).at("meta.yml");
  const auto at = meta.find("log_format:");
  ASSERT_NE(at, std::string::npos);
  meta.erase(at, meta.find('\n', at) + 1 - at);
  std::ofstream(dir + "/meta.yml", std::ios::binary) << meta;
  RenderResult again;
  ASSERT_TRUE(render_log(small_request("night", 4, dir), again));
  EXPECT_TRUE(again.cached);
  EXPECT_EQ(again.frames, r.frames);
  EXPECT_TRUE(std::filesystem::exists(dir + "/left/000000.ppm"));
  EXPECT_TRUE(read_frames(dir) == frames);
  fs::remove_all(dir);
  fs::remove_all(fresh);
}
