#include "mapstore/landmark_blob.h"

#include <algorithm>
#include <cstring>

#include "core/common/crc32.h"

namespace dub4::mapstore {
namespace {

constexpr std::uint16_t kVersion = 2;
constexpr std::size_t kHeader = 12, kEntryFixed = 16 + 4, kEntryV1 = kEntryFixed + 32, kTrailer = 4;

// Explicit little-endian (de)serialisation, so the blob is the same on every host.
std::uint32_t get_u32(const std::uint8_t* p) {
  return std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 | std::uint32_t(p[3]) << 24;
}
float get_f32(const std::uint8_t* p) {
  const std::uint32_t v = get_u32(p);
  float f;
  std::memcpy(&f, &v, 4);
  return f;
}

}  // namespace

std::size_t landmark_blob_size(const StoredLandmark* lms, std::size_t count) {
  std::size_t n = kHeader + kTrailer;
  for (std::size_t k = 0; k < count; ++k) n += kEntryFixed + stored_descriptor_bytes(lms[k].type);
  return n;
}

std::size_t max_landmark_blob_size(std::size_t count) {
  return kHeader + count * (kEntryFixed + kMaxStoredDescriptorBytes) + kTrailer;
}

std::size_t encode_landmarks(const StoredLandmark* lms, std::size_t count, std::uint8_t* out, std::size_t capacity) {
  for (std::size_t k = 0; k < count; ++k)
    if (int(lms[k].type) >= kPointCueCount) return 0;
  const std::size_t size = landmark_blob_size(lms, count);
  if (capacity < size) return 0;
  std::uint8_t* b = out;
  const auto put_u32 = [&b](std::uint32_t v) {
    for (int i = 0; i < 4; ++i) *b++ = std::uint8_t(v >> (8 * i));
  };
  const std::uint8_t head[8] = {'D', 'L', 'M', 'K', std::uint8_t(kVersion & 0xFF), std::uint8_t(kVersion >> 8), 0, 0};
  b = std::copy(head, head + 8, b);
  put_u32(std::uint32_t(count));
  for (std::size_t k = 0; k < count; ++k) {
    const StoredLandmark& l = lms[k];
    for (int i = 0; i < 4; ++i) {
      std::uint32_t v;
      std::memcpy(&v, &l.X[i], 4);
      put_u32(v);
    }
    *b++ = std::uint8_t(l.type), *b++ = 0, *b++ = 0, *b++ = 0;
    store_descriptor(l.type, l.descriptor, b);
    b += stored_descriptor_bytes(l.type);
  }
  put_u32(crc32(out, size - kTrailer));
  return size;
}

std::vector<std::uint8_t> encode_landmarks(const std::vector<StoredLandmark>& lms) {
  std::vector<std::uint8_t> b(landmark_blob_size(lms.data(), lms.size()));
  if (!encode_landmarks(lms.data(), lms.size(), b.data(), b.size())) b.clear();
  return b;
}

std::string decode_landmarks(const std::uint8_t* p, std::size_t size, std::vector<StoredLandmark>& out) {
  out.clear();
  if (size < kHeader + kTrailer) return "landmark blob too short";
  if (std::memcmp(p, "DLMK", 4) != 0) return "landmark blob: bad magic";
  const unsigned version = unsigned(p[4]) | unsigned(p[5]) << 8;
  if (version != 1 && version != kVersion) return "landmark blob: unsupported version " + std::to_string(version);
  const std::uint32_t count = get_u32(p + 8);
  const std::string mismatch = "landmark blob: size " + std::to_string(size) + " does not match " + std::to_string(count) + " landmarks";
  if (version == 1 ? size != kHeader + std::size_t(count) * kEntryV1 + kTrailer
                   : size < kHeader + std::size_t(count) * (kEntryFixed + sizeof(Descriptor256)) + kTrailer)
    return mismatch;
  if (crc32(p, size - kTrailer) != get_u32(p + size - kTrailer)) return "landmark blob: checksum mismatch";
  out.resize(count);
  const std::uint8_t* q = p + kHeader;
  const std::uint8_t* end = p + size - kTrailer;
  for (std::uint32_t k = 0; k < count; ++k) {
    if (std::size_t(end - q) < kEntryFixed) return mismatch;
    for (int i = 0; i < 4; ++i) out[k].X[i] = get_f32(q + 4 * i);
    // Version 1 knew BRIEF only: every entry holds a 32-byte descriptor.
    if (q[16] >= kPointCueCount || (version == 1 && q[16] != 0)) return "landmark blob: unknown feature type";
    out[k].type = FeatureType(q[16]);
    const std::size_t d = version == 1 ? 32 : stored_descriptor_bytes(out[k].type);
    if (std::size_t(end - q) < kEntryFixed + d) return mismatch;
    load_descriptor(out[k].type, q + kEntryFixed, out[k].descriptor);
    q += kEntryFixed + d;
  }
  if (q != end) return mismatch;
  return "";
}

}  // namespace dub4::mapstore
