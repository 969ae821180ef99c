#pragma once
// Baked, tileable reflectance textures with a mip chain. Texel values are spectral reflectances at the
// camera's three wavelengths (file channel order: R 620 nm, G 540 nm, B 470 nm), not display colours.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace dub4::sim {

class Texture {
 public:
  // `size` texels square covering `tile_m` metres; `gen(x, y)` gives reflectance for texel (x, y).
  template <typename Gen>
  Texture(int size, float tile_m, Gen gen) : tile_m_(tile_m) {
    Level base{size, std::vector<Eigen::Vector4f>(std::size_t(size) * size)};
    for (int y = 0; y < size; ++y)
      for (int x = 0; x < size; ++x) {
        const Eigen::Vector3f v = gen(x, y);
        base.texels[std::size_t(y) * size + x] = Eigen::Vector4f(v.x(), v.y(), v.z(), 0.0f);
      }
    levels_.push_back(std::move(base));
    build_mips();
  }
  Texture() = default;
  // Reflectance at (u, v) metres, filtered for a pixel footprint of `footprint_m` metres.
  Eigen::Vector3f sample(float u, float v, float footprint_m) const;
  float tile_m() const { return tile_m_; }

 private:
  struct Level {
    int size;
    std::vector<Eigen::Vector4f> texels;  // padded to 4 floats: one SIMD register per texel
  };
  void build_mips();
  float tile_m_ = 1;
  std::vector<Level> levels_;
};

enum class TextureKind : int {
  Asphalt, Pavement, Brick, Render, Stone, Foliage, Bark, Grass, RoofSlate, Paint, Concrete, Count
};

// Every texture the town uses, baked once at start-up (deterministic).
class TextureSet {
 public:
  TextureSet();
  const Texture& get(TextureKind k) const { return tex_[int(k)]; }

 private:
  std::vector<Texture> tex_;
};

}  // namespace dub4::sim
