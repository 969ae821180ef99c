#pragma once
// Point features: a detected corner and the descriptors of the point cues.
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

// SURF's upright 64-D descriptor (core/features/surf.h), L2-normalised and quantised to int8.
struct SurfDescriptor {
  alignas(16) std::array<std::int8_t, 64> v{};
};

// A point feature's descriptor, whichever cue made it (FeatureType says which member is meant):
// BRIEF's 256 bits, or SURF's 64 int8 values. One size for every cue, so that live features and map
// landmarks of all cues share one array.
struct FeatureDescriptor {
  union {
    Descriptor256 brief;
    SurfDescriptor surf;
  };
  FeatureDescriptor() : surf{} {}
  FeatureDescriptor(const Descriptor256& b) : surf{} { brief = b; }  // NOLINT: implicit, BRIEF is the common case
  FeatureDescriptor(const SurfDescriptor& s) : surf(s) {}            // NOLINT
};
static_assert(sizeof(FeatureDescriptor) == 64, "one descriptor size for all cues");

}  // namespace dub4
