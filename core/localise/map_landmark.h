#pragma once
// A landmark as a map node holds it (thesis §2.3.2, §6.2.4): a homogeneous position (x, y, z, w) in
// the node's vehicle frame, w = 0 for a point at infinity, with its feature type and descriptor. The
// host's SQLite map and the pod's bundle both decode into this.
#include <Eigen/Core>

#include "core/features/keypoint.h"
#include "core/geometry/association.h"

namespace dub4 {

struct MapLandmark {
  Eigen::Vector4f X = Eigen::Vector4f(0, 0, 0, 1);
  FeatureType type = FeatureType::BriefGray;
  Descriptor256 descriptor;
};

}  // namespace dub4
