#include "tools/sim/drive_path.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <queue>
#include <sstream>

#include "hal/log/text_io.h"
#include "tools/sim/random.h"

namespace dub4::sim {
namespace {

using Vec2 = Eigen::Vector2d;

double heading(const Vec2& d) { return std::atan2(d.y(), d.x()); }

// Travelling street `street` in direction `dir`: the junction it arrives at and that end's index.
int arrival_end(int dir) { return dir > 0 ? 1 : 0; }

struct Leg {
  int street, dir;
};

// The turn at junction `j` from arm `in` (the street we arrive on) to arm `out`.
struct Turn {
  double u = 0;       // the arc starts and ends this far from the junction centre, along the arms
  double turn = 0;    // radians, + right
  double radius = 0;  // inf when straight
};
Turn turn_at(const Junction& j, int in, int out) {
  const JunctionArm& a = j.arms[std::size_t(in)];
  const JunctionArm& b = j.arms[std::size_t(out)];
  Turn t;
  t.u = std::min(a.cut, b.cut);
  t.turn = std::remainder(heading(b.dir) - heading(-a.dir), 2 * M_PI);
  const double phi = M_PI - std::fabs(t.turn);  // between the two arms
  t.radius = std::fabs(t.turn) < 1e-6 ? INFINITY : t.u * std::tan(phi / 2);
  return t;
}

// Appends a street's centreline from street_s0 to street_s1 (either order) every 0.25 m.
void append_street(std::vector<Vec2>& out, const Route& r, double a, double b) {
  const int n = std::max(1, int(std::ceil(std::fabs(b - a) / 0.25)));
  for (int k = 0; k <= n; ++k) out.push_back(r.at(a + (b - a) * k / n).p);
}

double polyline_length(const std::vector<Vec2>& p) {
  double len = 0;
  for (std::size_t i = 1; i < p.size(); ++i) len += (p[i] - p[i - 1]).norm();
  return len;
}

// Builds the path and the pieces from a sequence of legs; the first leg starts at first_s (its own
// arc length), the last stops at the mouth of its arrival junction.
void assemble(const RoadNetwork& net, const std::vector<Leg>& legs, double first_s, DrivePath& out) {
  std::vector<Vec2> poly;
  out.pieces.clear();
  double s_here = first_s;  // on the current street
  for (std::size_t k = 0; k < legs.size(); ++k) {
    const Street& st = net.streets()[std::size_t(legs[k].street)];
    const Route& r = st.centreline;
    const int e = arrival_end(legs[k].dir);
    const int jid = st.end[e].junction;
    const Junction& j = net.junctions()[std::size_t(jid)];
    const int in = net.arm_of(jid, legs[k].street, e);
    Turn t;
    int out_arm = -1;
    if (k + 1 < legs.size()) {
      out_arm = net.arm_of(jid, legs[k + 1].street, legs[k + 1].dir > 0 ? 0 : 1);
      t = turn_at(j, in, out_arm);
    } else {
      t.u = j.arms[std::size_t(in)].cut;  // stop at the junction's mouth
    }
    const double s_end = legs[k].dir > 0 ? r.length() - t.u : t.u;
    RoutePiece street;
    street.kind = RoutePiece::Kind::Street;
    street.id = legs[k].street;
    street.dir = legs[k].dir;
    street.street_s0 = s_here;
    street.street_s1 = s_end;
    street.s0 = poly.empty() ? 0.0 : polyline_length(poly);
    if (!poly.empty()) poly.pop_back();  // the street's first point is the arc's last
    append_street(poly, r, s_here, s_end);
    street.s1 = polyline_length(poly);
    out.pieces.push_back(street);
    if (k + 1 == legs.size()) break;
    RoutePiece turn;
    turn.kind = RoutePiece::Kind::Junction;
    turn.id = jid;
    turn.from_street = legs[k].street;
    turn.to_street = legs[k + 1].street;
    turn.turn = t.turn;
    turn.s0 = street.s1;
    const JunctionArm& b = j.arms[std::size_t(out_arm)];
    const Vec2 start = poly.back(), travel = -j.arms[std::size_t(in)].dir;
    if (std::isfinite(t.radius)) append_arc(poly, start, travel, t.turn, t.radius, 0.25);
    else poly.push_back(j.p + t.u * b.dir);
    poly.back() = j.p + t.u * b.dir;  // exactly on the next street
    turn.s1 = polyline_length(poly);
    out.pieces.push_back(turn);
    const Street& next = net.streets()[std::size_t(legs[k + 1].street)];
    s_here = legs[k + 1].dir > 0 ? t.u : next.centreline.length() - t.u;
  }
  out.path = std::make_unique<Route>(poly);
}

}  // namespace

bool parse_route_spec(const std::string& text, RouteSpec& out, std::string& error) {
  out = RouteSpec{};
  if (text == "random") return true;
  out.random = false;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    char* end = nullptr;
    const long v = std::strtol(item.c_str(), &end, 10);
    if (item.empty() || *end != '\0' || v < 0 || v > 1000000) {
      error = "route: '" + item + "' is not a junction id (expected 'random' or ids like 3,4,10)";
      return false;
    }
    out.junctions.push_back(int(v));
  }
  if (out.junctions.size() < 2) {
    error = "route: give 'random' or at least two junction ids, e.g. 3,4";
    return false;
  }
  return true;
}

std::string route_spec_text(const RouteSpec& spec) {
  if (spec.random) return "random";
  std::string s;
  for (std::size_t i = 0; i < spec.junctions.size(); ++i) {
    if (i) s += ',';
    s += std::to_string(spec.junctions[i]);
  }
  return s;
}

const char* turn_name(double turn) {
  if (std::fabs(turn) < 20 * M_PI / 180) return "straight";
  return turn > 0 ? "right" : "left";
}

std::vector<int> DrivePath::junctions() const {
  std::vector<int> j;
  for (const auto& p : pieces)
    if (p.kind == RoutePiece::Kind::Junction) j.push_back(p.id);
  return j;
}

hal::Status plan_drive(const RoadNetwork& net, const RouteSpec& spec, double min_length, DrivePath& out) {
  if (net.junctions().empty()) return hal::Status::error("route: the %s layout has no junctions", layout_name(net.layout()));
  const auto& streets = net.streets();
  auto length_of = [&](int si) { return streets[std::size_t(si)].centreline.length(); };
  // The arms of the junction a leg arrives at, except the one it came in by (no U-turns).
  auto exits = [&](const Leg& leg) {
    const int e = arrival_end(leg.dir);
    const int jid = streets[std::size_t(leg.street)].end[e].junction;
    std::vector<Leg> next;
    for (const JunctionArm& a : net.junctions()[std::size_t(jid)].arms) {
      if (a.street == leg.street && a.end == e) continue;
      next.push_back({a.street, a.end == 0 ? 1 : -1});
    }
    return next;
  };
  std::vector<Leg> legs;
  double first_s = 0;
  if (spec.random) {
    if (!(min_length > 0)) return hal::Status::error("route: length must be positive");
    Rng rng(hash_combine(spec.seed, 0x524F555445ull));
    double total = net.total_length(), pick = rng.uniform(0, total);
    int si = 0;
    while (si + 1 < int(streets.size()) && pick > length_of(si)) pick -= length_of(si++);
    const Street& st = streets[std::size_t(si)];
    const int dir = rng.chance(0.5) ? 1 : -1;
    first_s = rng.uniform(st.end[0].cut + 5, std::max(st.end[0].cut + 5, length_of(si) - st.end[1].cut - 5));
    legs.push_back({si, dir});
    double driven = dir > 0 ? length_of(si) - first_s : first_s;
    // Turns cut corners and the last street stops at its junction's mouth: a margin past 60 m.
    while (driven < min_length + 60 + 30.0 * double(legs.size())) {
      const std::vector<Leg> next = exits(legs.back());
      // Straight on twice as likely as each turn.
      const int e = arrival_end(legs.back().dir);
      const int jid = streets[std::size_t(legs.back().street)].end[e].junction;
      const Junction& j = net.junctions()[std::size_t(jid)];
      const int in = net.arm_of(jid, legs.back().street, e);
      std::vector<double> w;
      double wsum = 0;
      for (const Leg& l : next) {
        const Turn t = turn_at(j, in, net.arm_of(jid, l.street, l.dir > 0 ? 0 : 1));
        w.push_back(std::fabs(t.turn) < 20 * M_PI / 180 ? 2.0 : 1.0);
        wsum += w.back();
      }
      double x = rng.uniform(0, wsum);
      std::size_t k = 0;
      while (k + 1 < next.size() && x > w[k]) x -= w[k++];
      legs.push_back(next[k]);
      driven += length_of(next[k].street);
    }
  } else {
    const int nj = int(net.junctions().size());
    for (std::size_t i = 0; i < spec.junctions.size(); ++i) {
      if (spec.junctions[i] < 0 || spec.junctions[i] >= nj)
        return hal::Status::error("route: junction %d does not exist (this town has junctions 0..%d)", spec.junctions[i],
                                  nj - 1);
      if (i > 0 && spec.junctions[i] == spec.junctions[i - 1])
        return hal::Status::error("route: junction %d twice in a row", spec.junctions[i]);
    }
    // Dijkstra over directed streets (state: street and direction, arriving at its end junction).
    auto state = [](const Leg& l) { return l.street * 2 + (l.dir > 0 ? 1 : 0); };
    auto arrives = [&](const Leg& l) { return streets[std::size_t(l.street)].end[arrival_end(l.dir)].junction; };
    std::vector<Leg> start_options;
    for (const JunctionArm& a : net.junctions()[std::size_t(spec.junctions[0])].arms)
      start_options.push_back({a.street, a.end == 0 ? 1 : -1});
    for (std::size_t i = 1; i < spec.junctions.size(); ++i) {
      const int goal = spec.junctions[i];
      const std::size_t ns = streets.size() * 2;
      std::vector<double> cost(ns, INFINITY);
      std::vector<int> prev(ns, -1);
      using Item = std::pair<double, int>;
      std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q;
      const std::vector<Leg> starts = legs.empty() ? start_options : exits(legs.back());
      for (const Leg& l : starts) {
        const int s = state(l);
        if (length_of(l.street) < cost[std::size_t(s)]) {
          cost[std::size_t(s)] = length_of(l.street);
          q.push({cost[std::size_t(s)], s});
        }
      }
      int found = -1;
      while (!q.empty()) {
        const auto [c, s] = q.top();
        q.pop();
        if (c > cost[std::size_t(s)]) continue;
        const Leg l{s / 2, s % 2 ? 1 : -1};
        if (arrives(l) == goal) {
          found = s;
          break;
        }
        for (const Leg& n : exits(l)) {
          const int t = state(n);
          const double nc = c + length_of(n.street);
          if (nc < cost[std::size_t(t)]) {
            cost[std::size_t(t)] = nc;
            prev[std::size_t(t)] = s;
            q.push({nc, t});
          }
        }
      }
      if (found < 0) return hal::Status::error("route: no way from junction %d to %d", spec.junctions[i - 1], goal);
      std::vector<Leg> part;
      for (int s = found; s >= 0; s = prev[std::size_t(s)]) part.push_back({s / 2, s % 2 ? 1 : -1});
      legs.insert(legs.end(), part.rbegin(), part.rend());
    }
    const Street& st = streets[std::size_t(legs[0].street)];
    first_s = legs[0].dir > 0 ? st.end[0].cut : st.centreline.length() - st.end[1].cut;
  }
  assemble(net, legs, first_s, out);
  return hal::Status::success();
}

std::string route_file_text(const DrivePath& d, const RouteSpec& spec, std::uint64_t world, double driven,
                            const std::vector<double>& frame_s) {
  std::string t =
      "# dub4-sim: the drive's route through the road network (docs/LOG_FORMAT.md, route.txt)\n"
      "# street ID DIR S0 S1 FIRST_FRAME LAST_FRAME STREET_S0 STREET_S1\n"
      "# junction ID S0 S1 FIRST_FRAME LAST_FRAME FROM_STREET TO_STREET TURN DEGREES\n";
  char buf[256];
  if (spec.random) {
    std::snprintf(buf, sizeof buf, "route random seed %llu\n", (unsigned long long)spec.seed);
    t += buf;
  } else {
    t += "route junctions";
    for (int j : spec.junctions) {
      t += ' ';
      t += std::to_string(j);
    }
    t += "\n";
  }
  std::snprintf(buf, sizeof buf, "world %llu\ndriven %.3f\n", (unsigned long long)world, driven);
  t += buf;
  for (const RoutePiece& p : d.pieces) {
    if (p.s0 > driven) break;
    const double s1 = std::min(p.s1, driven);
    int f0 = -1, f1 = -1;
    for (std::size_t i = 0; i < frame_s.size(); ++i) {
      const bool last = &p == &d.pieces.back() || p.s1 >= driven;
      if (frame_s[i] >= p.s0 && (frame_s[i] < p.s1 || (last && frame_s[i] <= s1 + 1e-9))) {
        if (f0 < 0) f0 = int(i);
        f1 = int(i);
      }
    }
    if (p.kind == RoutePiece::Kind::Street) {
      // The street's own s where the drive stops, if it stops on it.
      const double frac = p.s1 > p.s0 ? (s1 - p.s0) / (p.s1 - p.s0) : 1.0;
      const double ss1 = p.street_s0 + frac * (p.street_s1 - p.street_s0);
      std::snprintf(buf, sizeof buf, "street %d %c %.3f %.3f %d %d %.3f %.3f\n", p.id, p.dir > 0 ? '+' : '-', p.s0, s1,
                    f0, f1, p.street_s0, ss1);
    } else {
      std::snprintf(buf, sizeof buf, "junction %d %.3f %.3f %d %d %d %d %s %.1f\n", p.id, p.s0, s1, f0, f1,
                    p.from_street, p.to_street, turn_name(p.turn), std::fabs(p.turn) * 180 / M_PI);
    }
    t += buf;
  }
  return t;
}

hal::Status read_route_file(const std::string& path, RouteFile& out) {
  out = RouteFile{};
  return hal::for_each_data_line(path, [&](int line, const std::string& text) {
    std::istringstream in(text);
    std::string key;
    in >> key;
    auto bad = [&] { return hal::Status::error("%s:%d: malformed '%s' line", path.c_str(), line, key.c_str()); };
    if (key == "route") {
      std::string rest;
      std::getline(in, rest);
      out.route = rest.substr(rest.find_first_not_of(' ') == std::string::npos ? 0 : rest.find_first_not_of(' '));
    } else if (key == "world") {
      if (!(in >> out.world)) return bad();
    } else if (key == "driven") {
      if (!(in >> out.driven)) return bad();
    } else if (key == "street" || key == "junction") {
      RouteFilePiece p;
      p.piece.kind = key == "street" ? RoutePiece::Kind::Street : RoutePiece::Kind::Junction;
      if (!(in >> p.piece.id)) return bad();
      if (key == "street") {
        char dir = 0;
        if (!(in >> dir >> p.piece.s0 >> p.piece.s1 >> p.first_frame >> p.last_frame >> p.piece.street_s0 >>
              p.piece.street_s1) ||
            (dir != '+' && dir != '-'))
          return bad();
        p.piece.dir = dir == '+' ? 1 : -1;
      } else {
        std::string turn;
        double degrees = 0;
        if (!(in >> p.piece.s0 >> p.piece.s1 >> p.first_frame >> p.last_frame >> p.piece.from_street >>
              p.piece.to_street >> turn >> degrees))
          return bad();
        if (turn != "left" && turn != "right" && turn != "straight") return bad();
        p.piece.turn = (turn == "left" ? -1 : 1) * degrees * M_PI / 180;
      }
      std::string extra;
      if (in >> extra) return bad();
      out.pieces.push_back(p);
    } else {
      return hal::Status::error("%s:%d: unknown line '%s'", path.c_str(), line, key.c_str());
    }
    return hal::Status::success();
  });
}

}  // namespace dub4::sim
