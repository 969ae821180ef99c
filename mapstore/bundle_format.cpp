#include "mapstore/bundle_format.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace dub4::mapstore::bundle {
namespace {
void put16(std::uint8_t* p, std::uint16_t v) { std::memcpy(p, &v, 2); }
std::uint16_t get16(const std::uint8_t* p) {
  std::uint16_t v;
  std::memcpy(&v, p, 2);
  return v;
}
std::int16_t quantise(float v) { return std::int16_t(std::lround(std::clamp(v, -32767.f, 32767.f))); }
}  // namespace

std::size_t record_bytes(const std::uint16_t (&by_type)[kFeatureTypeCount]) {
  std::size_t n = 0, desc = 0;
  for (int t = 0; t < kFeatureTypeCount; ++t) {
    n += by_type[t];
    desc += std::size_t(by_type[t]) * stored_descriptor_bytes(FeatureType(t));
  }
  return kRecordFixedBytes + (n + 7) / 8 + 6 * n + desc;
}

bool encode_record(std::uint32_t node, const MapLandmark* lms, std::size_t n, std::uint8_t* out, std::size_t& bytes) {
  bytes = 0;
  if (n > kMaxLandmarksPerNode) return false;
  std::uint16_t by_type[kFeatureTypeCount] = {};
  float extent = 0;
  for (std::size_t k = 0; k < n; ++k) {
    if (!lms[k].X.allFinite() || int(lms[k].type) >= kPointCueCount) return false;
    if (k > 0 && lms[k].type < lms[k - 1].type) return false;
    ++by_type[int(lms[k].type)];
    if (lms[k].X.w() != 0) extent = std::max(extent, (lms[k].X.head<3>() / lms[k].X.w()).cwiseAbs().maxCoeff());
  }
  const float scale = std::max(extent / 32767.f, 1e-6f);
  std::memcpy(out, &node, 4);
  put16(out + 4, std::uint16_t(n));
  for (int t = 0; t < kFeatureTypeCount; ++t) put16(out + 6 + 2 * t, by_type[t]);
  std::memcpy(out + 16, &scale, 4);
  std::uint8_t* inf = out + kRecordFixedBytes;
  std::memset(inf, 0, (n + 7) / 8);
  std::uint8_t* xyz = inf + (n + 7) / 8;
  std::uint8_t* desc = xyz + 6 * n;
  for (std::size_t k = 0; k < n; ++k) {
    const Eigen::Vector4f& X = lms[k].X;
    Eigen::Vector3f q;
    if (X.w() == 0) {
      inf[k / 8] |= std::uint8_t(1u << (k % 8));
      const float len = X.head<3>().norm();
      q = len > 0 ? Eigen::Vector3f(X.head<3>() / len * 32767.f) : Eigen::Vector3f::Zero();
    } else {
      q = X.head<3>() / X.w() / scale;
    }
    for (int i = 0; i < 3; ++i) {
      const std::int16_t v = quantise(q[i]);
      std::memcpy(xyz + 6 * k + 2 * i, &v, 2);
    }
    store_descriptor(lms[k].type, lms[k].descriptor, desc);
    desc += stored_descriptor_bytes(lms[k].type);
  }
  bytes = std::size_t(desc - out);
  return true;
}

bool decode_record(const std::uint8_t* rec, std::size_t bytes, std::uint32_t expected_node, MapLandmark* out,
                   std::size_t capacity, std::size_t& n, const char*& why) {
  n = 0;
  if (bytes < kRecordFixedBytes) return why = "record shorter than its header", false;
  std::uint32_t node;
  std::memcpy(&node, rec, 4);
  const std::size_t count = get16(rec + 4);
  if (node != expected_node) return why = "record belongs to another node", false;
  std::uint16_t by_type[kFeatureTypeCount];
  std::size_t type_total = 0;
  for (int t = 0; t < kFeatureTypeCount; ++t) type_total += by_type[t] = get16(rec + 6 + 2 * t);
  if (type_total != count) return why = "feature-type counts do not add up", false;
  if (by_type[int(FeatureType::Patch)] != 0) return why = "record holds landmarks of a type without a point descriptor", false;
  if (record_bytes(by_type) != bytes) return why = "record size does not match its landmark counts", false;
  if (count > capacity) return why = "node has more landmarks than the cache slot holds", false;
  float scale;
  std::memcpy(&scale, rec + 16, 4);
  if (!(scale > 0) || !std::isfinite(scale)) return why = "bad quantisation scale", false;
  const std::uint8_t* inf = rec + kRecordFixedBytes;
  const std::uint8_t* xyz = inf + (count + 7) / 8;
  const std::uint8_t* desc = xyz + 6 * count;
  std::size_t k = 0;
  for (int t = 0; t < kFeatureTypeCount; ++t)
    for (std::size_t m = by_type[t]; m > 0; --m, ++k) {
      std::int16_t q[3];
      std::memcpy(q, xyz + 6 * k, 6);
      const bool at_infinity = inf[k / 8] >> (k % 8) & 1u;
      const float s = at_infinity ? 1.f / 32767.f : scale;
      out[k].X = Eigen::Vector4f(q[0] * s, q[1] * s, q[2] * s, at_infinity ? 0.f : 1.f);
      out[k].type = FeatureType(t);
      load_descriptor(FeatureType(t), desc, out[k].descriptor);
      desc += stored_descriptor_bytes(FeatureType(t));
    }
  n = count;
  return true;
}

}  // namespace dub4::mapstore::bundle
