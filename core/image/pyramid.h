#pragma once
// Half-size image pyramid over caller-owned storage. Each level averages 2x2 blocks of the one
// above (a box pre-filter: cheap, and enough for FAST on coarser levels).
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "core/image/image_view.h"

namespace dub4 {

// dst must be (src.width / 2) x (src.height / 2), rounded down: an odd last column or row is
// dropped. dst(x, y) = (sum of the 2x2 block at (2x, 2y) + 2) / 4. False on a shape mismatch.
bool downsample_half(ConstImageU8 src, ImageU8 dst);

constexpr int kMaxPyramidLevels = 8;

struct Pyramid {
  std::array<ConstImageU8, kMaxPyramidLevels> levels{};  // [0] is the base image itself
  int count = 0;
};

// Bytes that levels 1 .. levels-1 need, packed without padding (0 for a single level, and for a
// shape build_pyramid rejects: levels outside 1 .. kMaxPyramidLevels or a level left empty).
std::size_t pyramid_storage_size(int width, int height, int levels);

// Level 0 views `base` (no copy); the others are written into `storage`. False (out.count = 0)
// if the storage is too small or the shape is rejected.
bool build_pyramid(ConstImageU8 base, int levels, std::span<std::uint8_t> storage, Pyramid& out);

}  // namespace dub4
