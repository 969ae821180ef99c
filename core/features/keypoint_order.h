#pragma once
// The one strength order of the feature code, total and deterministic: higher score first, then
// smaller y, then smaller x. FAST's capacity policy and grid bucketing both use it.
#include "core/features/keypoint.h"

namespace dub4 {

inline bool stronger_keypoint(const Keypoint& a, const Keypoint& b) {
  if (a.score != b.score) return a.score > b.score;
  return a.y != b.y ? a.y < b.y : a.x < b.x;
}

}  // namespace dub4
