#pragma once
// The town's roads: streets (open centrelines, each with its own arc length s) that meet at junctions
// (crossroads and T-junctions), laid out as an irregular grid (layout grid); or the single closed
// loop of the first towns (layout loop: one closed street, no junctions). Deterministic from the seed.
//
// Streets run straight for kStraightEnd metres out of every junction, so near a junction a street's s
// is the distance from the junction's centre. A junction's road surface is the polygon between its
// arms' cut lines and its kerb corners: each corner between two neighbouring arms is a kerb fillet of
// radius kKerbRadius (or, between the two arms of a through road, a straight kerb).
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "tools/sim/route.h"

namespace dub4::sim {

enum class Layout : std::uint8_t { Loop, Grid };
const char* layout_name(Layout l);  // "loop", "grid"
bool parse_layout(const std::string& text, Layout& out);

constexpr double kRoadHalfWidth = 5.5;  // centreline to kerb, metres (two lanes and parking strips)
constexpr double kPavementOuterM = 8.5; // centreline to the back of the pavement
constexpr double kKerbRadius = 6.0;     // kerb fillet at junction corners
constexpr double kStraightEnd = 18.0;   // streets run straight this far out of a junction (> any cut)

// One end of a street: s = 0 (end 0) or s = length (end 1).
struct StreetEnd {
  int junction = -1;  // -1: no junction (the loop)
  double cut = 0;     // the street's own road surface stops this far from the end (the junction covers the rest)
  // Kerb, pavement and verge stop this far from the end, on the street's left [0] and right [1] (as
  // seen travelling towards increasing s).
  double side_clear[2] = {0, 0};
};

struct Street {
  Route centreline;
  StreetEnd end[2];
  bool minor = false;  // gives way at its junctions (T-junction stems, the north-south streets at crossroads)
};

// A street leaving a junction.
struct JunctionArm {
  int street = 0;
  int end = 0;              // which end of the street is at this junction
  Eigen::Vector2d dir;      // unit, out of the junction
  double cut = 0;           // = the street end's cut
  bool give_way = false;
};

// The kerb between arm i and arm i+1 (the next arm clockwise seen from above, i.e. to arm i's right).
struct JunctionCorner {
  bool straight = false;  // the two arms of a through road: the kerb runs straight past the junction
  Eigen::Vector2d centre; // fillet centre (not straight)
  double tangent = 0;     // the kerb meets the fillet this far from the junction along both arms (0: straight)
  double angle = 0;       // between the two arms, radians, in (0, pi]
};

struct Junction {
  Eigen::Vector2d p;
  std::vector<JunctionArm> arms;       // sorted clockwise (increasing atan2(y, x): x north, y east)
  std::vector<JunctionCorner> corners; // corners[i] between arms[i] and arms[(i + 1) % n]
};

class RoadNetwork {
 public:
  // Layout loop: one closed street of `length` metres (the Route of the first towns, unchanged).
  static RoadNetwork loop(double length, std::uint64_t seed);
  // Layout grid: >= 4 km of streets, varied block sizes and slight bends, some crossroads thinned
  // to T-junctions, rounded outer corners.
  static RoadNetwork grid(std::uint64_t seed);

  Layout layout() const { return layout_; }
  const std::vector<Street>& streets() const { return streets_; }
  const std::vector<Junction>& junctions() const { return junctions_; }
  double total_length() const;
  // Distance from a point to the nearest street centreline (metres; beyond ~60 m an overestimate).
  double distance_to_road(const Eigen::Vector2d& q) const;
  Eigen::Vector2d bbox_min() const { return lo_; }  // of the centrelines, 60 m margin
  Eigen::Vector2d bbox_max() const { return hi_; }
  // The arm of junction j that is street `street`'s end `end`; -1 if none.
  int arm_of(int junction, int street, int end) const;

 private:
  void finish();  // junction corners and cuts, street ends, the distance grid

  Layout layout_ = Layout::Loop;
  std::vector<Street> streets_;
  std::vector<Junction> junctions_;
  Eigen::Vector2d lo_, hi_;
  double cell_ = 10;
  int gw_ = 0, gh_ = 0;
  std::vector<std::vector<std::pair<int, int>>> grid_;  // (street, sample) per cell
};

// Appends a circular arc to `out` (not its first point): from `p` heading `heading` (unit), turning
// through `turn` radians (+ to the right) at radius `radius`, sampled about every `step` metres.
void append_arc(std::vector<Eigen::Vector2d>& out, const Eigen::Vector2d& p, const Eigen::Vector2d& heading,
                double turn, double radius, double step);

}  // namespace dub4::sim
