#pragma once
// Owned test images and generators shared by the feature tests.
#include <algorithm>
#include <cstdint>
#include <random>
#include <vector>

#include "core/image/image_view.h"

namespace dub4::test {

struct OwnedImage {
  int width = 0, height = 0, channels = 1;
  std::ptrdiff_t stride = 0;
  std::vector<std::uint8_t> pixels;

  OwnedImage(int w, int h, int c = 1, int row_padding = 0)
      : width(w), height(h), channels(c), stride(std::ptrdiff_t(w) * c + row_padding),
        pixels(std::size_t(stride) * std::size_t(h), 0) {}
  ImageU8 view() { return {pixels.data(), width, height, channels, stride}; }
  ConstImageU8 cview() const { return {pixels.data(), width, height, channels, stride}; }
  std::uint8_t& at(int x, int y, int c = 0) { return pixels[std::size_t(y * stride + x * channels + c)]; }
  std::uint8_t at(int x, int y, int c = 0) const { return pixels[std::size_t(y * stride + x * channels + c)]; }
};

inline OwnedImage random_image(int w, int h, unsigned seed, int channels = 1, int row_padding = 0) {
  OwnedImage img(w, h, channels, row_padding);
  std::mt19937 rng(seed);
  for (auto& p : img.pixels) p = std::uint8_t(rng() & 255);
  return img;
}

// Blocky texture: random values on a coarse grid, bilinearly interpolated, plus a little noise.
// Gives corners of many strengths, like a real scene, unlike white noise.
inline OwnedImage textured_image(int w, int h, unsigned seed, int cell = 6, int noise = 6) {
  std::mt19937 rng(seed);
  const int gw = w / cell + 2, gh = h / cell + 2;
  std::vector<int> grid(std::size_t(gw * gh));
  for (auto& g : grid) g = int(rng() % 256);
  OwnedImage img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int gx = x / cell, gy = y / cell, fx = x % cell, fy = y % cell;
      const int a = grid[gy * gw + gx], b = grid[gy * gw + gx + 1];
      const int c = grid[(gy + 1) * gw + gx], d = grid[(gy + 1) * gw + gx + 1];
      const int top = a * (cell - fx) + b * fx, bottom = c * (cell - fx) + d * fx;
      const int v = (top * (cell - fy) + bottom * fy) / (cell * cell);
      const int n = int(rng() % unsigned(2 * noise + 1)) - noise;
      img.at(x, y) = std::uint8_t(std::clamp(v + n, 0, 255));
    }
  return img;
}

}  // namespace dub4::test
