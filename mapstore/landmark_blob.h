#pragma once
// One node's landmarks as a single little-endian, versioned BLOB with a CRC-32:
//   "DLMK" | u16 version (2) | u16 reserved | u32 count | count x { f32 x, y, z, w | u8 type |
//   u8[3] pad | descriptor, stored_descriptor_bytes(type) long (32 BRIEF, 64 SURF) } |
//   u32 crc32 of everything before it.
// Positions are in the node's vehicle frame, homogeneous (w = 0: a point at infinity). Version 1
// (every descriptor 32 bytes: BRIEF only, before the point cues) still decodes.
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/localise/map_landmark.h"

namespace dub4::mapstore {

using StoredLandmark = MapLandmark;

std::vector<std::uint8_t> encode_landmarks(const std::vector<StoredLandmark>& lms);
// The same BLOB into a caller's buffer, without allocating (the pod journal's writer): its size, or 0
// when it needs more than `capacity` bytes (landmark_blob_size), or a type has no point descriptor.
std::size_t encode_landmarks(const StoredLandmark* lms, std::size_t count, std::uint8_t* out, std::size_t capacity);
std::size_t landmark_blob_size(const StoredLandmark* lms, std::size_t count);
std::size_t max_landmark_blob_size(std::size_t count);  // whatever the types
// Empty string on success, else what is wrong (bad magic, version, size, checksum).
std::string decode_landmarks(const std::uint8_t* data, std::size_t size, std::vector<StoredLandmark>& out);

}  // namespace dub4::mapstore
