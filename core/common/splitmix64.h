#pragma once
// SplitMix64 (Steele, Lea & Flood 2014): a tiny, well-mixed generator seeded per use (per frame, per
// pattern), so results never depend on the standard library's distributions or on thread timing.
#include <cstdint>

namespace dub4 {

class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  int below(int n) { return static_cast<int>(next() % static_cast<std::uint64_t>(n)); }  // bias ~ n / 2^64

 private:
  std::uint64_t state_;
};

}  // namespace dub4
