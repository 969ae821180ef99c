#include "mapstore/vocabulary_file.h"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "core/common/crc32.h"

namespace dub4::mapstore {
namespace {

struct FileHeader {
  char magic[8];
  std::uint16_t version;
  std::uint16_t header_bytes;
  std::uint32_t node_count;
  std::uint32_t word_count;
  std::uint32_t provenance_bytes;
  std::uint64_t nodes_offset;
  std::uint64_t tree_offset;
  std::uint64_t provenance_offset;
  std::uint32_t nodes_crc;
  std::uint32_t tree_crc;
  std::uint32_t provenance_crc;
  std::uint32_t header_crc;  // of every byte before it
};
static_assert(sizeof(FileHeader) == kVocabularyHeaderBytes && offsetof(FileHeader, header_crc) == 60,
              "vocabulary file header layout");
static_assert(kVocabularyHeaderBytes % alignof(VocabNode) == 0, "the nodes follow the header, aligned");

}  // namespace

std::string vocabulary_fault(const PlaceVocabulary& v) {
  const VocabularyView view = v.view();
  if (view.node_count == 0) return "the vocabulary is empty";
  if (view.node_count > kMaxVocabularyNodes) return "the vocabulary has more than 2^24 nodes";
  if (const char* why = check_vocabulary(view)) return std::string("vocabulary: ") + why;
  if (v.tree.size() != view.word_count)
    return "the Chow-Liu tree has " + std::to_string(v.tree.size()) + " words, the vocabulary " +
           std::to_string(view.word_count);
  if (const char* why = check_chow_liu(v.tree.data(), view.word_count)) return std::string("Chow-Liu tree: ") + why;
  if (v.provenance.size() > kMaxProvenanceBytes) return "the provenance text is longer than 64 KiB";
  return {};
}

Result encode_vocabulary(const PlaceVocabulary& v, std::vector<std::uint8_t>& out) {
  out.clear();
  if (const std::string why = vocabulary_fault(v); !why.empty()) return Result::error("cannot store the vocabulary: " + why);
  FileHeader h{};
  std::memcpy(h.magic, kVocabularyMagic, 8);
  h.version = kVocabularyVersion;
  h.header_bytes = kVocabularyHeaderBytes;
  h.node_count = std::uint32_t(v.vocabulary.nodes.size());
  h.word_count = v.vocabulary.word_count;
  h.provenance_bytes = std::uint32_t(v.provenance.size());
  const std::size_t nodes_bytes = v.vocabulary.nodes.size() * sizeof(VocabNode);
  const std::size_t tree_bytes = v.tree.size() * sizeof(ChowLiuNode);
  h.nodes_offset = kVocabularyHeaderBytes;
  h.tree_offset = h.nodes_offset + nodes_bytes;
  h.provenance_offset = h.tree_offset + tree_bytes;
  h.nodes_crc = crc32(v.vocabulary.nodes.data(), nodes_bytes);
  h.tree_crc = crc32(v.tree.data(), tree_bytes);
  h.provenance_crc = crc32(v.provenance.data(), v.provenance.size());
  h.header_crc = crc32(&h, offsetof(FileHeader, header_crc));
  out.resize(h.provenance_offset + v.provenance.size());
  std::memcpy(out.data(), &h, sizeof h);
  std::memcpy(out.data() + h.nodes_offset, v.vocabulary.nodes.data(), nodes_bytes);
  std::memcpy(out.data() + h.tree_offset, v.tree.data(), tree_bytes);
  std::memcpy(out.data() + h.provenance_offset, v.provenance.data(), v.provenance.size());
  return {};
}

Result decode_vocabulary(const std::uint8_t* data, std::size_t size, const std::string& name, PlaceVocabulary& out) {
  out = PlaceVocabulary{};
  const auto fail = [&](const std::string& what) { return Result::error(name + ": " + what); };
  if (size < 10 || std::memcmp(data, kVocabularyMagic, 8) != 0)
    return fail(std::string("not a dub4 vocabulary (") + (size < 10 ? "too short" : "bad magic") + ")");
  FileHeader h{};
  std::memcpy(&h.version, data + 8, 2);
  if (h.version != kVocabularyVersion)
    return fail("vocabulary format version " + std::to_string(h.version) + ", this build reads " +
                std::to_string(kVocabularyVersion) + ": retrain it with `dub4-map vocab`");
  if (size < sizeof h) return fail("truncated: " + std::to_string(size) + " bytes, shorter than the header");
  std::memcpy(&h, data, sizeof h);
  if (crc32(&h, offsetof(FileHeader, header_crc)) != h.header_crc) return fail("header checksum mismatch");
  if (h.header_bytes != kVocabularyHeaderBytes || h.node_count == 0 || h.node_count > kMaxVocabularyNodes ||
      h.word_count == 0 || h.word_count > h.node_count || h.provenance_bytes > kMaxProvenanceBytes)
    return fail("header sizes out of range (" + std::to_string(h.node_count) + " nodes, " + std::to_string(h.word_count) +
                " words, " + std::to_string(h.provenance_bytes) + " provenance bytes)");
  const std::uint64_t nodes_bytes = std::uint64_t(h.node_count) * sizeof(VocabNode);
  const std::uint64_t tree_bytes = std::uint64_t(h.word_count) * sizeof(ChowLiuNode);
  if (h.nodes_offset != kVocabularyHeaderBytes || h.tree_offset != h.nodes_offset + nodes_bytes ||
      h.provenance_offset != h.tree_offset + tree_bytes)
    return fail("section offsets inconsistent");
  const std::uint64_t end = h.provenance_offset + h.provenance_bytes;
  if (size < end)
    return fail("truncated: " + std::to_string(size) + " bytes, its sections end at " + std::to_string(end));
  if (size > end) return fail(std::to_string(size) + " bytes, its sections end at " + std::to_string(end));
  if (crc32(data + h.nodes_offset, nodes_bytes) != h.nodes_crc) return fail("vocabulary nodes checksum mismatch");
  if (crc32(data + h.tree_offset, tree_bytes) != h.tree_crc) return fail("Chow-Liu tree checksum mismatch");
  if (crc32(data + h.provenance_offset, h.provenance_bytes) != h.provenance_crc)
    return fail("provenance checksum mismatch");
  PlaceVocabulary v;
  v.vocabulary.nodes.resize(h.node_count);
  v.vocabulary.word_count = h.word_count;
  std::memcpy(v.vocabulary.nodes.data(), data + h.nodes_offset, nodes_bytes);
  v.tree.resize(h.word_count);
  std::memcpy(v.tree.data(), data + h.tree_offset, tree_bytes);
  v.provenance.assign(reinterpret_cast<const char*>(data + h.provenance_offset), h.provenance_bytes);
  if (const char* why = check_vocabulary(v.view())) return fail(std::string("vocabulary: ") + why);
  if (const char* why = check_chow_liu(v.tree.data(), h.word_count)) return fail(std::string("Chow-Liu tree: ") + why);
  out = std::move(v);
  return {};
}

Result write_vocabulary_file(const std::string& path, const PlaceVocabulary& v) {
  std::vector<std::uint8_t> bytes;
  if (auto r = encode_vocabulary(v, bytes); !r) return Result::error(path + ": " + r.message);
  const std::string partial = path + ".partial";
  errno = 0;
  std::FILE* f = std::fopen(partial.c_str(), "wb");
  if (!f) return Result::error(partial + ": cannot create: " + std::strerror(errno));
  const bool written = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size() && std::fflush(f) == 0 &&
                       ::fsync(::fileno(f)) == 0;
  const int err = errno;
  if (std::fclose(f) != 0 || !written) {
    std::remove(partial.c_str());
    return Result::error(partial + ": write failed: " + std::strerror(err ? err : errno));
  }
  if (std::rename(partial.c_str(), path.c_str()) != 0) {
    const std::string msg = path + ": cannot rename into place: " + std::strerror(errno);
    std::remove(partial.c_str());
    return Result::error(msg);
  }
  return {};
}

Result read_vocabulary_file(const std::string& path, PlaceVocabulary& out) {
  out = PlaceVocabulary{};
  errno = 0;
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return Result::error(path + ": cannot open: " + std::strerror(errno));
  std::vector<std::uint8_t> bytes;
  std::uint8_t buf[1 << 16];
  bool bad = false;
  for (std::size_t got; (got = std::fread(buf, 1, sizeof buf, f)) > 0;) {
    bytes.insert(bytes.end(), buf, buf + got);
    if (bytes.size() > kVocabularyHeaderBytes + std::uint64_t(kMaxVocabularyNodes) * (sizeof(VocabNode) + sizeof(ChowLiuNode)) +
                           kMaxProvenanceBytes) {
      bad = true;  // far larger than any vocabulary
      break;
    }
  }
  const bool read_error = std::ferror(f);
  std::fclose(f);
  if (read_error) return Result::error(path + ": read failed");
  if (bad) return Result::error(path + ": not a dub4 vocabulary (larger than any vocabulary can be)");
  return decode_vocabulary(bytes.data(), bytes.size(), path, out);
}

void landmark_words(const VocabularyView& v, const MapLandmark* lms, std::size_t n, std::vector<SurfDescriptor>& scratch,
                    std::vector<std::uint32_t>& words) {
  scratch.clear();
  for (std::size_t k = 0; k < n; ++k)
    if (is_surf(lms[k].type)) scratch.push_back(lms[k].descriptor.surf);
  words.resize(scratch.size());
  words.resize(std::size_t(quantise_words(v, scratch.data(), int(scratch.size()), words.data())));
}

}  // namespace dub4::mapstore
