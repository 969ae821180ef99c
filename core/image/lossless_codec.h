#pragma once
// Lossless 8-bit image codec for stereo logs (docs/LOG_FORMAT.md, "Compressed frames"): gray or
// interleaved RGB, byte-exact round trip, decoded on one core in well under the 1/16 s frame period.
//
// How it codes. The image is cut into kStripes horizontal stripes (one per row for images under
// kStripes rows), each predicted on its own, so that the decoder reconstructs row r of all 16
// stripes at once in the 16 lanes of a SIMD register (OpenCV universal intrinsics: SSE2, NEON, ...);
// the symbols of those rows are interleaved (row position major, stripe minor) into kStreams
// bitstreams, symbol j of a row group in stream j mod kStreams, decoded side by side.
// Every sample is predicted from its causal neighbours in the same channel, a = left, b = up,
// c = up-left: by MED (LOCO-I's median edge detector, min/max of a and b or a + b - c) or by the
// mean (a + b) / 2, whichever the encoder finds cheaper for the whole image (the mean suits noisy,
// flat images, MED sharp ones). The residual (x - prediction) mod 256 is folded to an unsigned
// symbol (0, -1, 1, -2, ... -> 0, 1, 2, 3, ...) and Huffman coded with one of kContexts tables,
// chosen by the local activity of the two rows above (|b-c| + |b-d| + |c-cc| + |b-bb|, d = up-right,
// bb and cc one row higher still). The context depends on decoded rows only, so the decoder
// computes a whole row of contexts before decoding it, and decoding a symbol never waits for the
// pixel to its left. Codes are canonical, at most kMaxCodeBits long, LSB-first, read through a
// 64-bit bit buffer. A CRC-32 over header and payload makes any corruption or truncation an error.
//
// Rendered and real camera images carry sensor noise, which no lossless coder removes: its entropy
// (about 2 bits per sample for the simulator's sensor in daylight) bounds the ratio from below.
//
// Pure: no files, no threads. Decoder allocates its scratch once, in its constructor.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/image/image_view.h"

namespace dub4::lossless {

constexpr int kStripes = 16;       // independent stripes (fewer for images under 16 rows)
constexpr int kStreams = 4;        // bitstreams per image
constexpr int kContexts = 12;      // Huffman tables per image
constexpr int kMaxCodeBits = 10;   // longest code; decode tables have 2^kMaxCodeBits entries (24 KB)
constexpr std::size_t kHeaderBytes = 32;
constexpr std::uint8_t kVersion = 1;

enum class Predictor : std::uint8_t { kMed = 0, kMean = 1 };

enum class Error {
  kNone = 0,
  kTooShort,      // fewer bytes than a header
  kBadMagic,      // not this format
  kBadVersion,    // a codec version this build does not read
  kBadHeader,     // impossible size, channels or predictor
  kTruncated,     // fewer bytes than the header announces
  kTrailing,      // more bytes than the header announces
  kChecksum,      // CRC mismatch: corrupt data
  kBadTables,     // code lengths that form no prefix code
  kBadStreams,    // stripe streams that do not add up, or decode to more or fewer bits than stored
  kShapeMismatch, // output buffer is not width x height x channels
  kCapacity,      // image larger than the decoder (or encoder output buffer) was sized for
};
const char* error_text(Error e);

struct Header {
  int width = 0, height = 0, channels = 0;
  Predictor predictor = Predictor::kMed;
  std::size_t payload_bytes = 0;  // after the kHeaderBytes header
  std::size_t total_bytes() const { return kHeaderBytes + payload_bytes; }
};

// Parses and checks the fixed header (the first kHeaderBytes bytes); no checksum, no pixels.
Error read_header(const std::uint8_t* data, std::size_t size, Header& out);

// The largest encoding of a width x height x channels image (every code kMaxCodeBits long).
std::size_t max_encoded_bytes(int width, int height, int channels);

// Encodes `image` (1 or 3 channels) into `out` (capacity `capacity`, at least max_encoded_bytes),
// setting `size`. Deterministic: the same pixels give the same bytes on every platform.
// Host-side: its working buffers grow to the largest image seen.
class Encoder {
 public:
  Error encode(ConstImageU8 image, std::uint8_t* out, std::size_t capacity, std::size_t& size);
  // Bits per sample the last encode spent (payload and header), for benchmarks.
  double last_bits_per_sample() const { return last_bits_per_sample_; }

 private:
  std::vector<std::uint8_t> ctx_, symbols_[2], streams_[kStreams];
  double last_bits_per_sample_ = 0;
};

// Decodes into caller-owned pixels without allocating. Not for concurrent use (one scratch).
class Decoder {
 public:
  // Images up to max_width x max_channels per row (any height) decode; larger ones are kCapacity.
  Decoder(int max_width, int max_channels);
  // `data` holds one whole encoded image (`size` bytes, exactly). `out` must match its header.
  Error decode(const std::uint8_t* data, std::size_t size, ImageU8 out);

 private:
  std::size_t row_capacity_;           // samples per row
  std::vector<std::uint16_t> tables_;  // kContexts x 2^kMaxCodeBits entries: residual | length << 8
  // Row r of every stripe, interleaved (sample i of stripe k at i * kStripes + k): the rows r-2,
  // r-1 and r, their contexts and residuals (ctx_ also serves the per-stripe path, unleaved).
  std::vector<std::uint8_t> rows_[3], ctx_, res_;
  std::vector<std::uint16_t> offs_;  // contexts as table offsets (SIMD path)
};

}  // namespace dub4::lossless
