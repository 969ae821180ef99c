#pragma once
// The place-recognition vocabulary as the host stores it (docs/PLACE_RECOGNITION.md): the visual
// vocabulary's tree of SURF-descriptor centres (core/place/vocabulary.h), the Chow–Liu tree over its
// words (core/place/chow_liu.h) and a short provenance text (what it was trained on), little-endian,
// one CRC-32 per section. `dub4-map vocab` writes it (a .d4voc file); the host map keeps the same bytes
// in its `vocabulary` table (map_db.h), and the pod bundle carries its two arrays (bundle_format.h).
//
//   header (64 bytes):
//     0  u8[8] magic "DUB4VOC\x1a"     8  u16 version (1)        10 u16 header bytes (64)
//     12 u32 vocabulary node count     16 u32 word count          20 u32 provenance bytes
//     24 u64 nodes offset (64)         32 u64 tree offset         40 u64 provenance offset
//     48 u32 CRC-32 of the nodes       52 u32 CRC-32 of the tree  56 u32 CRC-32 of the provenance
//     60 u32 CRC-32 of bytes 0-59
//   node_count x VocabNode (80 bytes), word_count x ChowLiuNode (16 bytes), the provenance (UTF-8, no
//   terminator); the file ends with it.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/place/chow_liu.h"
#include "core/place/vocabulary.h"
#include "mapstore/map_db.h"

namespace dub4::mapstore {

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "vocabulary files are little-endian");

constexpr char kVocabularyMagic[8] = {'D', 'U', 'B', '4', 'V', 'O', 'C', '\x1a'};
constexpr std::uint16_t kVocabularyVersion = 1;
constexpr std::size_t kVocabularyHeaderBytes = 64;
constexpr std::uint32_t kMaxVocabularyNodes = 1u << 24;   // far above any branching^depth we train
constexpr std::uint32_t kMaxProvenanceBytes = 1u << 16;

struct PlaceVocabulary {
  Vocabulary vocabulary;
  std::vector<ChowLiuNode> tree;  // vocabulary.word_count records
  std::string provenance;         // what it was trained on, how
  VocabularyView view() const { return vocabulary.view(); }
};

// Why a vocabulary cannot be stored (check_vocabulary, check_chow_liu, a tree of another size, a
// provenance too long), or the empty string.
std::string vocabulary_fault(const PlaceVocabulary& v);

// The stored bytes; fails with vocabulary_fault's reason.
Result encode_vocabulary(const PlaceVocabulary& v, std::vector<std::uint8_t>& out);
// Decodes and checks (magic, version, sizes, every section's CRC, then check_vocabulary and
// check_chow_liu); `name` prefixes every message (the file, or "map vocabulary").
Result decode_vocabulary(const std::uint8_t* data, std::size_t size, const std::string& name, PlaceVocabulary& out);

// Files: written as PATH.partial, fsync'd and renamed, so a failed write leaves any old file in place.
Result write_vocabulary_file(const std::string& path, const PlaceVocabulary& v);
Result read_vocabulary_file(const std::string& path, PlaceVocabulary& out);

// A node's words (sorted, unique): the vocabulary words of its SURF landmarks (both SURF cues; other
// types are skipped). scratch holds the descriptors between calls (no allocation once it is large
// enough).
void landmark_words(const VocabularyView& v, const MapLandmark* landmarks, std::size_t n,
                    std::vector<SurfDescriptor>& scratch, std::vector<std::uint32_t>& words);

}  // namespace dub4::mapstore
