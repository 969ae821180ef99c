// dub4-sim: the synthetic stereo town. Renders logs of traverses under named conditions.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>

#include "firmware/config/cli_flags.h"
#include "tools/common/progress.h"
#include "tools/sim/conditions.h"
#include "tools/sim/contact_sheet.h"
#include "tools/sim/render_log.h"
#include "tools/sim/world.h"

namespace {

namespace cli = dub4::cli;

const char* kProgram = "dub4-sim";
const char* kSummary = "The synthetic stereo town: renders logs of traverses under named weather/lighting conditions.";

cli::Command conditions_command() {
  return {"dub4-sim conditions", "", "lists the condition presets (name and description)", {}, nullptr, 0, 0};
}

// The layout flag: the town's streets as a grid (the default) or the single loop of the first towns.
cli::Flag layout_flag(dub4::sim::WorldParams& wp) {
  return cli::custom("--layout", "grid|loop",
                     "the town's roads: a network of streets with junctions, or the single loop of the first towns",
                     dub4::sim::layout_name(wp.layout), [&wp](const std::string& v, std::string& error) {
                       if (dub4::sim::parse_layout(v, wp.layout)) return true;
                       error = "--layout: '" + v + "' is not grid or loop";
                       return false;
                     });
}

// The tables bind the request the command fills, so the documented defaults are the request's own.
cli::Command render_command(dub4::sim::RenderRequest& r, bool& quiet) {
  return {"dub4-sim render",
          "",
          "renders one traverse of the first METRES of a route as a stereo log; a log already in DIR with the\n"
          "same parameters is kept (cache). --seed varies only the traverse (offsets, speed, vibration, noise,\n"
          "traffic) and, unless --route-seed is given, a random route; --world the town, --changes a day's\n"
          "structural changes (road works, buildings, parked cars). On a grid the log's route.txt holds the\n"
          "route (docs/LOG_FORMAT.md); `dub4-sim network` lists the junctions.",
          {cli::value("--condition", "NAME", "weather/lighting preset (dub4-sim conditions)", r.condition),
           cli::required(cli::value("--out", "DIR", "the stereo log directory to write", r.out_dir)),
           cli::value("--length", "METRES", "metres of the route to drive (a junction route ends at its last junction)",
                      r.length_m, 1e-3, 100000),
           cli::value("--seed", "N", "traverse seed: lateral offsets, speed, vibration, sensor noise, traffic", r.seed,
                      0, UINT64_MAX),
           cli::value("--world", "N", "town seed: streets, buildings, textures", r.world.world, 0, UINT64_MAX),
           layout_flag(r.world),
           cli::custom("--route", "random|J1,J2,...",
                       "grid: a random drive through the junctions, or the junctions to pass in order (shortest way)",
                       dub4::sim::route_spec_text(r.route), [&r](const std::string& v, std::string& error) {
                         return dub4::sim::parse_route_spec(v, r.route, error);
                       }),
           cli::custom("--route-seed", "N", "grid: the random route's seed (streets and turns)", "the --seed",
                       [&r](const std::string& v, std::string& error) {
                         long long n = 0;
                         if (!cli::parse_integer(v, n) || n < 0) {
                           error = "--route-seed: '" + v + "' is not a non-negative integer";
                           return false;
                         }
                         r.route_seed = std::uint64_t(n);
                         return true;
                       }),
           cli::value("--traffic", "auto|on|off", "moving cars and pedestrians (auto: on for a grid, off for the loop)",
                      r.traffic),
           cli::value("--loop-length", "METRES", "loop: length of the town's loop", r.world.loop_length, 200, 10000),
           cli::value("--changes", "N", "structural changes applied to the town (0: none)", r.world.changes, 0, 1000000),
           cli::flag("--quiet", "no progress on stderr", quiet)},
          nullptr,
          0,
          0};
}

cli::Command contact_sheet_command(std::string& out, dub4::sim::WorldParams& wp, int& places) {
  return {"dub4-sim contact-sheet",
          "",
          "the same K places under every condition, side by side, as one PNG (grid: along a random route)",
          {cli::required(cli::value("--out", "FILE.png", "the PNG to write", out)),
           cli::value("--world", "N", "town seed", wp.world, 0, UINT64_MAX), layout_flag(wp),
           cli::value("--places", "K", "places along the route", places, 1, 12)},
          nullptr,
          0,
          0};
}

cli::Command network_command(dub4::sim::WorldParams& wp, bool& json) {
  return {"dub4-sim network",
          "",
          "the town's road network: every junction (id, position, kind, the streets leaving it and where they\n"
          "lead) and every street (id, its junctions, length); the ids are those --route takes",
          {cli::value("--world", "N", "town seed", wp.world, 0, UINT64_MAX), layout_flag(wp),
           cli::flag("--json", "one JSON object instead of text", json)},
          nullptr,
          0,
          0};
}

// The render request and world parameters as the commands start: the town is a grid unless asked.
dub4::sim::RenderRequest default_request() {
  dub4::sim::RenderRequest r;
  r.world.layout = dub4::sim::Layout::Grid;
  return r;
}
dub4::sim::WorldParams default_world() {
  dub4::sim::WorldParams wp;
  wp.layout = dub4::sim::Layout::Grid;
  return wp;
}

std::string full_help() {
  dub4::sim::RenderRequest r = default_request();
  bool quiet = false, json = false;
  std::string out;
  dub4::sim::WorldParams wp = default_world(), wn = default_world();
  int places = 4;
  const cli::Command a = conditions_command(), b = render_command(r, quiet), c = contact_sheet_command(out, wp, places),
                     d = network_command(wn, json);
  return cli::help(kProgram, kSummary, {&a, &b, &c, &d});
}

int usage_error(const std::string& what, const cli::Command* c = nullptr) { return cli::usage_error(what, c, kProgram); }

int cmd_render(int argc, char** argv) {
  dub4::sim::RenderRequest r = default_request();
  bool quiet = false;
  const cli::Command c = render_command(r, quiet);
  if (cli::wants_help(argc, argv)) {
    std::printf("%s", cli::help(c).c_str());
    return 0;
  }
  std::string error;
  if (!cli::parse(c, argc, argv, error)) return usage_error(error, &c);
  const std::string dir = std::filesystem::path(r.out_dir).filename().string();
  dub4::host::ProgressReporter progress("render " + (dir.empty() ? r.condition : dir), "frames", 0,
                                        quiet ? dub4::host::ProgressStyle::Off : dub4::host::progress_style());
  dub4::sim::RenderResult res;
  const auto st = dub4::sim::render_log(r, res, [&](int done, int total) { progress.update(done, total); });
  if (!st) {
    progress.finish("failed");
    std::fprintf(stderr, "dub4-sim: %s\n", st.message);
    return 1;
  }
  progress.finish(res.cached ? "up to date" : "");
  if (res.cached) {
    std::printf("%s: up to date (%d frames, %s, seed %llu)\n", r.out_dir.c_str(), res.frames, r.condition.c_str(),
                (unsigned long long)r.seed);
    return 0;
  }
  const bool grid = r.world.layout == dub4::sim::Layout::Grid;
  std::printf("%s: wrote %d stereo frames (%s, %.0f m, seed %llu, world %llu%s) in %.1f s render + %.1f s write\n",
              r.out_dir.c_str(), res.frames, r.condition.c_str(), grid ? res.driven_m : r.length_m,
              (unsigned long long)r.seed, (unsigned long long)r.world.world, grid ? ", grid" : "", res.render_seconds,
              res.write_seconds);
  if (grid) {
    std::string js;
    for (int j : res.junctions) {
      js += ' ';
      js += std::to_string(j);
    }
    std::printf("  route %s: junctions%s; traffic: %d cars (left out: %d near the rig, %d near other cars), %d pedestrians\n",
                dub4::sim::route_spec_text(r.route).c_str(), js.empty() ? " none" : js.c_str(), res.cars,
                res.cars_left_out_near_rig, res.cars_left_out_near_cars, res.pedestrians);
  }
  return 0;
}

int cmd_contact_sheet(int argc, char** argv) {
  dub4::sim::WorldParams wp = default_world();
  std::string out;
  int places = 4;
  const cli::Command c = contact_sheet_command(out, wp, places);
  if (cli::wants_help(argc, argv)) {
    std::printf("%s", cli::help(c).c_str());
    return 0;
  }
  std::string error;
  if (!cli::parse(c, argc, argv, error)) return usage_error(error, &c);
  const auto st = dub4::sim::write_contact_sheet(out, wp, places);
  if (!st) {
    std::fprintf(stderr, "dub4-sim: %s\n", st.message);
    return 1;
  }
  std::printf("%s: %d places x %zu conditions\n", out.c_str(), places, dub4::sim::conditions().size());
  return 0;
}

const char* junction_kind(const dub4::sim::Junction& j) {
  if (j.arms.size() == 4) return "crossroads";
  return j.arms.size() == 3 ? "T-junction" : "junction";
}

int cmd_network(int argc, char** argv) {
  dub4::sim::WorldParams wp = default_world();
  bool json = false;
  const cli::Command c = network_command(wp, json);
  if (cli::wants_help(argc, argv)) {
    std::printf("%s", cli::help(c).c_str());
    return 0;
  }
  std::string error;
  if (!cli::parse(c, argc, argv, error)) return usage_error(error, &c);
  const dub4::sim::RoadNetwork net = wp.layout == dub4::sim::Layout::Grid ? dub4::sim::RoadNetwork::grid(wp.world)
                                                                          : dub4::sim::RoadNetwork::loop(wp.loop_length, wp.world);
  const auto& streets = net.streets();
  const auto& junctions = net.junctions();
  auto other_end = [&](const dub4::sim::JunctionArm& a) { return streets[std::size_t(a.street)].end[1 - a.end].junction; };
  if (json) {
    std::printf("{\"world\": %llu, \"layout\": \"%s\", \"length_m\": %.1f, \"junctions\": [",
                (unsigned long long)wp.world, dub4::sim::layout_name(net.layout()), net.total_length());
    for (std::size_t i = 0; i < junctions.size(); ++i) {
      const auto& j = junctions[i];
      std::printf("%s\n  {\"id\": %zu, \"x\": %.2f, \"y\": %.2f, \"kind\": \"%s\", \"arms\": [", i ? "," : "", i,
                  j.p.x(), j.p.y(), junction_kind(j));
      for (std::size_t k = 0; k < j.arms.size(); ++k)
        std::printf("%s{\"street\": %d, \"to\": %d, \"heading_deg\": %.1f, \"give_way\": %s}", k ? ", " : "",
                    j.arms[k].street, other_end(j.arms[k]), std::atan2(j.arms[k].dir.y(), j.arms[k].dir.x()) * 180 / M_PI,
                    j.arms[k].give_way ? "true" : "false");
      std::printf("]}");
    }
    std::printf("],\n \"streets\": [");
    for (std::size_t i = 0; i < streets.size(); ++i)
      std::printf("%s\n  {\"id\": %zu, \"from\": %d, \"to\": %d, \"length_m\": %.2f}", i ? "," : "", i,
                  streets[i].end[0].junction, streets[i].end[1].junction, streets[i].centreline.length());
    std::printf("]}\n");
    return 0;
  }
  std::printf("town %llu: %s, %zu streets, %zu junctions, %.0f m of street (x north, y east, metres)\n",
              (unsigned long long)wp.world, dub4::sim::layout_name(net.layout()), streets.size(), junctions.size(),
              net.total_length());
  for (std::size_t i = 0; i < junctions.size(); ++i) {
    const auto& j = junctions[i];
    std::printf("junction %zu at (%.1f, %.1f), %s:", i, j.p.x(), j.p.y(), junction_kind(j));
    for (const auto& a : j.arms)
      std::printf(" street %d to junction %d (heading %.0f deg%s);", a.street, other_end(a),
                  std::atan2(a.dir.y(), a.dir.x()) * 180 / M_PI, a.give_way ? ", gives way" : "");
    std::printf("\n");
  }
  for (std::size_t i = 0; i < streets.size(); ++i)
    std::printf("street %zu: junction %d to junction %d, %.1f m\n", i, streets[i].end[0].junction,
                streets[i].end[1].junction, streets[i].centreline.length());
  return 0;
}

}  // namespace

static int program_main(int argc, char** argv) {
  if (argc < 2) return usage_error("dub4-sim: no command");
  const std::string cmd = argv[1];
  if (cmd == "--help" || cmd == "-h") {
    std::printf("%s", full_help().c_str());
    return 0;
  }
  if (cmd == "conditions") {
    const cli::Command c = conditions_command();
    if (cli::wants_help(argc - 2, argv + 2)) {
      std::printf("%s", cli::help(c).c_str());
      return 0;
    }
    if (std::string error; !cli::parse(c, argc - 2, argv + 2, error)) return usage_error(error, &c);
    for (const auto& c : dub4::sim::conditions()) std::printf("%-16s %s\n", c.name.c_str(), c.description.c_str());
    return 0;
  }
  if (cmd == "render") return cmd_render(argc - 2, argv + 2);
  if (cmd == "contact-sheet") return cmd_contact_sheet(argc - 2, argv + 2);
  if (cmd == "network") return cmd_network(argc - 2, argv + 2);
  return usage_error("dub4-sim: unknown command " + cmd);
}

// Any exception is an error message and exit status 70, never an abort (issue 14).
int main(int argc, char** argv) { return dub4::cli::guarded_main("dub4-sim", argc, argv, program_main); }
