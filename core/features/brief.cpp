#include "core/features/brief.h"

#include "core/common/splitmix64.h"

#include <algorithm>
#include <cmath>

namespace dub4 {
namespace {

// round(sigma * z) with z ~ N(0, 1) approximated by (sum of 12 uniforms on [0, 1)) - 6, and
// sigma = S / 5; fixed point with 32 fractional bits, so no floating point is involved.
int gaussian_offset(SplitMix64& rng) {
  std::int64_t sum = 0;
  for (int i = 0; i < 12; ++i) sum += std::int64_t(rng.next() >> 32);
  const std::int64_t num = (sum - (std::int64_t(6) << 32)) * kBriefPatchSize;
  const std::int64_t den = std::int64_t(5) << 32;
  const std::int64_t rounded = (num >= 0 ? num + den / 2 : num - den / 2) / den;
  return std::clamp(int(rounded), -kBriefPatchRadius, kBriefPatchRadius);
}

using TestOffsets = std::array<std::array<std::ptrdiff_t, 2>, kBriefBits>;

TestOffsets test_offsets(const BriefPattern& pattern, std::ptrdiff_t stride) {
  TestOffsets off;
  for (int i = 0; i < kBriefBits; ++i) {
    const auto& t = pattern.tests[i];
    off[i] = {t[1] * stride + t[0], t[3] * stride + t[2]};
  }
  return off;
}

// Centre pixel of the keypoint if its whole patch lies inside the image, else nullptr.
const std::uint8_t* patch_centre(ConstImageU8 img, const Keypoint& kp) {
  const long x = std::lround(kp.x), y = std::lround(kp.y);
  if (x < kBriefPatchRadius || y < kBriefPatchRadius || x >= img.width - kBriefPatchRadius ||
      y >= img.height - kBriefPatchRadius)
    return nullptr;
  return img.row(int(y)) + x;
}

void describe(const std::uint8_t* c, const TestOffsets& off, Descriptor256& out) {
  for (int w = 0; w < 4; ++w) {
    std::uint64_t bits = 0;
    for (int b = 0; b < 64; ++b) {
      const auto& o = off[w * 64 + b];
      bits |= std::uint64_t(c[o[0]] < c[o[1]]) << b;
    }
    out.bits[w] = bits;
  }
}

}  // namespace

BriefPattern make_brief_pattern(std::uint64_t seed) {
  SplitMix64 rng(seed);
  BriefPattern pattern{};
  for (auto& t : pattern.tests) {
    do {
      for (auto& v : t) v = std::int8_t(gaussian_offset(rng));
    } while (t[0] == t[2] && t[1] == t[3]);
  }
  return pattern;
}

bool compute_brief(ConstImageU8 smoothed, const Keypoint& kp, const BriefPattern& pattern, Descriptor256& out) {
  if (smoothed.empty() || smoothed.channels != 1) return false;
  const std::uint8_t* c = patch_centre(smoothed, kp);
  if (c == nullptr) return false;
  describe(c, test_offsets(pattern, smoothed.stride), out);
  return true;
}

std::size_t compute_brief(ConstImageU8 smoothed, const IVector<Keypoint>& kps, const BriefPattern& pattern,
                          std::span<Descriptor256> out, std::span<std::uint8_t> valid) {
  if (out.size() < kps.size() || valid.size() < kps.size() || smoothed.channels != 1) return 0;
  const TestOffsets off = test_offsets(pattern, smoothed.stride);
  std::size_t described = 0;
  for (std::size_t i = 0; i < kps.size(); ++i) {
    const std::uint8_t* c = smoothed.empty() ? nullptr : patch_centre(smoothed, kps[i]);
    valid[i] = c != nullptr;
    if (c == nullptr) {
      out[i] = Descriptor256{};
      continue;
    }
    describe(c, off, out[i]);
    ++described;
  }
  return described;
}

}  // namespace dub4
