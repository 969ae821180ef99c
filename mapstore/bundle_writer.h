#pragma once
// Writes a pod map bundle (bundle_format.h) as a stream, so a map far larger than memory can be
// exported: nodes one by one in index order, then the graph, path memory and the place-recognition
// section. The file appears under
// its name only when finish() succeeded (written as NAME.partial, fsync'd, opened and verified as
// the pod and dub4-map verify would, renamed): a failed export, or a bundle that fails its own verify,
// never replaces a bundle the pod could still use.
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "mapstore/bundle_format.h"
#include "mapstore/map_db.h"

namespace dub4::mapstore {

// The place-recognition section of a bundle (docs/MAP_BUNDLE.md): the vocabulary and the place index
// over the bundle's nodes (place == node index; index.tree is the Chow–Liu tree).
struct PlaceSection {
  VocabularyView vocabulary;
  PlaceIndexView index;
};

class BundleWriter {
 public:
  BundleWriter() = default;
  ~BundleWriter();  // an unfinished bundle is removed
  BundleWriter(const BundleWriter&) = delete;
  BundleWriter& operator=(const BundleWriter&) = delete;

  Result open(const std::string& path, std::uint64_t map_revision, std::uint64_t calib_hash,
              std::uint32_t experience_count, std::uint32_t node_count);
  // Node `i` of the graph is the i-th call: its point landmarks, its place (a node index, possibly
  // one not written yet) and, for a place, its patch detectors.
  Result add_node(std::uint32_t experience, std::uint32_t sequence, const MapLandmark* landmarks, std::size_t n,
                  const bundle::PatchRef& place, const PatchLandmark* patches, std::size_t n_patches);
  // A node without patch detectors or a place.
  Result add_node(std::uint32_t experience, std::uint32_t sequence, const MapLandmark* landmarks, std::size_t n) {
    return add_node(experience, sequence, landmarks, n, bundle::PatchRef{}, nullptr, 0);
  }
  // offsets/edges: the graph over node indices (GraphArrays layout), edges in both directions. places
  // (nullable: a bundle without place recognition) must hold one place per node, and pass
  // check_vocabulary, check_chow_liu and check_place_index. Fails if a node's place holds no patch
  // detectors.
  Result finish(const std::vector<std::uint32_t>& offsets, const std::vector<GraphEdge>& edges,
                const std::vector<bundle::PathEdge>& paths, const PlaceSection* places = nullptr);
  const bundle::Header& header() const { return header_; }  // complete after finish()
  std::uint64_t bytes_written() const { return pos_; }

 private:
  Result write(const void* data, std::size_t n, std::uint32_t* crc);
  Result fail(const std::string& what);
  std::string path_, partial_;
  std::FILE* f_ = nullptr;
  std::uint64_t pos_ = 0;
  bundle::Header header_{};
  std::vector<bundle::NodeEntry> table_;
  std::vector<std::uint32_t> place_of_;       // per node written: its place, or kNoPlace
  std::vector<std::uint8_t> holds_patches_;   // per node written: 1 for a place
  std::vector<MapLandmark> sorted_;
  std::vector<std::uint8_t> record_;
};

}  // namespace dub4::mapstore
