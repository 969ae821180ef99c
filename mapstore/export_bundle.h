#pragma once
// Host map (SQLite) -> pod map bundle: every node's landmarks quantised, its place reference and a
// place's patch detectors (a place without a reference of its own is its own place), the graph, path
// memory, the map revision and the calibration hash. Streams node by node, so memory stays small for
// any map.
#include <cstdint>
#include <functional>
#include <string>

#include "mapstore/map_db.h"

namespace dub4::mapstore {

struct ExportReport {
  std::uint64_t bytes = 0, landmarks = 0, patch_detectors = 0;
  std::uint32_t patch_places = 0;
  std::uint32_t nodes = 0, experiences = 0, edges = 0, path_edges = 0;
  std::uint64_t revision = 0, calib_hash = 0;
  double odometry_m = 0;  // summed length of every experience's odometry chain
};

// progress(done, total) is called now and then (nullable).
Result export_bundle(const MapDb& db, const std::string& out_path, ExportReport& report,
                     const std::function<void(std::uint32_t, std::uint32_t)>& progress = {});

}  // namespace dub4::mapstore
