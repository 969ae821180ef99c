#pragma once
// BRIEF-256 (Calonder et al. 2010), the VO descriptor of thesis §2.3.1: bit i compares two smoothed
// intensities of the patch, I(p + a_i) < I(p + b_i). Unrotated, single scale: consecutive VO
// frames differ by little rotation and scale.
#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <span>

#include "core/common/fixed_vector.h"
#include "core/features/keypoint.h"
#include "core/image/image_view.h"

namespace dub4 {

constexpr int kBriefPatchSize = 31;                      // S
constexpr int kBriefPatchRadius = kBriefPatchSize / 2;  // test points lie in [-15, 15]^2
constexpr int kBriefBits = 256;

// tests[i] = {ax, ay, bx, by}: offsets from the keypoint.
struct BriefPattern {
  std::array<std::array<std::int8_t, 4>, kBriefBits> tests;
};

// Both points of every test drawn from an isotropic Gaussian with sigma = S / 5 (Calonder's G II),
// clamped to the patch; a test comparing a point with itself is redrawn. The Gaussian is the sum
// of 12 uniforms from SplitMix64, all in integer arithmetic, so a seed gives the same pattern on
// every platform and compiler.
BriefPattern make_brief_pattern(std::uint64_t seed = 0xB41EF);

// The keypoint is rounded to the nearest pixel. False (out untouched) if the patch leaves the
// image, i.e. within kBriefPatchRadius of an edge.
bool compute_brief(ConstImageU8 smoothed, const Keypoint& kp, const BriefPattern& pattern, Descriptor256& out);

// Describes kps[i] into out[i], valid[i] = 1 if described and 0 if too near the border (out[i] is
// then zeroed). Both spans must hold at least kps.size() entries, else nothing is written and 0 is
// returned. Returns the number of valid descriptors.
std::size_t compute_brief(ConstImageU8 smoothed, const IVector<Keypoint>& kps, const BriefPattern& pattern,
                          std::span<Descriptor256> out, std::span<std::uint8_t> valid);

// Baseline x86-64 has no POPCNT instruction and std::popcount would call libgcc there, so that
// target gets a branch-free SWAR count; with -mpopcnt (x86-64-v2) or on ARM it is one instruction.
inline int popcount64(std::uint64_t v) {
#if defined(__POPCNT__) || defined(__aarch64__) || defined(__ARM_NEON)
  return std::popcount(v);
#else
  v -= (v >> 1) & 0x5555555555555555ull;
  v = (v & 0x3333333333333333ull) + ((v >> 2) & 0x3333333333333333ull);
  v = (v + (v >> 4)) & 0x0f0f0f0f0f0f0f0full;
  return int((v * 0x0101010101010101ull) >> 56);
#endif
}

inline int hamming(const Descriptor256& a, const Descriptor256& b) {
  int d = 0;
  for (std::size_t w = 0; w < a.bits.size(); ++w) d += popcount64(a.bits[w] ^ b.bits[w]);
  return d;
}

}  // namespace dub4
