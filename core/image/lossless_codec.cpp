#include "core/image/lossless_codec.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>

#include <opencv2/core/hal/intrin.hpp>

#include "core/common/crc32.h"

namespace dub4::lossless {
namespace {

// Header (little-endian):  0 magic "D4LI" | 4 version | 5 channels | 6 predictor | 7 stripes |
// 8 width u32 | 12 height u32 | 16 payload bytes u32 | 20 zero u32 | 24 CRC-32 of bytes 0..23 and
// the payload u32 | 28 zero u32.   Payload: kContexts x 128 bytes of code lengths (two 4-bit
// lengths per byte, symbol 2j in the low nibble) | kStreams x u32 stream bytes | the streams.
// Stripe k holds rows [k H / S, (k + 1) H / S), S = min(kStripes, H). Row group r is row r of every
// stripe that has one; its symbols go in order (sample i, then stripe k), symbol j of the group
// into stream j mod kStreams.
constexpr std::uint8_t kMagic[4] = {'D', '4', 'L', 'I'};
constexpr std::size_t kTableBytes = std::size_t(kContexts) * 128;
constexpr int kTableSize = 1 << kMaxCodeBits;
constexpr std::uint32_t kCodeMask = kTableSize - 1;
// Codes decoded from one 8-byte load, of which 56 bits are used (at least 57 are valid after the
// shift by pos % 8).
constexpr int kPerRefill = 56 / kMaxCodeBits;
// Activity thresholds: the context is how many of them the activity reaches (0 .. kContexts - 1).
constexpr std::array<int, kContexts - 1> kThresholds = {1, 2, 4, 6, 9, 13, 19, 28, 42, 64, 96};
constexpr int kFirstRowContext = kContexts - 1;  // rows with nothing above them

constexpr std::array<std::uint8_t, 256> make_context_lut() {
  std::array<std::uint8_t, 256> lut{};
  for (int a = 0; a < 256; ++a) {
    int c = 0;
    for (int t : kThresholds) c += a >= t;
    lut[std::size_t(a)] = std::uint8_t(c);
  }
  return lut;
}
constexpr std::array<std::uint8_t, 256> kContextLut = make_context_lut();

void put_u32(std::uint8_t* p, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) p[k] = std::uint8_t(v >> (8 * k));
}
std::uint32_t get_u32(const std::uint8_t* p) {
  return std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 | std::uint32_t(p[3]) << 24;
}
std::uint64_t load_le64(const std::uint8_t* p) {
  std::uint64_t v;
  std::memcpy(&v, p, 8);
  if constexpr (std::endian::native == std::endian::big) v = __builtin_bswap64(v);
  return v;
}

int stripe_count(int height) { return std::min(kStripes, height); }
int stripe_begin(int k, int height) { return int(std::int64_t(k) * height / stripe_count(height)); }

std::uint32_t frame_crc(const std::uint8_t* data, std::size_t payload_bytes) {
  return crc32(data + kHeaderBytes, payload_bytes, crc32(data, 24));
}

// (x - prediction) mod 256 folded to 0, -1, 1, -2, 2, ... -> 0, 1, 2, 3, 4, ...
std::uint8_t fold(std::uint8_t residual) {
  const int r = std::int8_t(residual);
  return std::uint8_t(r >= 0 ? 2 * r : -2 * r - 1);
}
std::uint8_t unfold(int symbol) { return std::uint8_t((symbol >> 1) ^ -(symbol & 1)); }

// The context of every sample of a row, from the two rows above it (`up2` null: only one above;
// `up` null: none). Same channel neighbours: b up, c up-left, d up-right, bb and cc one row higher.
void context_row(const std::uint8_t* up, const std::uint8_t* up2, int width, int channels, std::uint8_t* ctx) {
  const int n = width * channels;
  if (!up) {
    std::fill(ctx, ctx + n, std::uint8_t(kFirstRowContext));
    return;
  }
  if (!up2) up2 = up;
  const int C = channels;
  auto activity = [&](int i, int ic, int id) {
    const int b = up[i], c = up[ic], d = up[id], bb = up2[i], cc = up2[ic];
    return std::min(255, std::abs(b - c) + std::abs(b - d) + std::abs(c - cc) + std::abs(b - bb));
  };
  for (int i = 0; i < C; ++i) ctx[i] = std::uint8_t(activity(i, i, width > 1 ? i + C : i));  // x = 0: c = b
  // Interior: auto-vectorised (no table lookup in this loop).
  for (int i = C; i < n - C; ++i) {
    const int b = up[i], c = up[i - C], d = up[i + C], bb = up2[i], cc = up2[i - C];
    ctx[i] = std::uint8_t(std::min(255, std::abs(b - c) + std::abs(b - d) + std::abs(c - cc) + std::abs(b - bb)));
  }
  if (width > 1)
    for (int i = n - C; i < n; ++i) ctx[i] = std::uint8_t(activity(i, i - C, i));  // x = W-1: d = b
  for (int i = 0; i < n; ++i) ctx[i] = kContextLut[ctx[i]];
}

// median(a, b, a + b - c) = clamp(a + b - c, min(a, b), max(a, b)), in arithmetic rather than branches:
// on noisy images the comparisons are unpredictable, and a mispredicted branch per pixel costs more
// than the whole decode of it.
inline std::uint8_t predict_med(int a, int b, int c) {
  const int d = a - b, m = d >> 31;  // m: all ones if a < b
  const int lo = b + (d & m), hi = a - (d & m);
  int g = a + b - c;
  int t = g - lo;
  g = lo + (t & ~(t >> 31));  // max(g, lo)
  t = g - hi;
  g = hi + (t & (t >> 31));   // min(g, hi)
  return std::uint8_t(g);
}
inline std::uint8_t predict_mean(int a, int b) { return std::uint8_t((a + b) >> 1); }

// Symbols of one row (encoder side), from the original pixels.
void symbol_row(const std::uint8_t* row, const std::uint8_t* up, int width, int channels, Predictor p,
                std::uint8_t* sym) {
  const int n = width * channels, C = channels;
  if (!up) {
    for (int i = 0; i < C; ++i) sym[i] = fold(row[i]);
    for (int i = C; i < n; ++i) sym[i] = fold(std::uint8_t(row[i] - row[i - C]));
    return;
  }
  for (int i = 0; i < C; ++i) sym[i] = fold(std::uint8_t(row[i] - up[i]));
  if (p == Predictor::kMed)
    for (int i = C; i < n; ++i) sym[i] = fold(std::uint8_t(row[i] - predict_med(row[i - C], up[i], up[i - C])));
  else
    for (int i = C; i < n; ++i) sym[i] = fold(std::uint8_t(row[i] - predict_mean(row[i - C], up[i])));
}

// Huffman code lengths of at most `max_bits`, deterministic (ties broken by symbol). Frequencies are
// halved (keeping every used symbol) until the tree is shallow enough.
void huffman_lengths(const std::uint32_t* freq_in, int max_bits, std::uint8_t* len) {
  std::array<std::uint64_t, 256> freq{};
  int used = 0;
  for (int s = 0; s < 256; ++s) {
    freq[std::size_t(s)] = freq_in[s];
    len[s] = 0;
    used += freq_in[s] > 0;
  }
  if (used == 0) return;
  if (used == 1) {
    for (int s = 0; s < 256; ++s)
      if (freq[std::size_t(s)]) len[s] = 1;
    return;
  }
  for (;;) {
    std::array<int, 256> leaves{};
    int m = 0;
    for (int s = 0; s < 256; ++s)
      if (freq[std::size_t(s)]) leaves[std::size_t(m++)] = s;
    std::stable_sort(leaves.begin(), leaves.begin() + m,
                     [&](int x, int y) { return freq[std::size_t(x)] < freq[std::size_t(y)]; });
    // Two-queue Huffman: leaves in order, internal nodes appended in nondecreasing weight.
    std::array<std::uint64_t, 512> weight{};
    std::array<int, 512> parent{};
    for (int k = 0; k < m; ++k) weight[std::size_t(k)] = freq[std::size_t(leaves[std::size_t(k)])];
    int next_leaf = 0, next_node = m, nodes = m;
    auto pop = [&]() {
      if (next_leaf < m && (next_node >= nodes || weight[std::size_t(next_leaf)] <= weight[std::size_t(next_node)]))
        return next_leaf++;
      return next_node++;
    };
    while (nodes < 2 * m - 1) {
      const int x = pop(), y = pop();
      weight[std::size_t(nodes)] = weight[std::size_t(x)] + weight[std::size_t(y)];
      parent[std::size_t(x)] = parent[std::size_t(y)] = nodes;
      ++nodes;
    }
    std::array<int, 512> depth{};
    depth[std::size_t(nodes - 1)] = 0;
    int deepest = 0;
    for (int k = nodes - 2; k >= 0; --k) {
      depth[std::size_t(k)] = depth[std::size_t(parent[std::size_t(k)])] + 1;
      if (k < m) deepest = std::max(deepest, depth[std::size_t(k)]);
    }
    if (deepest <= max_bits) {
      for (int k = 0; k < m; ++k) len[leaves[std::size_t(k)]] = std::uint8_t(depth[std::size_t(k)]);
      return;
    }
    for (auto& f : freq)
      if (f) f = (f + 1) / 2;
  }
}

// Canonical codes (shorter first, then by symbol), bit-reversed for an LSB-first stream. False if
// the lengths over-subscribe the code space (no prefix code has them).
bool canonical_codes(const std::uint8_t* len, std::uint16_t* code) {
  std::array<int, kMaxCodeBits + 1> count{};
  for (int s = 0; s < 256; ++s) {
    if (len[s] > kMaxCodeBits) return false;
    ++count[len[s]];
  }
  count[0] = 0;
  std::array<std::uint32_t, kMaxCodeBits + 2> next{};
  std::uint32_t c = 0;
  for (int l = 1; l <= kMaxCodeBits; ++l) {
    c = (c + std::uint32_t(count[std::size_t(l - 1)])) << 1;
    next[std::size_t(l)] = c;
    if (c + std::uint32_t(count[std::size_t(l)]) > (1u << l)) return false;
  }
  for (int s = 0; s < 256; ++s) {
    const int l = len[s];
    code[s] = 0;
    if (!l) continue;
    const std::uint32_t v = next[std::size_t(l)]++;
    std::uint32_t r = 0;
    for (int b = 0; b < l; ++b) r |= ((v >> b) & 1u) << (l - 1 - b);
    code[s] = std::uint16_t(r);
  }
  return true;
}

double estimated_bits(const std::uint32_t (*hist)[256]) {
  double bits = 0;
  for (int k = 0; k < kContexts; ++k) {
    double total = 0;
    for (int s = 0; s < 256; ++s) total += hist[k][s];
    for (int s = 0; s < 256; ++s)
      if (hist[k][s]) bits -= hist[k][s] * std::log2(hist[k][s] / total);
  }
  return bits;
}

class BitWriter {
 public:
  BitWriter(std::uint8_t* out) : begin_(out), p_(out) {}
  void put(std::uint32_t code, int len) {
    acc_ |= std::uint64_t(code) << bits_;
    bits_ += len;
    while (bits_ >= 8) {
      *p_++ = std::uint8_t(acc_);
      acc_ >>= 8;
      bits_ -= 8;
    }
  }
  std::size_t finish() {
    if (bits_ > 0) *p_++ = std::uint8_t(acc_);
    acc_ = 0;
    bits_ = 0;
    return std::size_t(p_ - begin_);
  }

 private:
  std::uint8_t *begin_, *p_;
  std::uint64_t acc_ = 0;
  int bits_ = 0;
};

// The streams are read by bit position (from the start of the encoded image): one 8-byte load
// at pos / 8, shifted by pos % 8, gives at least 57 bits, enough for kPerRefill codes. Near the end
// of the buffer the load is assembled bytewise, zeros past the stream's end, so corrupt data never
// reads outside the buffer; a stream that consumes more or fewer bits than it has fails at the end.
struct Streams {
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;                 // bytes of the whole encoded image
  std::uint64_t pos[kStreams] = {};     // next bit of each stream
  std::uint64_t begin[kStreams] = {}, end[kStreams] = {};  // bit range of each stream
};

std::uint64_t load_bits_checked(const Streams& st, int s, std::uint64_t pos) {
  const std::uint64_t last = st.end[s] / 8;  // first byte past the stream
  std::uint64_t v = 0;
  for (int k = 0; k < 8; ++k) {
    const std::uint64_t at = pos / 8 + std::uint64_t(k);
    if (at < last) v |= std::uint64_t(st.data[at]) << (8 * k);
  }
  return v >> (pos & 7);
}

// Decodes `count` symbols of one row group, symbol j from stream j mod kStreams, into residuals.
// The positions live in locals: byte stores may alias anything a pointer reaches, and would make
// the compiler reload them after every symbol.
template <bool kChecked>
void decode_symbols_impl(Streams& st, const std::uint16_t* tables, const std::uint16_t* offs, std::uint8_t* res,
                         std::size_t count) {
  std::uint64_t pos[kStreams];
#pragma GCC unroll 16
  for (int s = 0; s < kStreams; ++s) pos[s] = st.pos[s];
  const std::uint8_t* data = st.data;
  auto load = [&](int s, std::uint64_t at) {
    if constexpr (kChecked) return load_bits_checked(st, s, at);
    else return load_le64(data + at / 8) >> (at & 7);
  };
  auto take = [&](std::uint64_t& w, std::size_t j) {
    const unsigned e = tables[std::size_t(offs[j]) + (w & kCodeMask)];
    w >>= (e & 63);  // the code length (low byte, under 64; the mask lets the compiler use e as the count)
    res[j] = std::uint8_t(e >> 8);
  };
  // 56 bits of stream below a marker bit: the bits taken from a word are where the marker went.
  constexpr std::uint64_t kLow56 = (std::uint64_t(1) << 56) - 1, kMarker = std::uint64_t(1) << 56;
  auto word = [&](int s, std::uint64_t at) { return (load(s, at) & kLow56) | kMarker; };
  auto used = [](std::uint64_t w) { return std::uint64_t(56 - (63 - std::countl_zero(w))); };
  constexpr std::size_t kGroup = std::size_t(kStreams) * kPerRefill;
  std::size_t j = 0;
  for (; j + kGroup <= count; j += kGroup) {
    std::uint64_t w[kStreams];
#pragma GCC unroll 16
    for (int s = 0; s < kStreams; ++s) w[s] = word(s, pos[s]);
#pragma GCC unroll 8
    for (int t = 0; t < kPerRefill; ++t) {
#pragma GCC unroll 16
      for (int s = 0; s < kStreams; ++s) take(w[s], j + std::size_t(t) * kStreams + std::size_t(s));
    }
#pragma GCC unroll 16
    for (int s = 0; s < kStreams; ++s) pos[s] += used(w[s]);
  }
#pragma GCC unroll 16
  for (int s = 0; s < kStreams; ++s) st.pos[s] = pos[s];
  for (; j < count; ++j) {
    const int s = int(j % kStreams);
    std::uint64_t w = word(s, st.pos[s]);
    take(w, j);
    st.pos[s] += used(w);
  }
}

// `offs`: each symbol's table offset, its context times 2^kMaxCodeBits.
[[gnu::noinline]] void decode_symbols(Streams& st, const std::uint16_t* tables, const std::uint16_t* offs,
                                      std::uint8_t* res, std::size_t count) {
  // Unchecked loads only if no stream can reach the last 8 bytes of the buffer in this group.
  const std::uint64_t most = ((count + kStreams - 1) / kStreams) * kMaxCodeBits;
  bool inside = true;
  for (int s = 0; s < kStreams; ++s) inside = inside && (st.pos[s] + most) / 8 + 8 <= st.size;
  if (inside) decode_symbols_impl<false>(st, tables, offs, res, count);
  else decode_symbols_impl<true>(st, tables, offs, res, count);
}

using cv::v_uint8x16;

// Contexts of row r of all 16 stripes at once (interleaved rows; see context_row), written as
// table offsets (context << kMaxCodeBits), which saves the decode loop a shift per symbol.
[[gnu::noinline]] void contexts_simd(const std::uint8_t* up, const std::uint8_t* up2, int n, int C, int i0, int i1,
                                     std::uint16_t* offs) {
  v_uint8x16 thresholds[kContexts - 1];
  for (int t = 0; t < kContexts - 1; ++t) thresholds[t] = cv::v_setall_u8(std::uint8_t(kThresholds[std::size_t(t)]));
  for (int i = i0; i < i1; ++i) {
    const std::size_t o = std::size_t(i) * kStripes, oc = std::size_t(i - C) * kStripes, od = std::size_t(i + C) * kStripes;
    const v_uint8x16 b = cv::v_load(up + o), bb = cv::v_load(up2 + o);
    const v_uint8x16 c = i >= C ? cv::v_load(up + oc) : b, cc = i >= C ? cv::v_load(up2 + oc) : bb;
    const v_uint8x16 d = i + C < n ? cv::v_load(up + od) : b;
    // Saturating sums: min(255, the activity), as in context_row.
    const v_uint8x16 act = cv::v_absdiff(b, c) + cv::v_absdiff(b, d) + cv::v_absdiff(c, cc) + cv::v_absdiff(b, bb);
    v_uint8x16 k = cv::v_setzero_u8();
    for (int t = 0; t < kContexts - 1; ++t) k = cv::v_sub_wrap(k, cv::v_max(act, thresholds[t]) == act);  // +1 each
    cv::v_uint16x8 lo, hi;
    cv::v_expand(k, lo, hi);
    cv::v_store(offs + o, lo << kMaxCodeBits);
    cv::v_store(offs + o + 8, hi << kMaxCodeBits);
  }
}

// Row r of all 16 stripes (interleaved): residuals plus prediction, as symbol_row defines it.
template <Predictor P>
[[gnu::noinline]] void reconstruct_simd(const std::uint8_t* up, const std::uint8_t* res, std::uint8_t* cur, int C, int i0,
                                        int i1) {
  auto at = [](const std::uint8_t* p, int i) { return cv::v_load(p + std::size_t(i) * kStripes); };
  auto put = [&](int i, const v_uint8x16& v) { cv::v_store(cur + std::size_t(i) * kStripes, v); };
  const int first = std::max(i0, C);
  if (!up) {
    for (int i = i0; i < std::min(i1, C); ++i) put(i, at(res, i));
    for (int i = first; i < i1; ++i) put(i, cv::v_add_wrap(at(cur, i - C), at(res, i)));
    return;
  }
  for (int i = i0; i < std::min(i1, C); ++i) put(i, cv::v_add_wrap(at(up, i), at(res, i)));
  const v_uint8x16 low7 = cv::v_setall_u8(0x7F);
  for (int i = first; i < i1; ++i) {
    const v_uint8x16 a = at(cur, i - C), b = at(up, i);
    v_uint8x16 pred;
    if constexpr (P == Predictor::kMed) {
      const v_uint8x16 c = at(up, i - C), lo = cv::v_min(a, b), hi = cv::v_max(a, b);
      const v_uint8x16 g = cv::v_sub_wrap(cv::v_add_wrap(a, b), c);
      pred = cv::v_select(cv::v_max(c, hi) == c, lo, cv::v_select(cv::v_min(c, lo) == c, hi, g));
    } else {  // (a & b) + (a ^ b) / 2: the floor of the mean without overflow
      const v_uint8x16 half = cv::v_reinterpret_as_u8(cv::v_reinterpret_as_u16(a ^ b) >> 1) & low7;
      pred = cv::v_add_wrap(a & b, half);
    }
    put(i, cv::v_add_wrap(pred, at(res, i)));
  }
}

// Writes interleaved row r of the 16 stripes into the image: 16x16 byte transposes (four rounds
// of interleaving rows i and i + 8 turn rows into columns), then a scalar tail.
[[gnu::noinline]] void deinterleave(const std::uint8_t* cur, int n, std::uint8_t* const* rows) {
  int i0 = 0;
  for (; i0 + 16 <= n; i0 += 16) {
    v_uint8x16 v[16], t[16];
    for (int q = 0; q < 16; ++q) v[q] = cv::v_load(cur + std::size_t(i0 + q) * kStripes);
    for (int round = 0; round < 4; ++round) {
      for (int q = 0; q < 8; ++q) cv::v_zip(v[q], v[q + 8], t[2 * q], t[2 * q + 1]);
      for (int q = 0; q < 16; ++q) v[q] = t[q];
    }
    for (int k = 0; k < kStripes; ++k) cv::v_store(rows[k] + i0, v[k]);
  }
  for (int i = i0; i < n; ++i)
    for (int k = 0; k < kStripes; ++k) rows[k][i] = cur[std::size_t(i) * kStripes + std::size_t(k)];
}

// Scalar path for row groups with fewer than 16 stripes (images under 16 rows, and the extra row
// of the taller stripes): per stripe, contexts and residuals in image layout, same definitions.
void reconstruct_row(const std::uint8_t* up, const std::uint8_t* res, std::uint8_t* row, int n, int C, Predictor p) {
  if (!up) {
    for (int i = 0; i < C; ++i) row[i] = res[i];
    for (int i = C; i < n; ++i) row[i] = std::uint8_t(row[i - C] + res[i]);
    return;
  }
  for (int i = 0; i < C; ++i) row[i] = std::uint8_t(up[i] + res[i]);
  for (int i = C; i < n; ++i) {
    const std::uint8_t pred = p == Predictor::kMed ? predict_med(row[i - C], up[i], up[i - C]) : predict_mean(row[i - C], up[i]);
    row[i] = std::uint8_t(pred + res[i]);
  }
}

}  // namespace

const char* error_text(Error e) {
  switch (e) {
    case Error::kNone: return "ok";
    case Error::kTooShort: return "shorter than a compressed-frame header";
    case Error::kBadMagic: return "not a dub4 compressed frame (bad magic)";
    case Error::kBadVersion: return "compressed-frame version this build does not read";
    case Error::kBadHeader: return "malformed compressed-frame header";
    case Error::kTruncated: return "truncated: fewer bytes than the header announces";
    case Error::kTrailing: return "more bytes than the header announces";
    case Error::kChecksum: return "checksum mismatch: corrupt data";
    case Error::kBadTables: return "corrupt code tables";
    case Error::kBadStreams: return "corrupt stripe streams";
    case Error::kShapeMismatch: return "image size or channels differ from the buffer";
    case Error::kCapacity: return "image larger than the codec was sized for";
  }
  return "unknown error";
}

Error read_header(const std::uint8_t* data, std::size_t size, Header& out) {
  out = Header{};
  if (size < kHeaderBytes) return Error::kTooShort;
  if (std::memcmp(data, kMagic, 4) != 0) return Error::kBadMagic;
  if (data[4] != kVersion) return Error::kBadVersion;
  const std::uint32_t w = get_u32(data + 8), h = get_u32(data + 12);
  if ((data[5] != 1 && data[5] != 3) || data[6] > 1 || w == 0 || h == 0 || w > 65535 || h > 65535 ||
      data[7] != stripe_count(int(h)) || get_u32(data + 20) != 0 || get_u32(data + 28) != 0)
    return Error::kBadHeader;
  out.width = int(w);
  out.height = int(h);
  out.channels = data[5];
  out.predictor = Predictor(data[6]);
  out.payload_bytes = get_u32(data + 16);
  if (out.payload_bytes < kTableBytes + 4u * kStreams) return Error::kBadHeader;
  return Error::kNone;
}

std::size_t max_encoded_bytes(int width, int height, int channels) {
  const std::size_t samples = std::size_t(width) * std::size_t(height) * std::size_t(channels);
  return kHeaderBytes + kTableBytes + 4 * kStreams + (samples * kMaxCodeBits + 7) / 8 + kStreams;
}

Error Encoder::encode(ConstImageU8 image, std::uint8_t* out, std::size_t capacity, std::size_t& size) {
  size = 0;
  const int W = image.width, H = image.height, C = image.channels;
  if (image.empty() || (C != 1 && C != 3) || W > 65535 || H > 65535) return Error::kShapeMismatch;
  if (capacity < max_encoded_bytes(W, H, C)) return Error::kCapacity;
  const int n = W * C, S = stripe_count(H);
  const std::size_t samples = std::size_t(n) * std::size_t(H);
  ctx_.resize(samples);
  for (auto& s : symbols_) s.resize(samples);
  for (int k = 0; k < S; ++k) {
    const int y0 = stripe_begin(k, H), y1 = stripe_begin(k + 1, H);
    for (int y = y0; y < y1; ++y) {
      const std::uint8_t* up = y > y0 ? image.row(y - 1) : nullptr;
      const std::uint8_t* up2 = y > y0 + 1 ? image.row(y - 2) : nullptr;
      context_row(up, up2, W, C, ctx_.data() + std::size_t(y) * std::size_t(n));
      for (int p = 0; p < 2; ++p)
        symbol_row(image.row(y), up, W, C, Predictor(p), symbols_[p].data() + std::size_t(y) * std::size_t(n));
    }
  }
  // The predictor whose residuals have the lower entropy under the contexts.
  static_assert(kContexts * 256 * 4 * 2 < 100000, "histograms live on the stack");
  std::uint32_t hist[2][kContexts][256] = {};
  for (int p = 0; p < 2; ++p)
    for (std::size_t i = 0; i < samples; ++i) ++hist[p][ctx_[i]][symbols_[p][i]];
  const int best = estimated_bits(hist[1]) < estimated_bits(hist[0]) ? 1 : 0;
  const std::uint8_t* sym = symbols_[best].data();

  std::uint8_t len[kContexts][256];
  std::uint16_t code[kContexts][256];
  for (int k = 0; k < kContexts; ++k) {
    huffman_lengths(hist[best][k], kMaxCodeBits, len[k]);
    if (!canonical_codes(len[k], code[k])) return Error::kBadTables;  // cannot happen: lengths are built valid
  }
  std::memcpy(out, kMagic, 4);
  out[4] = kVersion;
  out[5] = std::uint8_t(C);
  out[6] = std::uint8_t(best);
  out[7] = std::uint8_t(S);
  put_u32(out + 8, std::uint32_t(W));
  put_u32(out + 12, std::uint32_t(H));
  std::memset(out + 16, 0, 16);
  std::uint8_t* p = out + kHeaderBytes;
  for (int k = 0; k < kContexts; ++k)
    for (int s = 0; s < 256; s += 2) *p++ = std::uint8_t(len[k][s] | len[k][s + 1] << 4);
  std::uint8_t* sizes = p;
  p += 4 * kStreams;
  // Each stream gets at most every kStreams-th symbol of each row group, plus one per group.
  int y0[kStripes + 1], tallest = 0;
  for (int k = 0; k <= S; ++k) y0[k] = stripe_begin(k, H);
  for (int k = 0; k < S; ++k) tallest = std::max(tallest, y0[k + 1] - y0[k]);
  const std::size_t stream_cap = ((samples / kStreams + std::size_t(tallest)) * kMaxCodeBits + 7) / 8 + 1;
  for (auto& st : streams_) st.resize(stream_cap);
  std::vector<BitWriter> bw;
  for (auto& stream : streams_) bw.emplace_back(stream.data());
  for (int r = 0; r < tallest; ++r) {
    std::size_t j = 0;
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < S; ++k) {
        if (r >= y0[k + 1] - y0[k]) continue;
        const std::size_t at = std::size_t(y0[k] + r) * std::size_t(n) + std::size_t(i);
        bw[j++ % kStreams].put(code[ctx_[at]][sym[at]], len[ctx_[at]][sym[at]]);
      }
  }
  for (int st = 0; st < kStreams; ++st) {
    const std::size_t bytes = bw[st].finish();
    put_u32(sizes + 4 * st, std::uint32_t(bytes));
    std::memcpy(p, streams_[st].data(), bytes);
    p += bytes;
  }
  const std::size_t payload = std::size_t(p - out) - kHeaderBytes;
  put_u32(out + 16, std::uint32_t(payload));
  put_u32(out + 24, frame_crc(out, payload));
  size = std::size_t(p - out);
  last_bits_per_sample_ = double(size) * 8.0 / double(samples);
  return Error::kNone;
}

Decoder::Decoder(int max_width, int max_channels)
    : row_capacity_(std::size_t(std::max(max_width, 1)) * std::size_t(std::clamp(max_channels, 1, 3))),
      tables_(std::size_t(kContexts) * kTableSize) {
  for (auto& r : rows_) r.assign(row_capacity_ * kStripes, 0);
  ctx_.assign(row_capacity_ * kStripes, 0);
  offs_.assign(row_capacity_ * kStripes, 0);
  res_.assign(row_capacity_ * kStripes, 0);
}

Error Decoder::decode(const std::uint8_t* data, std::size_t size, ImageU8 out) {
  Header h;
  if (Error e = read_header(data, size, h); e != Error::kNone) return e;
  if (size < h.total_bytes()) return Error::kTruncated;
  if (size > h.total_bytes()) return Error::kTrailing;
  if (out.data == nullptr || out.width != h.width || out.height != h.height || out.channels != h.channels)
    return Error::kShapeMismatch;
  const int W = h.width, H = h.height, C = h.channels, n = W * C, S = stripe_count(H);
  if (std::size_t(n) > row_capacity_) return Error::kCapacity;
  if (frame_crc(data, h.payload_bytes) != get_u32(data + 24)) return Error::kChecksum;

  // Decode tables: every entry of a symbol's code (all extensions of its low bits) holds the code
  // length (low byte) and the residual (high byte); entries of no code (an incomplete code) hold
  // the longest length and 0, so a corrupt stream runs to its end and fails the length check.
  const std::uint8_t* p = data + kHeaderBytes;
  std::fill(tables_.begin(), tables_.end(), std::uint16_t(kMaxCodeBits));
  for (int k = 0; k < kContexts; ++k) {
    std::uint8_t len[256];
    for (int s = 0; s < 256; s += 2) {
      len[s] = p[s / 2] & 15;
      len[s + 1] = p[s / 2] >> 4;
    }
    p += 128;
    std::uint16_t code[256];
    if (!canonical_codes(len, code)) return Error::kBadTables;
    std::uint16_t* t = tables_.data() + std::size_t(k) * kTableSize;
    for (int s = 0; s < 256; ++s) {
      if (!len[s]) continue;
      const std::uint16_t entry = std::uint16_t(len[s] | unfold(s) << 8);
      for (std::uint32_t j = code[s]; j < std::uint32_t(kTableSize); j += 1u << len[s]) t[j] = entry;
    }
  }
  Streams st;
  st.data = data;
  st.size = h.total_bytes();
  std::uint64_t at = std::uint64_t(p - data) + 4 * kStreams;
  for (int k = 0; k < kStreams; ++k) {
    const std::uint32_t bytes = get_u32(p + 4 * k);
    if (bytes > st.size - at) return Error::kBadStreams;
    st.begin[k] = st.pos[k] = at * 8;
    st.end[k] = (at + bytes) * 8;
    at += bytes;
  }
  if (at != st.size) return Error::kBadStreams;

  int y0[kStripes + 1], tallest = 0;
  for (int k = 0; k <= S; ++k) y0[k] = stripe_begin(k, H);
  for (int k = 0; k < S; ++k) tallest = std::max(tallest, y0[k + 1] - y0[k]);
  const std::uint16_t* tables = tables_.data();
  std::uint8_t *up2 = rows_[0].data(), *up = rows_[1].data(), *cur = rows_[2].data();
  for (int r = 0; r < tallest; ++r) {
    int active[kStripes], L = 0;
    for (int k = 0; k < S; ++k)
      if (r < y0[k + 1] - y0[k]) active[L++] = k;
    if (L == kStripes) {  // all 16 stripes: SIMD across stripes
      // In chunks of positions, so that contexts and residuals stay in L1 beside the code tables;
      // 160 positions are 2560 symbols, a whole number of groups of kStreams x kPerRefill.
      constexpr int kChunk = 160;
      for (int i0 = 0; i0 < n; i0 += kChunk) {
        const int i1 = std::min(n, i0 + kChunk);
        std::uint16_t* offs = offs_.data() + std::size_t(i0) * kStripes;
        std::uint8_t* res = res_.data() + std::size_t(i0) * kStripes;
        if (r == 0) std::fill(offs, offs + std::size_t(i1 - i0) * kStripes, std::uint16_t(kFirstRowContext << kMaxCodeBits));
        else contexts_simd(up, r > 1 ? up2 : up, n, C, i0, i1, offs_.data());
        decode_symbols(st, tables, offs, res, std::size_t(i1 - i0) * kStripes);
        if (h.predictor == Predictor::kMed)
          reconstruct_simd<Predictor::kMed>(r > 0 ? up : nullptr, res_.data(), cur, C, i0, i1);
        else
          reconstruct_simd<Predictor::kMean>(r > 0 ? up : nullptr, res_.data(), cur, C, i0, i1);
      }
      std::uint8_t* rows[kStripes];
      for (int k = 0; k < kStripes; ++k) rows[k] = out.row(y0[k] + r);
      deinterleave(cur, n, rows);
      std::swap(up2, up);  // rotate: r-2 <- r-1 <- r
      std::swap(up, cur);
      continue;
    }
    // Fewer stripes: one row each, in image layout, read back from `out`. Contexts of stripe q at
    // ctx_ + q n, then the group's symbols in order (i, q) into res_ in the same per-stripe layout.
    for (int q = 0; q < L; ++q) {
      const int y = y0[active[q]] + r;
      context_row(r > 0 ? out.row(y - 1) : nullptr, r > 1 ? out.row(y - 2) : nullptr, W, C,
                  ctx_.data() + std::size_t(q) * std::size_t(n));
    }
    std::size_t j = 0;
    for (int i = 0; i < n; ++i)
      for (int q = 0; q < L; ++q, ++j) {
        const std::size_t k = std::size_t(q) * std::size_t(n) + std::size_t(i);
        const int s = int(j % kStreams);
        const unsigned e = tables[(std::size_t(ctx_[k]) << kMaxCodeBits) + (load_bits_checked(st, s, st.pos[s]) & kCodeMask)];
        res_[k] = std::uint8_t(e >> 8);
        st.pos[s] += e & 0xFF;
      }
    for (int q = 0; q < L; ++q) {
      const int y = y0[active[q]] + r;
      reconstruct_row(r > 0 ? out.row(y - 1) : nullptr, res_.data() + std::size_t(q) * std::size_t(n), out.row(y), n,
                      C, h.predictor);
    }
  }
  // Each stream must end within its last byte: no bits left over, none missing.
  for (int k = 0; k < kStreams; ++k)
    if (st.pos[k] > st.end[k] || st.pos[k] + 8 <= st.end[k]) return Error::kBadStreams;
  return Error::kNone;
}

}  // namespace dub4::lossless
