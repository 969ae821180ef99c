#pragma once
// Point features: a detected corner and its 256-bit binary descriptor.
#include <array>
#include <cstdint>

namespace dub4 {

struct Keypoint {
  float x = 0, y = 0;  // pixel coordinates, pixel centres at integers
  float score = 0;     // FAST score: higher is stronger
};

struct Descriptor256 {
  std::array<std::uint64_t, 4> bits{};
};

}  // namespace dub4
