#pragma once
// Host map (SQLite) -> pod map bundle: every node's landmarks quantised, its place reference and a
// place's patch detectors (a place without a reference of its own is its own place), the graph, path
// memory, the map revision and the calibration hash, and, when the map holds a vocabulary, the
// place-recognition section: every node a place, its words those of its SURF landmarks
// (landmark_words), indexed with build_place_index. Streams node by node; only the nodes' word lists
// (4 bytes a word) are held until the end.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "mapstore/map_db.h"

namespace dub4::mapstore {

struct ExportReport {
  std::uint64_t bytes = 0, landmarks = 0, patch_detectors = 0;
  std::uint32_t patch_places = 0;
  std::uint32_t nodes = 0, experiences = 0, edges = 0, path_edges = 0;
  std::uint64_t revision = 0, calib_hash = 0;
  double odometry_m = 0;  // summed length of every experience's odometry chain
  // Place recognition (all 0 without a vocabulary): the vocabulary's words, and each part's bytes.
  std::uint32_t vocabulary_words = 0;
  std::uint64_t place_words = 0;  // words over all nodes
  std::uint64_t vocabulary_bytes = 0, tree_bytes = 0, place_words_bytes = 0, inverted_index_bytes = 0;
};

// progress(done, total) is called now and then (nullable). only (nullable): the node ids to export,
// ascending (a region, map_regions.h); the bundle then holds those nodes, the edges and path edges
// between them, the experiences they belong to, and their place references where the place is among
// them (a node whose place is not is exported without one).
Result export_bundle(const MapDb& db, const std::string& out_path, ExportReport& report,
                     const std::function<void(std::uint32_t, std::uint32_t)>& progress = {},
                     const std::vector<std::int64_t>* only = nullptr);

}  // namespace dub4::mapstore
