// The town as a road network (issue 13): a grid of >= 4 km of streets with crossroads and T-junctions
// whose road surface is continuous; routes through it that are continuous, deterministic, drivable
// (on the road, curvature bounded) and pass the junctions they name; their ground truth (route.txt);
// two routes over one street see the same buildings; traffic that moves, differs per seed and never
// touches the rig's car; and the loop layout still the loop it was.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>

#include "hal/log/stereo_log.h"
#include "sim_test_util.h"
#include "tools/sim/drive_path.h"
#include "tools/sim/footprint.h"
#include "tools/sim/rasterizer.h"
#include "tools/sim/render_log.h"
#include "tools/sim/traffic.h"

namespace fs = std::filesystem;
using namespace dub4::sim;
using Vec2 = Eigen::Vector2d;

namespace {

const World& grid_world() {
  static const World w = [] {
    WorldParams p;
    p.layout = Layout::Grid;
    return build_world(p);
  }();
  return w;
}

// Which ground cells (0.25 m) triangles cover, seen from above.
class TopDown {
 public:
  TopDown(const World& w, bool (*keep)(const Triangle&)) {
    lo_ = w.network->bbox_min();
    const Vec2 hi = w.network->bbox_max();
    W_ = int((hi.y() - lo_.y()) / kCell) + 1;
    H_ = int((hi.x() - lo_.x()) / kCell) + 1;
    depth_.assign(std::size_t(W_) * H_, -1e9f);
    ids_.assign(depth_.size(), kNoTriangle);
    for (std::uint32_t t = 0; t < w.triangles.size(); ++t) {
      const Triangle& tr = w.triangles[t];
      if (!keep(tr)) continue;
      double sx[3], sy[3], d[3];
      for (int i = 0; i < 3; ++i) {
        sx[i] = (tr.v[i].y() - lo_.y()) / kCell;
        sy[i] = (tr.v[i].x() - lo_.x()) / kCell;
        d[i] = 1;
      }
      raster_triangle(sx, sy, d, W_, H_, depth_.data(), ids_.data(), t);
    }
  }
  bool covered(const Vec2& p) const {
    const int x = int(std::lround((p.y() - lo_.y()) / kCell)), y = int(std::lround((p.x() - lo_.x()) / kCell));
    if (x < 0 || y < 0 || x >= W_ || y >= H_) return false;
    return ids_[std::size_t(y) * W_ + x] != kNoTriangle;
  }

 private:
  static constexpr double kCell = 0.25;
  Vec2 lo_;
  int W_ = 0, H_ = 0;
  std::vector<float> depth_;
  std::vector<std::uint32_t> ids_;
};

bool is_road(const Triangle& t) { return t.material == Material::Road && !(t.flags & 16); }
bool is_junction_surface(const Triangle& t) { return t.material == Material::Road && (t.flags & 8); }

double heading_of(const Vec2& d) { return std::atan2(d.y(), d.x()); }

// The junctions a route passes through (its junction pieces).
std::vector<int> passed(const DrivePath& d) { return d.junctions(); }

}  // namespace

TEST(SimNetwork, GridHasFourKilometresOfStreetsWithCrossroadsAndTJunctions) {
  for (std::uint64_t seed = 0; seed < 12; ++seed) {
    const RoadNetwork net = RoadNetwork::grid(seed);
    EXPECT_GE(net.total_length(), 4000) << "world " << seed;
    int crossroads = 0, tees = 0;
    for (const Junction& j : net.junctions()) {
      crossroads += j.arms.size() == 4;
      tees += j.arms.size() == 3;
      ASSERT_GE(j.arms.size(), 3u);
      // The corners go once round: their angles (between neighbouring arms) add up to a full turn.
      double sum = 0;
      for (const JunctionCorner& c : j.corners) {
        sum += c.angle;
        EXPECT_GT(c.angle, 70 * M_PI / 180);
      }
      EXPECT_NEAR(sum, 2 * M_PI, 0.03);
    }
    EXPECT_GE(crossroads, 4) << "world " << seed;
    EXPECT_GE(tees, 8) << "world " << seed;
    // Every street joins two different junctions, starts and ends at their centres and runs straight
    // out of them for kStraightEnd metres.
    for (const Street& s : net.streets()) {
      ASSERT_GE(s.end[0].junction, 0);
      ASSERT_GE(s.end[1].junction, 0);
      EXPECT_NE(s.end[0].junction, s.end[1].junction);
      const Route& r = s.centreline;
      const Vec2 a = net.junctions()[std::size_t(s.end[0].junction)].p, b = net.junctions()[std::size_t(s.end[1].junction)].p;
      EXPECT_LT((r.at(0).p - a).norm(), 1e-6);
      EXPECT_LT((r.at(r.length()).p - b).norm(), 1e-6);
      for (int e = 0; e < 2; ++e) {
        const double s0 = e == 0 ? 0.0 : r.length();
        const Vec2 dir = e == 0 ? r.at(0).tangent : Vec2(-r.at(r.length()).tangent);
        const Vec2 p0 = r.at(s0).p;
        for (double u = 0; u <= kStraightEnd; u += 1) {
          const Vec2 q = r.at(e == 0 ? u : r.length() - u).p;
          EXPECT_LT(std::fabs(Vec2(-dir.y(), dir.x()).dot(q - p0)), 0.01) << "street bends within its straight end";
        }
        EXPECT_LT(s.end[e].cut, kStraightEnd);
      }
    }
    // Connected: every junction reachable from junction 0.
    std::vector<bool> seen(net.junctions().size(), false);
    std::vector<int> stack = {0};
    seen[0] = true;
    while (!stack.empty()) {
      const int j = stack.back();
      stack.pop_back();
      for (const JunctionArm& a : net.junctions()[std::size_t(j)].arms) {
        const int k = net.streets()[std::size_t(a.street)].end[1 - a.end].junction;
        if (!seen[std::size_t(k)]) seen[std::size_t(k)] = true, stack.push_back(k);
      }
    }
    EXPECT_EQ(std::count(seen.begin(), seen.end(), true), long(net.junctions().size())) << "world " << seed;
  }
}

TEST(SimNetwork, NetworkIsDeterministicFromItsSeedAndDiffersBetweenSeeds) {
  const RoadNetwork a = RoadNetwork::grid(3), b = RoadNetwork::grid(3), c = RoadNetwork::grid(4);
  ASSERT_EQ(a.streets().size(), b.streets().size());
  for (std::size_t i = 0; i < a.streets().size(); ++i)
    EXPECT_EQ(a.streets()[i].centreline.samples(), b.streets()[i].centreline.samples());
  EXPECT_NE(a.total_length(), c.total_length());
}

TEST(SimNetwork, JunctionRoadSurfaceIsContinuousAndClear) {
  const World& w = grid_world();
  const RoadNetwork& net = *w.network;
  const TopDown road(w, is_road), junction(w, is_junction_surface);
  int checked = 0;
  for (const Junction& j : net.junctions()) {
    // Across the whole width of every arm, from the centre out past the cut onto the street: road.
    for (const JunctionArm& a : j.arms) {
      const Vec2 right(-a.dir.y(), a.dir.x());
      for (double u = 0; u <= a.cut + 3; u += 0.5)
        for (double v = -kRoadHalfWidth + 0.3; v <= kRoadHalfWidth - 0.3; v += 0.5) {
          EXPECT_TRUE(road.covered(j.p + u * a.dir + v * right)) << "hole in the road at a junction, u " << u << " v " << v;
          ++checked;
        }
    }
    // Round each corner, between the arms: road up to the kerb fillet.
    for (std::size_t i = 0; i < j.corners.size(); ++i) {
      const JunctionCorner& c = j.corners[i];
      if (c.straight) continue;
      const Vec2 towards = (c.centre - j.p).normalized();
      const double kerb = (c.centre - j.p).norm() - kKerbRadius;
      for (double u = 0; u < kerb - 0.3; u += 0.25) EXPECT_TRUE(road.covered(j.p + u * towards));
      EXPECT_FALSE(road.covered(j.p + (kerb + 0.5) * towards)) << "no kerb at the corner";
    }
  }
  EXPECT_GT(checked, 10000);
  // Nothing stands on a junction's surface, and no building is within 8 m of any street.
  for (const ObjectInfo& o : w.objects) {
    if (o.kind == ObjectKind::Ground || o.kind == ObjectKind::Skyline) continue;
    EXPECT_FALSE(junction.covered(o.centre.head<2>())) << object_kind_name(o.kind) << " on a junction";
  }
  for (const Triangle& t : w.triangles) {
    if (t.material != Material::Facade) continue;
    for (const auto& v : t.v) ASSERT_GT(net.distance_to_road(v.head<2>().cast<double>()), 8.0);
  }
}

TEST(SimNetwork, RandomRoutesAreContinuousDrivableAndDeterministic) {
  const World& w = grid_world();
  const RoadNetwork& net = *w.network;
  const TopDown road(w, is_road);
  int turns = 0;
  for (std::uint64_t seed = 0; seed < 5; ++seed) {
    RouteSpec spec;
    spec.seed = seed;
    DrivePath d, again;
    ASSERT_TRUE(plan_drive(net, spec, 800, d));
    ASSERT_TRUE(plan_drive(net, spec, 800, again));
    EXPECT_EQ(d.path->samples(), again.path->samples());
    ASSERT_EQ(d.pieces.size(), again.pieces.size());
    EXPECT_GE(d.path->length(), 860);
    // Pieces contiguous, alternating street / junction, never back along the street it came by.
    for (std::size_t k = 0; k < d.pieces.size(); ++k) {
      const RoutePiece& p = d.pieces[k];
      EXPECT_EQ(p.kind, k % 2 ? RoutePiece::Kind::Junction : RoutePiece::Kind::Street);
      if (k) {
        EXPECT_NEAR(p.s0, d.pieces[k - 1].s1, 1e-9);
      }
      if (p.kind == RoutePiece::Kind::Junction) {
        EXPECT_NE(p.from_street, p.to_street) << "U-turn";
        turns += std::fabs(p.turn) > 0.5;
      }
    }
    EXPECT_NEAR(d.pieces.back().s1, d.path->length(), 0.05);
    // Positions and headings continuous, curvature within a kerb fillet's.
    const Route& r = *d.path;
    Vec2 prev = r.at(0).p;
    double prev_h = heading_of(r.at(0).tangent);
    for (double s = 0.25; s <= r.length(); s += 0.25) {
      const RoutePoint rp = r.at(s);
      EXPECT_LT((rp.p - prev).norm(), 0.3);
      const double dh = std::remainder(heading_of(rp.tangent) - prev_h, 2 * M_PI);
      EXPECT_LT(std::fabs(dh), 0.25 / 8.0) << "heading jumps at s " << s;
      EXPECT_LT(std::fabs(rp.curvature), 1.0 / 9.0) << "s " << s;
      prev = rp.p;
      prev_h = heading_of(rp.tangent);
    }
    // The traverse keeps the whole car on the road, turns included, and slows for them.
    TraverseParams tp;
    tp.length_m = 800;
    tp.seed = seed;
    const Traverse tr = plan_traverse(w, r, tp);
    ASSERT_GT(tr.frames.size(), 100u);
    double max_turn_speed = 0;
    for (const TraverseFrame& f : tr.frames) {
      const Vec2 c = f.T_world_vehicle.translation().head<2>();
      const Vec2 along = (f.T_world_vehicle.linear() * Eigen::Vector3d::UnitX()).head<2>().normalized();
      const Vec2 across(-along.y(), along.x());
      for (int i = -1; i <= 1; i += 2)
        for (int j = -1; j <= 1; j += 2)
          ASSERT_TRUE(road.covered(c + i * 2.0 * along + j * 0.9 * across)) << "off the road at s " << f.s << " seed " << seed;
      if (std::fabs(r.at(f.s).curvature) > 1.0 / 20) max_turn_speed = std::max(max_turn_speed, f.speed);
    }
    EXPECT_LT(max_turn_speed, 7.5);  // lateral acceleration within ~2 m/s^2 at a 12-25 m radius
  }
  EXPECT_GE(turns, 5);
}

TEST(SimNetwork, JunctionRoutesPassTheirJunctionsTheShortestWay) {
  const RoadNetwork& net = *grid_world().network;
  // Two junctions joined by a street, and a third beyond: the route passes through the middle one.
  const Street& s0 = net.streets()[0];
  const int a = s0.end[0].junction, b = s0.end[1].junction;
  int c = -1;
  for (const JunctionArm& arm : net.junctions()[std::size_t(b)].arms)
    if (arm.street != 0) c = net.streets()[std::size_t(arm.street)].end[1 - arm.end].junction;
  ASSERT_GE(c, 0);
  RouteSpec spec;
  std::string error;
  ASSERT_TRUE(parse_route_spec(std::to_string(a) + "," + std::to_string(b) + "," + std::to_string(c), spec, error));
  DrivePath d;
  ASSERT_TRUE(plan_drive(net, spec, 0, d));
  EXPECT_EQ(passed(d), std::vector<int>{b});
  EXPECT_EQ(d.pieces.front().id, 0);
  // Starts at a's mouth and stops at c's.
  EXPECT_NEAR((d.path->at(0).p - net.junctions()[std::size_t(a)].p).norm(), s0.end[0].cut, 0.01);
  const Vec2 end = d.path->at(d.path->length()).p;
  const double to_c = (end - net.junctions()[std::size_t(c)].p).norm();
  EXPECT_LT(to_c, kStraightEnd);
  // A far junction: every junction named is passed, in order, and the way between is the shortest.
  const int far = int(net.junctions().size()) - 1;
  ASSERT_TRUE(parse_route_spec(std::to_string(a) + "," + std::to_string(far) + "," + std::to_string(b), spec, error));
  ASSERT_TRUE(plan_drive(net, spec, 0, d));
  const std::vector<int> js = passed(d);
  EXPECT_NE(std::find(js.begin(), js.end(), far), js.end()) << "the route does not pass junction " << far;
  const auto pos_of = [&](int j) { return net.junctions()[std::size_t(j)].p; };
  const double there = (pos_of(far) - pos_of(a)).norm(), back = (pos_of(b) - pos_of(far)).norm();
  EXPECT_GT(d.path->length(), there + back - 2 * kStraightEnd);
  EXPECT_LT(d.path->length(), 1.6 * (there + back) + 300) << "not the shortest way";
  // Bad lists are refused by name.
  EXPECT_FALSE(parse_route_spec("3", spec, error));
  EXPECT_FALSE(parse_route_spec("3,x", spec, error));
  ASSERT_TRUE(parse_route_spec("3,3", spec, error));
  EXPECT_FALSE(plan_drive(net, spec, 0, d));
  ASSERT_TRUE(parse_route_spec("0,99999", spec, error));
  EXPECT_FALSE(plan_drive(net, spec, 0, d));
  EXPECT_FALSE(plan_drive(RoadNetwork::loop(1000, 0), RouteSpec{}, 100, d)) << "the loop has no junctions";
}

TEST(SimNetwork, TwoRoutesOverOneStreetSeeTheSameBuildings) {
  const World& w = grid_world();
  const RoadNetwork& net = *w.network;
  // A street reached from two different junctions: approach its start junction from two other streets.
  int street = -1, from1 = -1, from2 = -1;
  for (std::size_t si = 0; si < net.streets().size() && street < 0; ++si) {
    const Junction& j = net.junctions()[std::size_t(net.streets()[si].end[0].junction)];
    std::vector<int> others;
    for (const JunctionArm& a : j.arms)
      if (a.street != int(si)) others.push_back(net.streets()[std::size_t(a.street)].end[1 - a.end].junction);
    if (others.size() >= 2 && net.streets()[si].centreline.length() > 80) {
      street = int(si);
      from1 = others[0];
      from2 = others[1];
    }
  }
  ASSERT_GE(street, 0);
  const Street& st = net.streets()[std::size_t(street)];
  const dub4::StereoCalib calib = default_rig_calib();
  // Two drives along it from different approaches, and a third the other way.
  std::set<std::uint32_t> seen[3];
  for (int k = 0; k < 3; ++k) {
    RouteSpec spec;
    spec.random = false;
    spec.junctions = {k ? from2 : from1, st.end[0].junction, st.end[1].junction};
    if (k == 2) spec.junctions = {st.end[1].junction, st.end[0].junction};
    DrivePath d;
    ASSERT_TRUE(plan_drive(net, spec, 0, d));
    ASSERT_EQ(d.pieces.back().id, street);
    TraverseParams tp;
    tp.length_m = d.path->length();
    tp.seed = 10 + k;
    const Traverse tr = plan_traverse(w, *d.path, tp);
    // Render along the street, every 15 m from a fifth of the way.
    const RoutePiece& p = d.pieces.back();
    StereoRenderer renderer(w, *find_condition("overcast"), calib, tp.seed);
    std::vector<std::uint8_t> l(std::size_t(calib.width) * calib.height * 3), r(l.size());
    std::size_t f = 0;
    for (double s = p.s0 + (p.s1 - p.s0) / 5; s < p.s1 - 10; s += 15) {
      while (f + 1 < tr.frames.size() && tr.frames[f].s < s) ++f;
      FrameDebug dbg;
      renderer.render(int(f), tr.frames[f].T_world_vehicle, dub4::make_view(l.data(), calib.width, calib.height, 3),
                      dub4::make_view(r.data(), calib.width, calib.height, 3), &dbg);
      for (std::uint32_t id : dbg.object)
        if (id != kNoTriangle && w.objects[id].kind == ObjectKind::Building) seen[k].insert(id);
    }
  }
  std::vector<std::uint32_t> both;
  std::set_intersection(seen[0].begin(), seen[0].end(), seen[1].begin(), seen[1].end(), std::back_inserter(both));
  std::vector<std::uint32_t> reverse;
  std::set_intersection(seen[0].begin(), seen[0].end(), seen[2].begin(), seen[2].end(), std::back_inserter(reverse));
  std::printf("buildings seen: %zu and %zu, %zu in both; the other way %zu, %zu of them seen the first way\n",
              seen[0].size(), seen[1].size(), both.size(), seen[2].size(), reverse.size());
  EXPECT_GE(seen[0].size(), 4u);
  EXPECT_GE(both.size(), 0.6 * std::min(seen[0].size(), seen[1].size())) << "two drives down one street see other towns";
  EXPECT_GE(reverse.size(), 3u) << "the street's own buildings, from the other way";
}

TEST(SimNetwork, RenderedLogHoldsItsRouteAndIsDeterministic) {
  RenderRequest r;
  r.world.layout = Layout::Grid;
  r.length_m = 6;
  r.seed = 4;
  r.out_dir = simtest::temp_dir("net_log");
  RenderResult res;
  ASSERT_TRUE(render_log(r, res)) << "render";
  dub4::hal::StereoLogReader log;
  ASSERT_TRUE(dub4::hal::StereoLogReader::open(r.out_dir, log));
  EXPECT_EQ(log.frame_count(), res.frames);
  EXPECT_NE(log.meta().route.find("grid"), std::string::npos);
  RouteFile rf;
  ASSERT_TRUE(read_route_file(r.out_dir + "/route.txt", rf));
  EXPECT_EQ(rf.route, "random seed 4");
  ASSERT_FALSE(rf.pieces.empty());
  EXPECT_EQ(rf.pieces.front().first_frame, 0);
  EXPECT_EQ(rf.pieces.back().last_frame, res.frames - 1);
  // The pieces' street arc length agrees with the ground truth: the first frame is on its street.
  const World& w = grid_world();
  const RoutePiece& p0 = rf.pieces.front().piece;
  const Route& street = w.network->streets()[std::size_t(p0.id)].centreline;
  const RoutePoint rp = street.at(p0.street_s0);
  const Vec2 pos = log.ground_truth(0).translation().head<2>();
  EXPECT_LT((pos - rp.p).norm(), 1.75 + 1.5 + 0.1);
  // Same request, same bytes (route.txt included); the file round-trips.
  RenderRequest again = r;
  again.out_dir = simtest::temp_dir("net_log_again");
  ASSERT_TRUE(render_log(again, res));
  for (const char* f : {"route.txt", "groundtruth.txt", "meta.yml", "left/000003.d4i", "right/000005.d4i"}) {
    std::ifstream a(r.out_dir + "/" + f, std::ios::binary), b(again.out_dir + "/" + f, std::ios::binary);
    const std::string sa((std::istreambuf_iterator<char>(a)), {}), sb((std::istreambuf_iterator<char>(b)), {});
    EXPECT_FALSE(sa.empty()) << f;
    EXPECT_EQ(sa, sb) << f;
  }
  fs::remove_all(r.out_dir);
  fs::remove_all(again.out_dir);
  // A loop log has no route file, and a route on the loop is refused.
  RenderRequest loop;
  loop.route.random = false;
  loop.route.junctions = {1, 2};
  loop.out_dir = simtest::temp_dir("loop_route");
  EXPECT_FALSE(render_log(loop, res));
  loop.route = RouteSpec{};
  loop.traffic = "on";
  EXPECT_FALSE(render_log(loop, res)) << "traffic needs the grid";
}

TEST(SimNetwork, TrafficMovesDiffersBetweenSeedsAndNeverTouchesTheRig) {
  const World& w = grid_world();
  RouteSpec spec;
  spec.seed = 2;
  DrivePath d;
  ASSERT_TRUE(plan_drive(*w.network, spec, 400, d));
  TraverseParams tp;
  tp.length_m = 400;
  tp.seed = 2;
  const Traverse tr = plan_traverse(w, *d.path, tp);
  std::vector<Eigen::Isometry3d> ego;
  for (const auto& f : tr.frames) ego.push_back(f.T_world_vehicle);
  TrafficParams p;
  p.seed = 2;
  const Traffic a(w, p, ego);
  p.seed = 3;
  const Traffic b(w, p, ego);
  EXPECT_GE(a.pedestrians(), 50);
  // About 8 cars per km of street at any time, all through the log.
  for (int f : {0, int(ego.size()) / 2, int(ego.size()) - 1}) {
    int cars = 0;
    for (const auto& x : a.agents(f)) cars += x.kind == ObjectKind::MovingCar;
    EXPECT_GE(cars, int(0.6 * 8 * w.network->total_length() / 1000)) << "frame " << f;
  }
  // Within one log: cars drive and people walk.
  const auto t0 = a.agents(0), t1 = a.agents(32);
  int cars_both = 0, cars_moved = 0, walkers_moved = 0;
  for (const auto& x : t0)
    for (const auto& y : t1) {
      if (x.kind != y.kind || x.id != y.id) continue;
      const double moved = (x.p - y.p).norm();
      if (x.kind == ObjectKind::MovingCar) cars_both += 1, cars_moved += moved > 5;
      else walkers_moved += moved > 1;
    }
  EXPECT_GE(cars_both, 15);
  EXPECT_GE(cars_moved, cars_both / 2);
  EXPECT_GE(walkers_moved, a.pedestrians() * 3 / 4);
  // Between traverses (another seed): elsewhere.
  const auto u0 = b.agents(0);
  int same = 0;
  for (const auto& x : t0)
    for (const auto& y : u0) same += (x.p - y.p).norm() < 0.5;
  EXPECT_LT(same, int(t0.size()) / 10);
  // Never a car within the rig's car or another car, at any frame; cars come and go only far from the
  // rig (out of sight); pedestrians stay off the road.
  std::map<int, std::pair<int, int>> life;  // car id -> first, last frame
  for (int f = 0; f < int(ego.size()); ++f) {
    Footprint rig;
    rig.along = (ego[std::size_t(f)].linear() * Eigen::Vector3d::UnitX()).head<2>().normalized();
    rig.c = ego[std::size_t(f)].translation().head<2>() - 0.4 * rig.along;
    rig.half_along = 2.8;
    rig.half_across = 1.0;
    const std::vector<TrafficAgent> now = a.agents(f);
    for (const TrafficAgent& x : now) {
      if (x.kind == ObjectKind::Pedestrian) {
        ASSERT_GT(w.network->distance_to_road(x.p), kRoadHalfWidth + 0.5);
        continue;
      }
      Footprint car;
      car.c = x.p;
      car.along = x.along;
      car.half_along = x.length / 2;
      car.half_across = x.width / 2;
      ASSERT_FALSE(footprints_overlap(rig, car, 0)) << "a car in the rig's car at frame " << f;
      for (const TrafficAgent& y : now) {
        if (y.kind != ObjectKind::MovingCar || y.id <= x.id || (x.p - y.p).norm() > 8) continue;
        Footprint other;
        other.c = y.p;
        other.along = y.along;
        other.half_along = y.length / 2;
        other.half_across = y.width / 2;
        ASSERT_FALSE(footprints_overlap(car, other, 0)) << "cars " << x.id << " and " << y.id << " at frame " << f;
      }
      if (!life.count(x.id)) life[x.id] = {f, f};
      life[x.id].second = f;
    }
  }
  const auto rig_at = [&](int f) { return Vec2(ego[std::size_t(f)].translation().head<2>()); };
  for (const auto& [id, span] : life) {
    for (int f : {span.first, span.second}) {
      if (f == 0 || f == int(ego.size()) - 1) continue;
      for (const TrafficAgent& x : a.agents(f)) {
        if (x.kind != ObjectKind::MovingCar || x.id != id) continue;
        EXPECT_GE((x.p - rig_at(f)).norm(), 249.0) << "car " << id << " appears or vanishes in sight";
      }
    }
  }
  // Rendered: moving objects show in the frames (their ids beyond the World's objects) and move.
  const dub4::StereoCalib calib = default_rig_calib();
  StereoRenderer renderer(w, *find_condition("overcast"), calib, 2);
  std::vector<std::uint8_t> l(std::size_t(calib.width) * calib.height * 3), r(l.size());
  int frames_with_traffic = 0;
  std::vector<std::uint32_t> prev;
  int changed = 0;
  for (int f = 0; f < std::min(int(ego.size()), 480); f += 16) {
    MovingScene scene;
    a.scene(f, renderer.camera(0, ego[std::size_t(f)]).centre_w().cast<double>(), scene);
    FrameDebug dbg;
    renderer.render(f, ego[std::size_t(f)], dub4::make_view(l.data(), calib.width, calib.height, 3),
                    dub4::make_view(r.data(), calib.width, calib.height, 3), &dbg, &scene);
    std::vector<std::uint32_t> mask(dbg.object.size());
    int moving = 0;
    for (std::size_t i = 0; i < dbg.object.size(); ++i) {
      mask[i] = dbg.object[i] != kNoTriangle && dbg.object[i] >= w.objects.size();
      moving += mask[i];
    }
    frames_with_traffic += moving > 50;
    if (!prev.empty() && moving > 50) changed += mask != prev;
    prev = mask;
  }
  EXPECT_GE(frames_with_traffic, 5);
  EXPECT_GE(changed, 3);
}

// The loop as it was before the network existed: its world and a traverse, hashed field by field.
// These constants were taken from the renderer before issue 13; a change here changes every loop log.
TEST(SimNetwork, LoopLayoutIsTheLoopItWas) {
  const World& w = simtest::default_world();
  std::uint64_t h = 1469598103934665603ull;
  auto eat = [&h](const void* p, std::size_t n) {
    const auto* c = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ c[i]) * 1099511628211ull;
  };
  for (const auto& t : w.triangles) {
    eat(t.v.data(), sizeof(float) * 9);
    eat(t.normal.data(), 12);
    eat(t.uv_A.data(), 24);
    eat(t.uv0.data(), 8);
    eat(&t.material, 1);
    eat(&t.flags, 1);
    eat(&t.layout, 2);
    eat(&t.object, 4);
  }
  for (const auto& o : w.objects) {
    eat(&o.kind, 1);
    eat(o.colour.data(), 12);
    eat(o.centre.data(), 24);
  }
  for (const auto& l : w.lamps) {
    eat(l.position.data(), 12);
    eat(&l.sodium, 1);
  }
  for (const auto& c : w.chunks) {
    eat(c.lo.data(), 12);
    eat(c.hi.data(), 12);
    eat(c.triangles.data(), c.triangles.size() * 4);
  }
  eat(w.always.data(), w.always.size() * 4);
  TraverseParams tp;
  tp.length_m = 1500;
  tp.seed = 3;
  const Traverse tr = plan_traverse(w, tp);
  for (const auto& f : tr.frames) {
    eat(&f.t, 8);
    eat(&f.s, 8);
    eat(&f.speed, 8);
    eat(&f.lateral, 8);
    eat(f.T_world_vehicle.matrix().data(), 128);
  }
  eat(tr.knot_s.data(), tr.knot_s.size() * 8);
  eat(tr.knot_offset.data(), tr.knot_offset.size() * 8);
  EXPECT_EQ(w.triangles.size(), 48905u);
  EXPECT_EQ(tr.frames.size(), 3849u);
  EXPECT_EQ(h, 0x05e1507a6b08500cull);
  EXPECT_EQ(w.route, &w.network->streets()[0].centreline);
  EXPECT_TRUE(w.network->junctions().empty());
}
