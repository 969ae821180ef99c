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

std::size_t record_point_bytes(const std::uint16_t (&by_type)[kFeatureTypeCount]) {
  std::size_t n = 0, desc = 0;
  for (int t = 0; t < kPointCueCount; ++t) {
    n += by_type[t];
    desc += std::size_t(by_type[t]) * stored_descriptor_bytes(FeatureType(t));
  }
  return kRecordFixedBytes + (n + 7) / 8 + 6 * n + desc + kPatchRefBytes;
}

PlaceSectionLayout place_section_layout(const Header& h) {
  PlaceSectionLayout l{};
  l.vocabulary = h.place_offset;
  l.tree = l.vocabulary + h.vocabulary_bytes;
  l.place_begin = l.tree + h.tree_bytes;
  l.place_words = l.place_begin + (std::uint64_t(h.node_count) + 1) * 4;
  l.word_begin = l.place_begin + h.place_words_bytes;
  l.word_places = l.word_begin + (std::uint64_t(h.vocab_word_count) + 1) * 4;
  l.end = l.word_begin + h.inverted_index_bytes;
  return l;
}

const char* place_section_fault(const Header& h) {
  if (h.vocab_node_count == 0)
    return h.vocab_word_count || h.place_word_count || h.vocabulary_bytes || h.tree_bytes || h.place_words_bytes ||
                   h.inverted_index_bytes
               ? "place-recognition sizes without a vocabulary"
               : nullptr;
  if (h.place_offset % kPlaceSectionAlign) return "place-recognition section not aligned";
  if (h.vocab_word_count == 0 || h.vocab_word_count > h.vocab_node_count) return "vocabulary word count out of range";
  if (h.vocabulary_bytes != std::uint64_t(h.vocab_node_count) * sizeof(VocabNode) ||
      h.tree_bytes != std::uint64_t(h.vocab_word_count) * sizeof(ChowLiuNode) ||
      h.place_words_bytes != (std::uint64_t(h.node_count) + 1 + h.place_word_count) * 4 ||
      h.inverted_index_bytes != (std::uint64_t(h.vocab_word_count) + 1 + h.place_word_count) * 4)
    return "place-recognition section sizes do not match its counts";
  return nullptr;
}

bool encode_record(std::uint32_t node, const MapLandmark* lms, std::size_t n, const PatchRef& ref,
                   const PatchLandmark* patches, std::size_t n_patches, std::uint8_t* out, std::size_t& bytes) {
  bytes = 0;
  if (n + n_patches > kMaxLandmarksPerNode || !ref.T_node_place.allFinite()) return false;
  std::uint16_t by_type[kFeatureTypeCount] = {};
  float extent = 0;
  for (std::size_t k = 0; k < n; ++k) {
    if (!lms[k].X.allFinite() || int(lms[k].type) >= kPointCueCount) return false;
    if (k > 0 && lms[k].type < lms[k - 1].type) return false;
    ++by_type[int(lms[k].type)];
    if (lms[k].X.w() != 0) extent = std::max(extent, (lms[k].X.head<3>() / lms[k].X.w()).cwiseAbs().maxCoeff());
  }
  for (std::size_t k = 0; k < n_patches; ++k)
    if (patch_landmark_fault(patches[k])) return false;
  by_type[int(FeatureType::Patch)] = std::uint16_t(n_patches);
  const float scale = std::max(extent / 32767.f, 1e-6f);
  std::memcpy(out, &node, 4);
  put16(out + 4, std::uint16_t(n + n_patches));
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
  std::uint8_t* p = desc;
  std::memcpy(p, &ref.place, 4);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) std::memcpy(p + 4 + 4 * (r * 4 + c), &ref.T_node_place(r, c), 4);
  p += kPatchRefBytes;
  for (std::size_t k = 0; k < n_patches; ++k) p += encode_patch_entry(patches[k], p);
  bytes = std::size_t(p - out);
  return true;
}

namespace {

// The record's fixed part: per-type counts that add up, within the record's size.
bool record_counts(const std::uint8_t* rec, std::size_t bytes, std::uint16_t (&by_type)[kFeatureTypeCount],
                   std::size_t& points, const char*& why) {
  if (bytes < kRecordFixedBytes) return why = "record shorter than its header", false;
  const std::size_t count = get16(rec + 4);
  std::size_t type_total = 0;
  for (int t = 0; t < kFeatureTypeCount; ++t) type_total += by_type[t] = get16(rec + 6 + 2 * t);
  if (type_total != count) return why = "feature-type counts do not add up", false;
  points = count - by_type[int(FeatureType::Patch)];
  if (record_point_bytes(by_type) > bytes) return why = "record size does not match its landmark counts", false;
  return true;
}

}  // namespace

bool decode_record(const std::uint8_t* rec, std::size_t bytes, std::uint32_t expected_node, std::uint32_t node_count,
                   MapLandmark* out, std::size_t capacity, std::size_t& n, PatchRef& ref, std::size_t& n_patches,
                   const char*& why) {
  n = 0, n_patches = 0;
  ref = PatchRef{};
  std::uint16_t by_type[kFeatureTypeCount];
  std::size_t count = 0;
  if (!record_counts(rec, bytes, by_type, count, why)) return false;
  std::uint32_t node;
  std::memcpy(&node, rec, 4);
  if (node != expected_node) return why = "record belongs to another node", false;
  // The patch entries fill the rest of the record exactly.
  const std::uint8_t* p = rec + record_point_bytes(by_type);
  const std::uint8_t* const end = rec + bytes;
  for (std::size_t k = by_type[int(FeatureType::Patch)]; k > 0; --k) {
    const std::size_t size = patch_entry_size(p, std::size_t(end - p), why);
    if (size == 0) return false;
    p += size;
  }
  if (p != end) return why = "record size does not match its landmark counts", false;
  if (count > capacity) return why = "node has more landmarks than the cache slot holds", false;
  float scale;
  std::memcpy(&scale, rec + 16, 4);
  if (!(scale > 0) || !std::isfinite(scale)) return why = "bad quantisation scale", false;
  const std::uint8_t* inf = rec + kRecordFixedBytes;
  const std::uint8_t* xyz = inf + (count + 7) / 8;
  const std::uint8_t* desc = xyz + 6 * count;
  std::size_t k = 0;
  for (int t = 0; t < kPointCueCount; ++t)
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
  std::memcpy(&ref.place, desc, 4);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) std::memcpy(&ref.T_node_place(r, c), desc + 4 + 4 * (r * 4 + c), 4);
  if (ref.place != kNoPlace && ref.place >= node_count) return why = "place reference outside the map", false;
  const Eigen::Matrix3f R = ref.T_node_place.leftCols<3>();
  if (!ref.T_node_place.allFinite() || (R.transpose() * R - Eigen::Matrix3f::Identity()).cwiseAbs().maxCoeff() > 1e-4f ||
      R.determinant() < 0)
    return why = "place transform is not rigid", false;
  n = count;
  n_patches = by_type[int(FeatureType::Patch)];
  return true;
}

bool decode_record_patches(const std::uint8_t* rec, std::size_t bytes, PatchLandmark* out, std::size_t capacity,
                           std::size_t& n_patches, const char*& why) {
  n_patches = 0;
  std::uint16_t by_type[kFeatureTypeCount];
  std::size_t points = 0;
  if (!record_counts(rec, bytes, by_type, points, why)) return false;
  const std::size_t count = by_type[int(FeatureType::Patch)];
  if (count > capacity) return why = "place has more patch detectors than the cache slot holds", false;
  const std::uint8_t* p = rec + record_point_bytes(by_type);
  const std::uint8_t* const end = rec + bytes;
  for (std::size_t k = 0; k < count; ++k) {
    const std::size_t size = decode_patch_entry(p, std::size_t(end - p), out[k], why);
    if (size == 0) return false;
    p += size;
  }
  if (p != end) return why = "record size does not match its landmark counts", false;
  n_patches = count;
  return true;
}

}  // namespace dub4::mapstore::bundle
