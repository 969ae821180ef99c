#pragma once
// The pod's compressed experience map (docs/MAP_BUNDLE.md): only what localisation needs, little-endian,
// with a checksummed header, a node table, the graph in the very layout core searches (GraphEdge), path
// memory, one quantised, checksummed record per node (its point landmarks, its reference to a place,
// and a place's patch detectors), and the place-recognition section (the vocabulary, the Chow–Liu tree
// and the FAB-MAP place index, read in place). Shared by the host writer and the pod loader.
// A bundle is never rewritten in place: an update writes a new file, fsyncs and verifies it, and
// renames it over the old name; a running pod keeps the file it mapped until its next start
// (docs/HARDENING.md, "The map update protocol"; mapstore/map_bundle.h).
#include <Eigen/Core>
#include <cstddef>
#include <cstdint>

#include "core/graph/graph_view.h"
#include "core/localise/map_landmark.h"
#include "core/patch/patch_detector.h"
#include "core/place/fabmap.h"
#include "core/place/vocabulary.h"
#include "mapstore/patch_blob.h"

namespace dub4::mapstore::bundle {

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "the bundle is read in place on little-endian hosts");

constexpr char kMagic[8] = {'D', 'U', 'B', '4', 'M', 'A', 'P', '\x1a'};
// 2: every point cue (node records carry SURF's 64-byte descriptors and five per-type counts).
// 3: the patch detectors (every record ends with its place reference, a place's with its bank).
// 4: the place-recognition section (vocabulary, Chow–Liu tree, each node's words, the inverted index).
// Older bundles (1: BRIEF-gray only; 2: no patch detectors; 3: no place recognition) are refused:
// re-export them from the host map.
constexpr std::uint16_t kFormatVersion = 4;
constexpr std::uint64_t kPlaceSectionAlign = 16;  // alignof(VocabNode): the section is read in place
constexpr std::uint32_t kMaxLandmarksPerNode = 65535;  // point landmarks and patch detectors together
constexpr std::uint32_t kNoPlace = 0xFFFFFFFFu;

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
  std::uint32_t landmark_count;      // point landmarks over all nodes
  std::uint32_t max_node_patches;    // largest patch bank of a place: sizes the pod's bank slots
  std::uint32_t patch_count;         // patch detectors over all places
  std::uint32_t patch_place_count;   // nodes holding a patch bank
  // The place-recognition section (every count and size 0, place_offset == file_bytes: none).
  std::uint32_t vocab_node_count;    // VocabNode records
  std::uint32_t vocab_word_count;    // the vocabulary's words (= ChowLiuNode records)
  std::uint32_t place_word_count;    // entries of place_words (= of word_places): every node's words
  std::uint32_t vocabulary_crc;
  std::uint64_t place_offset;        // kPlaceSectionAlign-aligned; the section runs to the end of the file
  std::uint64_t vocabulary_bytes;    // vocab_node_count x 80
  std::uint64_t tree_bytes;          // vocab_word_count x 16
  std::uint64_t place_words_bytes;   // u32 place_begin[node_count + 1], u32 place_words[place_word_count]
  std::uint64_t inverted_index_bytes;  // u32 word_begin[vocab_word_count + 1], u32 word_places[place_word_count]
  std::uint32_t tree_crc;
  std::uint32_t place_words_crc;
  std::uint32_t inverted_index_crc;
  std::uint32_t header_crc;  // CRC-32 of every byte before it
};
static_assert(sizeof(Header) == 184 && offsetof(Header, header_crc) == 180 && offsetof(Header, max_node_patches) == 100 &&
                  offsetof(Header, place_offset) == 128,
              "bundle header layout");

// The place-recognition section's parts, as offsets from the file's start (from a header whose sizes
// agree with its counts: place_section_fault).
struct PlaceSectionLayout {
  std::uint64_t vocabulary, tree, place_begin, place_words, word_begin, word_places, end;
};
PlaceSectionLayout place_section_layout(const Header& h);
// Why the header's section sizes disagree with its counts, or nullptr.
const char* place_section_fault(const Header& h);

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

// A node's place (docs/MAP_BUNDLE.md): the node whose patch detectors an attempt on it uses, and the
// rigid transform of that place's vehicle frame into this node's, 3x4 [R | t].
struct PatchRef {
  std::uint32_t place = kNoPlace;  // node index; kNoPlace: none
  Eigen::Matrix<float, 3, 4> T_node_place = Eigen::Matrix<float, 3, 4>::Identity();
};

// Node record: u32 node | u16 count | u16 count_by_type[5] | f32 scale (metres per unit) |
// u8 at_infinity[(n + 7) / 8] (bit k: point landmark k has w = 0) | i16 xyz[n][3] | descriptors,
// each stored_descriptor_bytes(type) long (32 for BRIEF, 64 for SURF) | u32 place | f32 T_node_place[12]
// (3x4 row-major) | count_by_type[patch] patch entries (patch_blob.h), only in a place's record.
// count is the sum of the per-type counts; n = count - count_by_type[patch] point landmarks, ordered by
// feature type. Finite points are stored as round(p / scale), scale the largest coordinate over 32767;
// points at infinity as their unit direction times 32767.
constexpr std::size_t kRecordFixedBytes = 20;
constexpr std::size_t kPatchRefBytes = 4 + 12 * 4;
// The exact size of a record with these per-type counts, without its patch entries.
std::size_t record_point_bytes(const std::uint16_t (&count_by_type)[kFeatureTypeCount]);
// The largest record of `landmarks` point landmarks and `patches` patch detectors, whatever their
// types and windows: sizes read buffers.
constexpr std::size_t max_record_bytes(std::size_t landmarks, std::size_t patches) {
  return kRecordFixedBytes + (landmarks + 7) / 8 + landmarks * (6 + kMaxStoredDescriptorBytes) + kPatchRefBytes +
         patches * kMaxPatchEntryBytes;
}

// Encodes into out (at least max_record_bytes(n, n_patches) long) and sets `bytes` to the record's
// size; false if there are too many, a type is not a point cue, a position is not finite, the place
// transform is not finite, or a patch landmark cannot be stored (patch_landmark_fault).
// Landmarks must already be ordered by type.
bool encode_record(std::uint32_t node, const MapLandmark* lms, std::size_t n, const PatchRef& ref,
                   const PatchLandmark* patches, std::size_t n_patches, std::uint8_t* out, std::size_t& bytes);
// Decodes a record checked by the caller's CRC: its point landmarks into out (capacity), its place
// reference and how many patch detectors it holds (walking their entries' sizes, not decoding them);
// false (with a reason) if its contents are inconsistent, the place is not a node of the bundle
// (node_count), or its transform is not rigid.
bool decode_record(const std::uint8_t* rec, std::size_t bytes, std::uint32_t expected_node, std::uint32_t node_count,
                   MapLandmark* out, std::size_t capacity, std::size_t& n, PatchRef& ref, std::size_t& n_patches,
                   const char*& why);
// The patch detectors of a record decode_record accepted, into out (capacity); false with a reason.
bool decode_record_patches(const std::uint8_t* rec, std::size_t bytes, PatchLandmark* out, std::size_t capacity,
                           std::size_t& n_patches, const char*& why);

}  // namespace dub4::mapstore::bundle
