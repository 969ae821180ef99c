#pragma once
// The pod's compressed experience map (docs/MAP_BUNDLE.md): only what localisation needs, little-endian,
// with a checksummed header, a node table, the graph in the very layout core searches (GraphEdge), path
// memory, and one quantised, checksummed record per node. Shared by the host writer and the pod loader.
#include <cstddef>
#include <cstdint>

#include "core/graph/graph_view.h"
#include "core/localise/map_landmark.h"

namespace dub4::mapstore::bundle {

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "the bundle is read in place on little-endian hosts");

constexpr char kMagic[8] = {'D', 'U', 'B', '4', 'M', 'A', 'P', '\x1a'};
// 2: every point cue (node records carry SURF's 64-byte descriptors and five per-type counts).
// Version 1 bundles (BRIEF-gray only) are refused: re-export them from the host map.
constexpr std::uint16_t kFormatVersion = 2;
constexpr std::uint32_t kMaxLandmarksPerNode = 65535;

struct Header {
  char magic[8];
  std::uint16_t format_version;
  std::uint16_t header_bytes;
  std::uint32_t flags;
  std::uint64_t map_revision;
  std::uint64_t calib_hash;
  std::uint32_t node_count;
  std::uint32_t edge_count;        // directed: every graph edge appears once from each end
  std::uint32_t experience_count;
  std::uint32_t max_node_landmarks;  // largest landmark count of any node: sizes the pod's read buffer
  std::uint64_t node_table_offset;   // node_count x NodeEntry
  std::uint64_t graph_offset;        // u32 offsets[node_count + 1], then edge_count x GraphEdge
  std::uint64_t path_offset;         // path_edge_count x PathEdge
  std::uint32_t path_edge_count;
  std::uint32_t node_table_crc;
  std::uint32_t graph_crc;
  std::uint32_t path_crc;
  std::uint64_t file_bytes;
  std::uint32_t landmark_count;  // over all nodes
  std::uint32_t header_crc;  // CRC-32 of every byte before it
};
static_assert(sizeof(Header) == 104 && offsetof(Header, header_crc) == 100, "bundle header layout");

struct NodeEntry {
  std::uint64_t record_offset;
  std::uint32_t record_bytes;
  std::uint32_t record_crc;
  std::uint32_t experience;  // index into the map's experiences, in build order
  std::uint32_t sequence;    // position along its experience
};
static_assert(sizeof(NodeEntry) == 24, "bundle node entry layout");

// A non-metric path-memory edge (thesis §5.3): on outing `path` the localiser moved from src to dst.
struct PathEdge {
  std::uint32_t path, src, dst;
};
static_assert(sizeof(PathEdge) == 12, "bundle path edge layout");

// Node record: u32 node | u16 count | u16 count_by_type[5] | f32 scale (metres per unit) |
// u8 at_infinity[(count + 7) / 8] (bit k: landmark k has w = 0) | i16 xyz[count][3] | descriptors,
// each stored_descriptor_bytes(type) long (32 for BRIEF, 64 for SURF). Landmarks are ordered by
// feature type. Finite points are stored as round(p / scale), scale the largest coordinate over 32767;
// points at infinity as their unit direction times 32767.
constexpr std::size_t kRecordFixedBytes = 20;
// The exact size of a record with these per-type counts.
std::size_t record_bytes(const std::uint16_t (&count_by_type)[kFeatureTypeCount]);
// The largest record of `count` landmarks, whatever their types: sizes read buffers.
constexpr std::size_t max_record_bytes(std::size_t count) {
  return kRecordFixedBytes + (count + 7) / 8 + count * (6 + kMaxStoredDescriptorBytes);
}

// Encodes into out (at least max_record_bytes(n) long) and sets `bytes` to the record's size; false if
// n is too large, a type is not a point cue, or a position is not finite.
// Landmarks must already be ordered by type.
bool encode_record(std::uint32_t node, const MapLandmark* lms, std::size_t n, std::uint8_t* out, std::size_t& bytes);
// Decodes a record checked by the caller's CRC; false (with a reason) if its contents are inconsistent.
bool decode_record(const std::uint8_t* rec, std::size_t bytes, std::uint32_t expected_node, MapLandmark* out,
                   std::size_t capacity, std::size_t& n, const char*& why);

}  // namespace dub4::mapstore::bundle
