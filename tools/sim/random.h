#pragma once
// Deterministic randomness for the sim: a seeded generator (SplitMix64) and stateless hashes for
// per-pixel noise, so output never depends on thread timing or the standard library's distributions.
#include <cmath>
#include <cstdint>

namespace dub4::sim {

inline std::uint64_t mix64(std::uint64_t z) {
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

inline std::uint64_t hash_combine(std::uint64_t a, std::uint64_t b) { return mix64(a ^ mix64(b)); }

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : state_(mix64(seed)) {}
  std::uint64_t next() { return mix64(state_ += 0x9E3779B97F4A7C15ull); }
  double uniform() { return double(next() >> 11) * (1.0 / 9007199254740992.0); }
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  int integer(int lo, int hi_inclusive) { return lo + int(next() % std::uint64_t(hi_inclusive - lo + 1)); }
  bool chance(double p) { return uniform() < p; }
  double normal() {  // Box-Muller, one value per call
    double u1 = uniform(), u2 = uniform();
    if (u1 < 1e-300) u1 = 1e-300;
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }

 private:
  std::uint64_t state_;
};

// Uniform in [0,1) from a 64-bit key.
inline float hash_unit(std::uint64_t key) { return float(mix64(key) >> 40) * (1.0f / 16777216.0f); }

// Smooth 2-D value noise in [0,1), period-free, from integer lattice hashes.
inline float value_noise(float x, float y, std::uint64_t seed) {
  const float fx = std::floor(x), fy = std::floor(y);
  const std::int64_t ix = std::int64_t(fx), iy = std::int64_t(fy);
  float tx = x - fx, ty = y - fy;
  tx = tx * tx * (3 - 2 * tx);
  ty = ty * ty * (3 - 2 * ty);
  auto h = [&](std::int64_t a, std::int64_t b) {
    return hash_unit(hash_combine(seed, std::uint64_t(a) * 0x8DA6B343ull ^ std::uint64_t(b) * 0xD8163841ull));
  };
  const float a = h(ix, iy), b = h(ix + 1, iy), c = h(ix, iy + 1), d = h(ix + 1, iy + 1);
  return a + (b - a) * tx + (c - a) * ty + (a - b - c + d) * tx * ty;
}

// Fractal sum of value noise, octaves halving in size; result roughly in [0,1).
inline float fbm(float x, float y, int octaves, std::uint64_t seed) {
  float sum = 0, amp = 0.5f, norm = 0;
  for (int o = 0; o < octaves; ++o) {
    sum += amp * value_noise(x, y, seed + std::uint64_t(o) * 7919);
    norm += amp;
    amp *= 0.5f;
    x *= 2.0f;
    y *= 2.0f;
  }
  return sum / norm;
}

}  // namespace dub4::sim
