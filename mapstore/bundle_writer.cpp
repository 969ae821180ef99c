#include "mapstore/bundle_writer.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "core/common/crc32.h"
#include "mapstore/map_bundle.h"

namespace dub4::mapstore {

BundleWriter::~BundleWriter() {
  if (f_) {
    std::fclose(f_);
    std::remove(partial_.c_str());
  }
}

Result BundleWriter::fail(const std::string& what) {
  const std::string msg = partial_ + ": " + what + (errno ? std::string(": ") + std::strerror(errno) : "");
  if (f_) std::fclose(f_);
  f_ = nullptr;
  std::remove(partial_.c_str());
  return Result::error(msg);
}

Result BundleWriter::write(const void* data, std::size_t n, std::uint32_t* crc) {
  errno = 0;
  if (n && std::fwrite(data, 1, n, f_) != n) return fail("write failed");
  if (crc) *crc = crc32(data, n, *crc);
  pos_ += n;
  return {};
}

Result BundleWriter::open(const std::string& path, std::uint64_t revision, std::uint64_t calib_hash,
                          std::uint32_t experience_count, std::uint32_t node_count) {
  path_ = path;
  partial_ = path + ".partial";
  header_ = bundle::Header{};
  pos_ = 0;
  errno = 0;
  f_ = std::fopen(partial_.c_str(), "wb");
  if (!f_) return Result::error(partial_ + ": cannot create: " + std::strerror(errno));
  std::memcpy(header_.magic, bundle::kMagic, 8);
  header_.format_version = bundle::kFormatVersion;
  header_.header_bytes = sizeof(bundle::Header);
  header_.map_revision = revision;
  header_.calib_hash = calib_hash;
  header_.node_count = node_count;
  header_.experience_count = experience_count;
  table_.clear();
  table_.reserve(node_count);
  place_of_.clear();
  holds_patches_.clear();
  const bundle::Header placeholder{};
  return write(&placeholder, sizeof placeholder, nullptr);
}

Result BundleWriter::add_node(std::uint32_t experience, std::uint32_t sequence, const MapLandmark* lms, std::size_t n,
                              const bundle::PatchRef& place, const PatchLandmark* patches, std::size_t n_patches) {
  if (!f_) return Result::error(partial_ + ": bundle not open");
  if (table_.size() >= header_.node_count) return fail("more nodes than announced");
  const std::uint32_t index = std::uint32_t(table_.size());
  if (n + n_patches > bundle::kMaxLandmarksPerNode) return fail("node " + std::to_string(index) + " has too many landmarks");
  if (place.place != bundle::kNoPlace && place.place >= header_.node_count)
    return fail("node " + std::to_string(index) + " references place " + std::to_string(place.place) + ", outside the map");
  for (std::size_t k = 0; k < n_patches; ++k)
    if (const char* fault = patch_landmark_fault(patches[k]))
      return fail("node " + std::to_string(index) + ": patch landmark " + std::to_string(k) + ": " + fault);
  sorted_.assign(lms, lms + n);
  std::stable_sort(sorted_.begin(), sorted_.end(), [](const MapLandmark& a, const MapLandmark& b) { return a.type < b.type; });
  record_.resize(bundle::max_record_bytes(n, n_patches));
  std::size_t bytes = 0;
  if (!bundle::encode_record(index, sorted_.data(), n, place, patches, n_patches, record_.data(), bytes))
    return fail("node " + std::to_string(index) +
                " has a landmark that is not finite or of an unknown type, or a place transform that is not finite");
  record_.resize(bytes);
  bundle::NodeEntry e{pos_, std::uint32_t(record_.size()), crc32(record_.data(), record_.size()), experience, sequence};
  table_.push_back(e);
  place_of_.push_back(place.place);
  holds_patches_.push_back(n_patches > 0);
  header_.max_node_landmarks = std::max(header_.max_node_landmarks, std::uint32_t(n));
  header_.landmark_count += std::uint32_t(n);
  header_.max_node_patches = std::max(header_.max_node_patches, std::uint32_t(n_patches));
  header_.patch_count += std::uint32_t(n_patches);
  header_.patch_place_count += n_patches > 0;
  return write(record_.data(), record_.size(), nullptr);
}

Result BundleWriter::finish(const std::vector<std::uint32_t>& offsets, const std::vector<GraphEdge>& edges,
                            const std::vector<bundle::PathEdge>& paths, const PlaceSection* places) {
  if (!f_) return Result::error(partial_ + ": bundle not open");
  if (table_.size() != header_.node_count || offsets.size() != header_.node_count + std::size_t(1) ||
      offsets.back() != edges.size())
    return fail("graph does not match the nodes written");
  if (places) {
    const VocabularyView& v = places->vocabulary;
    const PlaceIndexView& x = places->index;
    errno = 0;
    if (v.empty()) return fail("place recognition without a vocabulary");
    if (const char* why = check_vocabulary(v)) return fail(std::string("vocabulary: ") + why);
    if (x.word_count != v.word_count)
      return fail("the place index has " + std::to_string(x.word_count) + " words, the vocabulary " +
                  std::to_string(v.word_count));
    if (x.place_count != header_.node_count)
      return fail("the place index has " + std::to_string(x.place_count) + " places, the bundle " +
                  std::to_string(header_.node_count) + " nodes");
    if (const char* why = check_chow_liu(x.tree, x.word_count)) return fail(std::string("Chow-Liu tree: ") + why);
    if (const char* why = check_place_index(x)) return fail(std::string("place index: ") + why);
  }
  for (std::size_t i = 0; i < place_of_.size(); ++i)
    if (place_of_[i] != bundle::kNoPlace && !holds_patches_[place_of_[i]])
      return fail("node " + std::to_string(i) + " references place " + std::to_string(place_of_[i]) +
                  ", which holds no patch detectors");
  const std::uint64_t pad = (8 - pos_ % 8) % 8, zero = 0;
  if (auto r = write(&zero, pad, nullptr); !r) return r;
  header_.node_table_offset = pos_;
  if (auto r = write(table_.data(), table_.size() * sizeof(bundle::NodeEntry), &header_.node_table_crc); !r) return r;
  header_.graph_offset = pos_;
  header_.edge_count = std::uint32_t(edges.size());
  if (auto r = write(offsets.data(), offsets.size() * 4, &header_.graph_crc); !r) return r;
  if (auto r = write(edges.data(), edges.size() * sizeof(GraphEdge), &header_.graph_crc); !r) return r;
  header_.path_offset = pos_;
  header_.path_edge_count = std::uint32_t(paths.size());
  if (auto r = write(paths.data(), paths.size() * sizeof(bundle::PathEdge), &header_.path_crc); !r) return r;
  if (places) {
    const VocabularyView& v = places->vocabulary;
    const PlaceIndexView& x = places->index;
    const std::uint64_t align = (bundle::kPlaceSectionAlign - pos_ % bundle::kPlaceSectionAlign) % bundle::kPlaceSectionAlign;
    const std::uint8_t zeros[bundle::kPlaceSectionAlign] = {};
    if (auto r = write(zeros, align, nullptr); !r) return r;
    header_.place_offset = pos_;
    header_.vocab_node_count = v.node_count;
    header_.vocab_word_count = v.word_count;
    header_.place_word_count = x.place_begin[x.place_count];
    header_.vocabulary_bytes = std::uint64_t(v.node_count) * sizeof(VocabNode);
    header_.tree_bytes = std::uint64_t(v.word_count) * sizeof(ChowLiuNode);
    header_.place_words_bytes = (std::uint64_t(x.place_count) + 1 + header_.place_word_count) * 4;
    header_.inverted_index_bytes = (std::uint64_t(x.word_count) + 1 + header_.place_word_count) * 4;
    if (auto r = write(v.nodes, header_.vocabulary_bytes, &header_.vocabulary_crc); !r) return r;
    if (auto r = write(x.tree, header_.tree_bytes, &header_.tree_crc); !r) return r;
    if (auto r = write(x.place_begin, (std::size_t(x.place_count) + 1) * 4, &header_.place_words_crc); !r) return r;
    if (auto r = write(x.place_words, std::size_t(header_.place_word_count) * 4, &header_.place_words_crc); !r) return r;
    if (auto r = write(x.word_begin, (std::size_t(x.word_count) + 1) * 4, &header_.inverted_index_crc); !r) return r;
    if (auto r = write(x.word_places, std::size_t(header_.place_word_count) * 4, &header_.inverted_index_crc); !r) return r;
  } else {
    header_.place_offset = pos_;  // no section
  }
  header_.file_bytes = pos_;
  header_.header_crc = crc32(&header_, offsetof(bundle::Header, header_crc));
  errno = 0;
  if (std::fseek(f_, 0, SEEK_SET) != 0 || std::fwrite(&header_, sizeof header_, 1, f_) != 1) return fail("write failed");
  if (std::fflush(f_) != 0 || ::fsync(::fileno(f_)) != 0) return fail("flush failed");
  if (std::fclose(f_) != 0) {
    f_ = nullptr;
    return fail("close failed");
  }
  f_ = nullptr;
  // Before it takes the name, the bundle is opened as the pod opens it (MapBundle::open: header,
  // section checksums, every edge finite and rigid, the place-recognition section) and every record is
  // read back (verify_records, as dub4-map verify does): an export never replaces a working bundle
  // with one that fails its own verify.
  {
    const BundleCapacity cap{1, std::max<std::uint32_t>(header_.max_node_landmarks, 1), 16, 1,
                             std::max<std::uint32_t>(header_.max_node_patches, 1)};
    MapBundle check(cap);
    BundleStatus s = check.open(partial_.c_str(), header_.calib_hash);
    if (s) s = check.verify_records();
    check.close();
    if (!s) {
      std::remove(partial_.c_str());
      return Result::error(path_ + ": the bundle written fails its verify (" + bundle_error_name(s.error) + ": " +
                           s.message + "); " + path_ + " left as it was");
    }
  }
  if (std::rename(partial_.c_str(), path_.c_str()) != 0) {
    const std::string msg = path_ + ": cannot rename into place: " + std::strerror(errno);
    std::remove(partial_.c_str());
    return Result::error(msg);
  }
  // The rename is durable only once the directory entry is on disk: fsync the directory, so that a
  // power cut after the export returns cannot bring the old bundle back under the name.
  const std::size_t slash = path_.find_last_of('/');
  std::string dir = slash == std::string::npos ? std::string(".") : slash == 0 ? std::string("/") : path_.substr(0, slash);
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0 || ::fsync(fd) != 0) {
    std::string msg = path_;
    msg.append(": written and renamed, but its directory ").append(dir).append(" could not be synced (");
    msg.append(std::strerror(errno)).append("): a power cut now could lose the update");
    if (fd >= 0) ::close(fd);
    return Result::error(msg);
  }
  ::close(fd);
  return {};
}

}  // namespace dub4::mapstore
