#pragma once
// A place's bank of patch detectors (core/patch/patch_detector.h) as a single little-endian,
// versioned BLOB with a CRC-32, the way the host map stores it:
//   "DPTC" | u16 version (1) | u16 reserved (0) | u32 count | count x entry | u32 crc32 of everything before it.
// One entry (the pod bundle's node records hold the same entries, docs/MAP_BUNDLE.md):
//   f32 x, y, z, w (the landmark, in its place node's vehicle frame; w = 0: at infinity) |
//   u8 cells_w | u8 cells_h | u16 reserved (0) | f32 scale | f32 bias |
//   i8 w[cells_w * cells_h * kAcfChannels] (row-major over cells, the detector's order).
// Any window of at most kPatchMaxCells cells is accepted (mining makes 16x16 and 8x32).
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/patch/patch_detector.h"

namespace dub4::mapstore {

constexpr std::size_t kPatchEntryFixedBytes = 28;
constexpr std::size_t patch_entry_bytes(int cells) { return kPatchEntryFixedBytes + std::size_t(cells) * kAcfChannels; }
constexpr std::size_t kMaxPatchEntryBytes = patch_entry_bytes(kPatchMaxCells);

// Why a landmark cannot be stored (empty cells, more than kPatchMaxCells, a value not finite, a point
// at infinity without a direction), or nullptr when it can.
const char* patch_landmark_fault(const PatchLandmark& l);

// One entry into out (at least patch_entry_bytes(cells) long): its size. The landmark must be storable.
std::size_t encode_patch_entry(const PatchLandmark& l, std::uint8_t* out);
// The size of the entry at p (of `avail` bytes) from its cell counts, or 0 with why (too short, bad
// cell counts, reserved bytes set).
std::size_t patch_entry_size(const std::uint8_t* p, std::size_t avail, const char*& why);
// Decodes the entry at p: its size, or 0 with why (as patch_entry_size, or a value not finite).
// Weights past the detector's weight_count() are zeroed. Allocation-free.
std::size_t decode_patch_entry(const std::uint8_t* p, std::size_t avail, PatchLandmark& out, const char*& why);

// The bank as a BLOB; empty string on success, else what is wrong with which landmark.
std::string encode_patch_bank(const std::vector<PatchLandmark>& bank, std::vector<std::uint8_t>& blob);
// Empty string on success, else what is wrong (short, bad magic, version, size, checksum, an entry).
std::string decode_patch_bank(const std::uint8_t* data, std::size_t size, std::vector<PatchLandmark>& out);

}  // namespace dub4::mapstore
