// The lossless frame codec (core/image/lossless_codec.h): exact round trips on edge-case and random
// images of many shapes (both decoder paths: 16 stripes in SIMD lanes, and the per-stripe path for
// short images and leftover rows), determinism, and that truncated or corrupt input is an error,
// never a crash or a wrong image. The round trip on rendered frames is in tests/sim.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "core/common/crc32.h"
#include "core/common/splitmix64.h"
#include "core/image/lossless_codec.h"

namespace dub4 {
namespace {

using lossless::Error;

struct Image {
  int width = 0, height = 0, channels = 0;
  std::vector<std::uint8_t> pixels;
  Image(int w, int h, int c) : width(w), height(h), channels(c), pixels(std::size_t(w) * h * c) {}
  ImageU8 view() { return make_view(pixels.data(), width, height, channels); }
  ConstImageU8 cview() const { return make_view(pixels.data(), width, height, channels); }
};

std::vector<std::uint8_t> encode(const Image& im) {
  lossless::Encoder enc;
  std::vector<std::uint8_t> out(lossless::max_encoded_bytes(im.width, im.height, im.channels));
  std::size_t size = 0;
  EXPECT_EQ(enc.encode(im.cview(), out.data(), out.size(), size), Error::kNone);
  out.resize(size);
  return out;
}

Error decode(const std::vector<std::uint8_t>& data, Image& out) {
  lossless::Decoder dec(out.width, out.channels);
  return dec.decode(data.data(), data.size(), out.view());
}

void expect_round_trip(const Image& im, const char* what) {
  const std::vector<std::uint8_t> data = encode(im);
  Image back(im.width, im.height, im.channels);
  std::fill(back.pixels.begin(), back.pixels.end(), 0x5A);
  ASSERT_EQ(decode(data, back), Error::kNone) << what << " " << im.width << "x" << im.height << "x" << im.channels;
  EXPECT_TRUE(back.pixels == im.pixels) << what << " " << im.width << "x" << im.height << "x" << im.channels;
  lossless::Header h;
  ASSERT_EQ(lossless::read_header(data.data(), data.size(), h), Error::kNone);
  EXPECT_EQ(h.total_bytes(), data.size());
  EXPECT_LE(data.size(), lossless::max_encoded_bytes(im.width, im.height, im.channels));
}

// A smooth scene with sensor-like noise: what the codec is for.
Image noisy_scene(int w, int h, int c, std::uint64_t seed, double sigma) {
  Image im(w, h, c);
  SplitMix64 rng(seed);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int k = 0; k < c; ++k) {
        const double base = 128 + 60 * std::sin(0.05 * x + 0.3 * k) * std::cos(0.07 * y) + (x > w / 2 ? 30 : 0);
        const double u = (double(rng.next() >> 11) / 9007199254740992.0) + (double(rng.next() >> 11) / 9007199254740992.0);
        im.pixels[(std::size_t(y) * w + x) * c + k] = std::uint8_t(std::clamp(base + sigma * 2.45 * (u - 1), 0.0, 255.0));
      }
  return im;
}

TEST(LosslessCodec, EdgeCaseImagesRoundTrip) {
  for (int c : {1, 3}) {
    for (std::uint8_t v : {std::uint8_t(0), std::uint8_t(255)}) {  // all black, all white
      Image im(640, 480, c);
      std::fill(im.pixels.begin(), im.pixels.end(), v);
      expect_round_trip(im, v ? "white" : "black");
      // One code of one bit per sample at most, plus tables.
      EXPECT_LT(encode(im).size(), im.pixels.size() / 8 + 2000);
    }
    Image noise(333, 97, c);  // uniform noise: incompressible, every residual value occurs
    SplitMix64 rng(7);
    for (auto& p : noise.pixels) p = std::uint8_t(rng.next());
    expect_round_trip(noise, "noise");
    Image ramp(300, 40, c);  // wrap-around residuals: 255 next to 0
    for (std::size_t i = 0; i < ramp.pixels.size(); ++i) ramp.pixels[i] = std::uint8_t((i * 37) % 7 == 0 ? 255 : 0);
    expect_round_trip(ramp, "0/255 pattern");
  }
}

TEST(LosslessCodec, EveryShapeRoundTrips) {
  // Heights below 16 (one row per stripe, per-stripe path), multiples of 16 (all rows in SIMD
  // lanes), and others (leftover rows), widths from 1 (no left neighbour at all) up.
  const int widths[] = {1, 2, 3, 15, 16, 17, 64, 641};
  const int heights[] = {1, 2, 5, 15, 16, 17, 31, 32, 33, 50};
  std::uint64_t seed = 1;
  for (int c : {1, 3})
    for (int w : widths)
      for (int h : heights) {
        expect_round_trip(noisy_scene(w, h, c, seed++, 2.0), "noisy scene");
        if (HasFatalFailure()) return;
      }
}

TEST(LosslessCodec, NoisySceneCompressesAndBothPredictorsOccur) {
  // A sharp scene with little noise favours MED, a flat noisy one the mean; both must decode.
  bool seen[2] = {false, false};
  for (double sigma : {0.0, 0.5, 6.0}) {
    for (int c : {1, 3}) {
      Image im = noisy_scene(640, 480, c, 99, sigma);
      if (sigma == 6.0)
        for (auto& p : im.pixels) p = std::uint8_t(std::min(255, 100 + (p & 15)));  // flat plus noise
      const auto data = encode(im);
      lossless::Header h;
      ASSERT_EQ(lossless::read_header(data.data(), data.size(), h), Error::kNone);
      seen[int(h.predictor)] = true;
      expect_round_trip(im, "scene");
      EXPECT_LT(data.size(), im.pixels.size() * 3 / 5) << sigma;  // smooth plus noise: well under 8 bits
    }
  }
  EXPECT_TRUE(seen[0]) << "MED never chosen";
  EXPECT_TRUE(seen[1]) << "mean never chosen";
}

TEST(LosslessCodec, EncodingIsDeterministic) {
  const Image im = noisy_scene(200, 70, 3, 5, 1.5);
  EXPECT_EQ(encode(im), encode(im));
  lossless::Encoder reused;  // an encoder that has coded something else gives the same bytes
  std::vector<std::uint8_t> out(lossless::max_encoded_bytes(640, 480, 3));
  std::size_t size = 0;
  ASSERT_EQ(reused.encode(noisy_scene(640, 480, 3, 6, 3.0).cview(), out.data(), out.size(), size), Error::kNone);
  ASSERT_EQ(reused.encode(im.cview(), out.data(), out.size(), size), Error::kNone);
  out.resize(size);
  EXPECT_EQ(out, encode(im));
}

TEST(LosslessCodec, TruncatedOrTrailingDataIsAnError) {
  const Image im = noisy_scene(64, 40, 3, 11, 2.0);
  const auto data = encode(im);
  Image out(64, 40, 3);
  for (std::size_t cut : {std::size_t(0), std::size_t(10), lossless::kHeaderBytes, data.size() / 2, data.size() - 1}) {
    const std::vector<std::uint8_t> part(data.begin(), data.begin() + std::ptrdiff_t(cut));
    const Error e = decode(part, out);
    EXPECT_TRUE(e == Error::kTooShort || e == Error::kTruncated) << cut << ": " << lossless::error_text(e);
  }
  auto longer = data;
  longer.push_back(0);
  EXPECT_EQ(decode(longer, out), Error::kTrailing);
}

TEST(LosslessCodec, CorruptionIsCaughtNeverACrash) {
  const Image im = noisy_scene(96, 37, 3, 13, 2.0);
  const auto data = encode(im);
  Image out(96, 37, 3);
  SplitMix64 rng(3);
  for (int trial = 0; trial < 300; ++trial) {
    auto bad = data;
    const std::size_t at = std::size_t(rng.below(int(bad.size())));
    bad[at] ^= std::uint8_t(1u << rng.below(8));
    const Error e = decode(bad, out);
    EXPECT_NE(e, Error::kNone) << "flip at byte " << at;
  }
  // Corrupt data with a recomputed checksum (a bug, not a disk error) still decodes without reading
  // out of bounds, and any damage the streams show is reported. Stream sizes are at 32 + tables.
  auto forged = data;
  const std::size_t payload = forged.size() - lossless::kHeaderBytes;
  for (std::size_t k = lossless::kHeaderBytes + lossless::kContexts * 128 + 4 * lossless::kStreams; k < forged.size(); k += 7)
    forged[k] = std::uint8_t(forged[k] * 31 + 1);
  const std::uint32_t crc = crc32(forged.data() + lossless::kHeaderBytes, payload, crc32(forged.data(), 24));
  for (int k = 0; k < 4; ++k) forged[24 + k] = std::uint8_t(crc >> (8 * k));
  const Error e = decode(forged, out);
  EXPECT_TRUE(e == Error::kNone || e == Error::kBadStreams) << lossless::error_text(e);
}

TEST(LosslessCodec, WrongShapeOrCapacityIsAnError) {
  const Image im = noisy_scene(64, 40, 3, 17, 2.0);
  const auto data = encode(im);
  Image gray(64, 40, 1), narrow(63, 40, 3), short_(64, 39, 3);
  EXPECT_EQ(decode(data, gray), Error::kShapeMismatch);
  EXPECT_EQ(decode(data, narrow), Error::kShapeMismatch);
  EXPECT_EQ(decode(data, short_), Error::kShapeMismatch);
  lossless::Decoder small(32, 3);  // sized for narrower images
  Image out(64, 40, 3);
  EXPECT_EQ(small.decode(data.data(), data.size(), out.view()), Error::kCapacity);
  auto bad_magic = data;
  bad_magic[0] = 'X';
  EXPECT_EQ(decode(bad_magic, out), Error::kBadMagic);
  auto bad_version = data;
  bad_version[4] = 99;
  EXPECT_EQ(decode(bad_version, out), Error::kBadVersion);
  lossless::Encoder enc;  // output buffer below the bound
  std::vector<std::uint8_t> tiny(100);
  std::size_t size = 0;
  EXPECT_EQ(enc.encode(im.cview(), tiny.data(), tiny.size(), size), Error::kCapacity);
}

TEST(LosslessCodec, StridedImagesEncodeAndDecode) {
  const Image im = noisy_scene(50, 20, 3, 19, 2.0);
  std::vector<std::uint8_t> padded(std::size_t(64) * 3 * 20, 0xEE);
  for (int y = 0; y < 20; ++y) std::memcpy(&padded[std::size_t(y) * 64 * 3], &im.pixels[std::size_t(y) * 50 * 3], 150);
  const ConstImageU8 src{padded.data(), 50, 20, 3, 64 * 3};
  lossless::Encoder enc;
  std::vector<std::uint8_t> data(lossless::max_encoded_bytes(50, 20, 3));
  std::size_t size = 0;
  ASSERT_EQ(enc.encode(src, data.data(), data.size(), size), Error::kNone);
  data.resize(size);
  EXPECT_EQ(data, encode(im));
  std::vector<std::uint8_t> out(padded.size(), 0);
  const ImageU8 dst{out.data(), 50, 20, 3, 64 * 3};
  lossless::Decoder dec(50, 3);
  ASSERT_EQ(dec.decode(data.data(), data.size(), dst), Error::kNone);
  for (int y = 0; y < 20; ++y)
    EXPECT_EQ(0, std::memcmp(&out[std::size_t(y) * 64 * 3], &im.pixels[std::size_t(y) * 50 * 3], 150)) << y;
}

TEST(Crc32, MatchesTheStandardCheckValueAndTheBytewiseDefinition) {
  const char* check = "123456789";
  EXPECT_EQ(crc32(check, 9), 0xCBF43926u);
  SplitMix64 rng(23);
  std::vector<std::uint8_t> data(1000);
  for (auto& b : data) b = std::uint8_t(rng.next());
  for (std::size_t n : {std::size_t(0), std::size_t(1), std::size_t(7), std::size_t(8), std::size_t(9), std::size_t(1000)}) {
    std::uint32_t c = 0xFFFFFFFFu;  // bit at a time, from the polynomial
    for (std::size_t i = 0; i < n; ++i) {
      c ^= data[i];
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    }
    EXPECT_EQ(crc32(data.data(), n), ~c) << n;
    EXPECT_EQ(crc32(data.data() + n / 2, n - n / 2, crc32(data.data(), n / 2)), ~c) << n;  // chained
  }
}

}  // namespace
}  // namespace dub4
