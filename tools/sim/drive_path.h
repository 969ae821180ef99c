#pragma once
// A drive through the road network: the route (which streets and junctions, in order) and the path
// the car follows, one open centreline: the streets' own centrelines joined by a circular turn arc at
// every junction, tangent to both streets (radius at least the kerb fillet's, so turns stay on the
// road). Deterministic from the spec. The traverse (tools/sim/traverse.h) drives along `path`.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "hal/log/status.h"
#include "tools/sim/road_network.h"
#include "tools/sim/route.h"

namespace dub4::sim {

struct RouteSpec {
  bool random = true;
  std::uint64_t seed = 0;      // random: the start (street, direction, place) and the turn at each junction
  std::vector<int> junctions;  // otherwise: junctions to pass in order (>= 2); between two, the shortest way without U-turns
};
// "random", or junction ids "J1,J2,...". Errors name what is wrong.
bool parse_route_spec(const std::string& text, RouteSpec& out, std::string& error);
std::string route_spec_text(const RouteSpec& spec);  // "random" or "4,9,10"

struct RoutePiece {
  enum class Kind { Street, Junction } kind = Kind::Street;
  int id = 0;                // street or junction id
  double s0 = 0, s1 = 0;     // along the path
  // Street: travelled along (+1) or against (-1) its own s, from street_s0 to street_s1.
  int dir = 1;
  double street_s0 = 0, street_s1 = 0;
  // Junction: the turn from one street to the next; radians, + right, - left.
  int from_street = -1, to_street = -1;
  double turn = 0;
};
const char* turn_name(double turn);  // "left", "right", "straight" (within 20 degrees)

struct DrivePath {
  std::unique_ptr<Route> path;      // s = 0 at the start
  std::vector<RoutePiece> pieces;   // in order, contiguous: pieces[k].s1 == pieces[k + 1].s0
  std::vector<int> junctions() const;  // the junctions passed, in order
};

// Random: at least `min_length` metres. Junction list: from the first junction's mouth to the last's
// (min_length is ignored). Errors: a layout without junctions, unknown ids, a junction twice in a row.
hal::Status plan_drive(const RoadNetwork& net, const RouteSpec& spec, double min_length, DrivePath& out);

// route.txt, beside groundtruth.txt (docs/LOG_FORMAT.md): the pieces the drive reached, clipped to
// `driven` metres, with the frames (their s along the path) that fall in each.
std::string route_file_text(const DrivePath& d, const RouteSpec& spec, std::uint64_t world, double driven,
                            const std::vector<double>& frame_s);

struct RouteFilePiece {
  RoutePiece piece;
  int first_frame = -1, last_frame = -1;  // -1: no frame
};
struct RouteFile {
  std::string route;  // "random seed N" or "junctions J1 J2 ..."
  std::uint64_t world = 0;
  double driven = 0;
  std::vector<RouteFilePiece> pieces;
};
hal::Status read_route_file(const std::string& path, RouteFile& out);

}  // namespace dub4::sim
