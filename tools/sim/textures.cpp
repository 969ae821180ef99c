#include "tools/sim/textures.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "tools/sim/random.h"

namespace dub4::sim {

using Vec3 = Eigen::Vector3f;

void Texture::build_mips() {
  while (levels_.back().size > 1) {
    const Level& src = levels_.back();
    const int n = src.size / 2;
    Level dst{n, std::vector<Eigen::Vector4f>(std::size_t(n) * n)};
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        const auto at = [&](int xx, int yy) { return src.texels[std::size_t(yy) * src.size + xx]; };
        dst.texels[std::size_t(y) * n + x] =
            0.25f * (at(2 * x, 2 * y) + at(2 * x + 1, 2 * y) + at(2 * x, 2 * y + 1) + at(2 * x + 1, 2 * y + 1));
      }
    levels_.push_back(std::move(dst));
  }
}

Vec3 Texture::sample(float u, float v, float footprint_m) const {
  // Mip level = floor(log2(footprint / texel)), read off the float's exponent (no log call per pixel).
  const float ratio = footprint_m * float(levels_[0].size) / tile_m_;
  int level = 0;
  if (ratio >= 2.0f) {  // floor(log2(ratio)) is the float's unbiased exponent
    std::uint32_t bits;
    std::memcpy(&bits, &ratio, sizeof bits);
    level = std::min(int(levels_.size()) - 1, int((bits >> 23) & 0xFF) - 127);
  }
  const Level& L = levels_[level];
  const int n = L.size, mask = n - 1;  // sizes are powers of two
  // Bilinear with wrap-around, texel centres at half-integers.
  const float x = u / tile_m_ * float(n) - 0.5f, y = v / tile_m_ * float(n) - 0.5f;
  const float fx = std::floor(x), fy = std::floor(y);
  const float tx = x - fx, ty = y - fy;
  const int x0 = int(fx) & mask, y0 = int(fy) & mask;
  const int x1 = (x0 + 1) & mask, y1 = (y0 + 1) & mask;
  const Eigen::Vector4f* t = L.texels.data();
  const Eigen::Vector4f top = t[y0 * n + x0] + tx * (t[y0 * n + x1] - t[y0 * n + x0]);
  const Eigen::Vector4f bottom = t[y1 * n + x0] + tx * (t[y1 * n + x1] - t[y1 * n + x0]);
  return (top + ty * (bottom - top)).head<3>();
}

namespace {

// Tileable noise: value noise on a lattice of `period` cells wraps exactly across the tile.
float tile_noise(float x, float y, int period, std::uint64_t seed) {
  const float fx = std::floor(x), fy = std::floor(y);
  const int ix = int(fx), iy = int(fy);
  float tx = x - fx, ty = y - fy;
  tx = tx * tx * (3 - 2 * tx);
  ty = ty * ty * (3 - 2 * ty);
  auto h = [&](int a, int b) {
    a = ((a % period) + period) % period;
    b = ((b % period) + period) % period;
    return hash_unit(hash_combine(seed, std::uint64_t(a) * 73856093ull ^ std::uint64_t(b) * 19349663ull));
  };
  const float a = h(ix, iy), b = h(ix + 1, iy), c = h(ix, iy + 1), d = h(ix + 1, iy + 1);
  return a + (b - a) * tx + (c - a) * ty + (a - b - c + d) * tx * ty;
}

// Tileable fractal noise over a tile of `size` texels, base period `cells` across the tile.
float tile_fbm(int x, int y, int size, int cells, int octaves, std::uint64_t seed) {
  float sum = 0, amp = 0.5f, norm = 0;
  for (int o = 0; o < octaves; ++o) {
    const int c = cells << o;
    sum += amp * tile_noise(float(x) * c / size, float(y) * c / size, c, seed + 101 * o);
    norm += amp;
    amp *= 0.5f;
  }
  return sum / norm;
}

float cell_hash(int a, int b, std::uint64_t seed) {
  return hash_unit(hash_combine(seed, std::uint64_t(std::uint32_t(a)) << 32 | std::uint32_t(b)));
}

Vec3 clamp01(const Vec3& v) { return v.cwiseMax(0.005f).cwiseMin(0.95f); }

}  // namespace

TextureSet::TextureSet() {
  tex_.resize(int(TextureKind::Count));
  const int S = 512;
  tex_[int(TextureKind::Asphalt)] = Texture(S, 4.0f, [&](int x, int y) {
    const float grain = tile_fbm(x, y, S, 64, 3, 11) - 0.5f;
    const float patch = tile_fbm(x, y, S, 4, 2, 12) - 0.5f;
    const float stone = hash_unit(hash_combine(13, std::uint64_t(y) * S + x)) > 0.985f ? 0.08f : 0.0f;
    const float g = 0.085f + 0.05f * grain + 0.03f * patch + stone;
    return clamp01(Vec3(g * 1.02f, g, g * 0.97f));
  });
  tex_[int(TextureKind::Pavement)] = Texture(S, 3.6f, [&](int x, int y) {
    const float slab = 3.6f / 6.0f, m = 3.6f / S;  // 6 x 6 slabs of 0.6 m
    const float u = x * m, v = y * m;
    const int sx = int(u / slab), sy = int(v / slab);
    const float du = std::fmod(u, slab), dv = std::fmod(v, slab);
    const bool joint = du < 0.012f || dv < 0.012f;
    const float tone = 0.26f + 0.06f * (cell_hash(sx, sy, 21) - 0.5f) + 0.05f * (tile_fbm(x, y, S, 32, 3, 22) - 0.5f);
    const float stain = tile_fbm(x, y, S, 6, 2, 23) > 0.68f ? -0.06f : 0.0f;
    const float g = joint ? 0.12f : tone + stain;
    return clamp01(Vec3(g * 1.03f, g, g * 0.95f));
  });
  tex_[int(TextureKind::Brick)] = Texture(S, 1.8f, [&](int x, int y) {
    const float m = 1.8f / S, u = x * m, v = y * m;
    const float bh = 1.8f / 24.0f, bw = 1.8f / 8.0f, mortar = 0.010f;
    const int row = int(v / bh);
    const float uu = u + (row % 2) * bw * 0.5f;
    const int col = int(uu / bw);
    const bool is_mortar = std::fmod(v, bh) < mortar || std::fmod(uu, bw) < mortar;
    if (is_mortar) {
      const float g = 0.42f + 0.05f * (tile_fbm(x, y, S, 64, 2, 31) - 0.5f);
      return clamp01(Vec3(g, g * 0.97f, g * 0.9f));
    }
    const float t = cell_hash(col % 8, row, 32), fine = tile_fbm(x, y, S, 128, 2, 33) - 0.5f;
    const float k = 0.75f + 0.5f * t + 0.3f * fine;
    return clamp01(Vec3(0.36f * k, 0.15f * k, 0.09f * k));
  });
  tex_[int(TextureKind::Render)] = Texture(256, 4.0f, [&](int x, int y) {
    const float grime = tile_fbm(x, y, 256, 4, 4, 41), rough = tile_fbm(x, y, 256, 64, 2, 42) - 0.5f;
    const float k = 0.8f + 0.25f * grime + 0.12f * rough - (grime > 0.62f ? 0.12f : 0.0f);
    return clamp01(Vec3(0.62f * k, 0.57f * k, 0.46f * k));
  });
  tex_[int(TextureKind::Stone)] = Texture(256, 2.4f, [&](int x, int y) {
    const float m = 2.4f / 256, u = x * m, v = y * m;
    const int row = int(v / 0.3f);
    const float uu = u + (row % 2) * 0.3f;
    const bool joint = std::fmod(v, 0.3f) < 0.012f || std::fmod(uu, 0.6f) < 0.012f;
    const float k = joint ? 0.6f : 0.85f + 0.3f * cell_hash(int(uu / 0.6f) % 4, row, 51) +
                                        0.2f * (tile_fbm(x, y, 256, 32, 3, 52) - 0.5f);
    return clamp01(Vec3(0.45f * k, 0.42f * k, 0.36f * k));
  });
  tex_[int(TextureKind::Foliage)] = Texture(256, 2.0f, [&](int x, int y) {
    const float leaf = tile_fbm(x, y, 256, 32, 3, 61), big = tile_fbm(x, y, 256, 4, 2, 62);
    const float k = 0.35f + 1.3f * std::max(0.0f, leaf - 0.35f) + 0.4f * (big - 0.5f);
    return clamp01(Vec3(0.09f * k, 0.22f * k, 0.06f * k) * 1.4f);
  });
  tex_[int(TextureKind::Bark)] = Texture(128, 1.0f, [&](int x, int y) {
    const float streak = tile_fbm(x * 8 % 128, y, 128, 16, 3, 71);
    const float k = 0.6f + 0.8f * (streak - 0.5f);
    return clamp01(Vec3(0.16f * k, 0.11f * k, 0.08f * k));
  });
  tex_[int(TextureKind::Grass)] = Texture(256, 2.0f, [&](int x, int y) {
    const float n = tile_fbm(x, y, 256, 64, 3, 81), big = tile_fbm(x, y, 256, 4, 2, 82);
    const float k = 0.75f + 0.6f * (n - 0.5f) + 0.4f * (big - 0.5f);
    return clamp01(Vec3(0.10f * k, 0.21f * k, 0.06f * k));
  });
  tex_[int(TextureKind::RoofSlate)] = Texture(256, 2.0f, [&](int x, int y) {
    const float m = 2.0f / 256, u = x * m, v = y * m;
    const int row = int(v / 0.25f);
    const float uu = u + (row % 2) * 0.125f;
    const bool gap = std::fmod(v, 0.25f) < 0.02f || std::fmod(uu, 0.25f) < 0.01f;
    const float k = gap ? 0.5f : 0.9f + 0.3f * (cell_hash(int(uu / 0.25f) % 8, row, 91) - 0.5f);
    return clamp01(Vec3(0.12f * k, 0.12f * k, 0.13f * k));
  });
  tex_[int(TextureKind::Paint)] = Texture(128, 1.0f, [&](int x, int y) {
    const float k = 0.92f + 0.16f * (tile_fbm(x, y, 128, 8, 3, 101) - 0.5f);
    return Vec3(k, k, k);  // multiplies an object's own paint colour
  });
  tex_[int(TextureKind::Concrete)] = Texture(256, 3.0f, [&](int x, int y) {
    const float k = 0.85f + 0.3f * (tile_fbm(x, y, 256, 16, 4, 111) - 0.5f);
    return clamp01(Vec3(0.38f * k, 0.37f * k, 0.35f * k));
  });
}

}  // namespace dub4::sim
