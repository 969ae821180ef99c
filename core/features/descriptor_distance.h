#pragma once
// The distance between two descriptors of the same cue: Hamming bits for BRIEF, squared L2 of the
// int8 values for SURF (surf_distance2). The localiser's matcher and the closure finder use this.
#include "core/features/brief.h"
#include "core/features/keypoint.h"
#include "core/features/surf.h"
#include "core/geometry/association.h"

namespace dub4 {

inline int descriptor_distance(FeatureType t, const FeatureDescriptor& a, const FeatureDescriptor& b) {
  return is_surf(t) ? surf_distance2(a.surf, b.surf) : hamming(a.brief, b.brief);
}

}  // namespace dub4
