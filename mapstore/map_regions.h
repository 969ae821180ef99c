#pragma once
// Regions of the host map: square tiles of the graph, for one bundle per region (`dub4-map export
// --region`, `dub4-map regions`, docs/FLEET.md). The experience graph has no global frame (thesis
// ch. 4: only relative transforms), so each connected component gets one: every node's pose chained
// from the component's first node (lowest id) along a breadth-first spanning tree (edges in id
// order, so the same map always gives the same poses). Drift along long chains makes these poses
// approximate, which is all tiling needs. A node's region is the tile holding its chained x, y
// (vehicle frame: X forward, Y right; the ground plane); a region's bundle holds its nodes and every
// node of other tiles within `margin_m` of it, so that a pod near a border has the map on both sides.
//
// A region's name is "C.IX.IY": component C (0 for the one holding the map's first node, then in
// order of each component's first node), tile indices IX, IY (floor(x / tile_m), floor(y / tile_m)).
#include <cstdint>
#include <string>
#include <vector>

#include "mapstore/map_db.h"

namespace dub4::mapstore {

struct RegionConfig {
  double tile_m = 500;   // tile side
  double margin_m = 50;  // nodes of neighbouring tiles this close are exported too
};

struct MapRegion {
  std::string name;                // "C.IX.IY"
  int component = 0, ix = 0, iy = 0;
  std::vector<std::int64_t> home;  // its own nodes, by id
  std::vector<std::int64_t> nodes; // home and the margin's, by id: what its bundle holds
};

// Every non-empty region, ordered by component, then ix, then iy.
Result map_regions(const MapDb& db, const RegionConfig& cfg, std::vector<MapRegion>& out);

}  // namespace dub4::mapstore
