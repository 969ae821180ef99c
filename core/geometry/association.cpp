#include "core/geometry/association.h"

#include <cstring>

namespace dub4 {

namespace {
constexpr const char* kNames[kFeatureTypeCount] = {"brief-gray", "brief-inv", "surf-gray", "surf-inv", "patch"};
}

const char* feature_type_name(FeatureType t) {
  const int i = int(t);
  return i >= 0 && i < kFeatureTypeCount ? kNames[i] : "unknown";
}

bool parse_feature_type(const char* name, FeatureType& out) {
  for (int i = 0; i < kFeatureTypeCount; ++i)
    if (std::strcmp(name, kNames[i]) == 0) {
      out = FeatureType(i);
      return true;
    }
  return false;
}

}  // namespace dub4
