#pragma once
// A landmark as a map node holds it (thesis §2.3.2, §6.2.4): a homogeneous position (x, y, z, w) in
// the node's vehicle frame, w = 0 for a point at infinity, with its feature type and descriptor. The
// host's SQLite map and the pod's bundle both decode into this.
#include <Eigen/Core>
#include <cstddef>
#include <cstdint>

#include "core/features/keypoint.h"
#include "core/geometry/association.h"

namespace dub4 {

struct MapLandmark {
  Eigen::Vector4f X = Eigen::Vector4f(0, 0, 0, 1);
  FeatureType type = FeatureType::BriefGray;
  FeatureDescriptor descriptor;
};

// How many bytes of a landmark's descriptor its cue uses (what maps store): BRIEF's 256 bits, SURF's
// 64 int8 values; 0 for a type without a point descriptor.
constexpr std::size_t stored_descriptor_bytes(FeatureType t) {
  return is_surf(t) ? sizeof(SurfDescriptor) : int(t) < kPointCueCount ? sizeof(Descriptor256) : 0;
}
constexpr std::size_t kMaxStoredDescriptorBytes = sizeof(SurfDescriptor);

// The stored form: brief words little-endian, SURF values as bytes (two's complement).
inline void store_descriptor(FeatureType t, const FeatureDescriptor& d, std::uint8_t* out) {
  if (is_surf(t)) {
    for (std::size_t i = 0; i < d.surf.v.size(); ++i) out[i] = std::uint8_t(d.surf.v[i]);
  } else if (int(t) < kPointCueCount) {
    for (std::size_t w = 0; w < d.brief.bits.size(); ++w)
      for (int i = 0; i < 8; ++i) out[8 * w + std::size_t(i)] = std::uint8_t(d.brief.bits[w] >> (8 * i));
  }
}
inline void load_descriptor(FeatureType t, const std::uint8_t* in, FeatureDescriptor& d) {
  d = FeatureDescriptor();
  if (is_surf(t)) {
    for (std::size_t i = 0; i < d.surf.v.size(); ++i) d.surf.v[i] = std::int8_t(in[i]);
  } else if (int(t) < kPointCueCount) {
    for (std::size_t w = 0; w < d.brief.bits.size(); ++w) {
      std::uint64_t v = 0;
      for (int i = 0; i < 8; ++i) v |= std::uint64_t(in[8 * w + std::size_t(i)]) << (8 * i);
      d.brief.bits[w] = v;
    }
  }
}

}  // namespace dub4
