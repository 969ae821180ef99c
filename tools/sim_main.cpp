// dub4-sim: the synthetic stereo town. Renders logs of traverses under named conditions.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>

#include "firmware/config/cli_flags.h"
#include "tools/common/progress.h"
#include "tools/sim/conditions.h"
#include "tools/sim/contact_sheet.h"
#include "tools/sim/render_log.h"

namespace {

namespace cli = dub4::cli;

const char* kProgram = "dub4-sim";
const char* kSummary = "The synthetic stereo town: renders logs of traverses under named weather/lighting conditions.";

cli::Command conditions_command() {
  return {"dub4-sim conditions", "", "lists the condition presets (name and description)", {}, nullptr, 0, 0};
}

// The tables bind the request the command fills, so the documented defaults are the request's own.
cli::Command render_command(dub4::sim::RenderRequest& r, bool& quiet) {
  return {"dub4-sim render",
          "",
          "renders one traverse of the first METRES of the route as a stereo log; a log already in DIR with the\n"
          "same parameters is kept (cache). --seed varies only the traverse (offsets, speed, vibration, noise),\n"
          "--world the town, --changes a day's structural changes (road works, buildings, parked cars).",
          {cli::value("--condition", "NAME", "weather/lighting preset (dub4-sim conditions)", r.condition),
           cli::required(cli::value("--out", "DIR", "the stereo log directory to write", r.out_dir)),
           cli::value("--length", "METRES", "metres of the route to drive", r.length_m, 1e-3, 100000),
           cli::value("--seed", "N", "traverse seed: lateral offsets, speed, vibration, sensor noise", r.seed, 0,
                      UINT64_MAX),
           cli::value("--world", "N", "town seed: streets, buildings, textures", r.world.world, 0, UINT64_MAX),
           cli::value("--loop-length", "METRES", "length of the town's loop", r.world.loop_length, 200, 10000),
           cli::value("--changes", "N", "structural changes applied to the town (0: none)", r.world.changes, 0, 1000000),
           cli::flag("--quiet", "no progress on stderr", quiet)},
          nullptr,
          0,
          0};
}

cli::Command contact_sheet_command(std::string& out, dub4::sim::WorldParams& wp, int& places) {
  return {"dub4-sim contact-sheet",
          "",
          "the same K places under every condition, side by side, as one PNG",
          {cli::required(cli::value("--out", "FILE.png", "the PNG to write", out)),
           cli::value("--world", "N", "town seed", wp.world, 0, UINT64_MAX),
           cli::value("--places", "K", "places along the route", places, 1, 12)},
          nullptr,
          0,
          0};
}

std::string full_help() {
  dub4::sim::RenderRequest r;
  bool quiet = false;
  std::string out;
  dub4::sim::WorldParams wp;
  int places = 4;
  const cli::Command a = conditions_command(), b = render_command(r, quiet), c = contact_sheet_command(out, wp, places);
  return cli::help(kProgram, kSummary, {&a, &b, &c});
}

int usage_error(const std::string& what, const cli::Command* c = nullptr) { return cli::usage_error(what, c, kProgram); }

int cmd_render(int argc, char** argv) {
  dub4::sim::RenderRequest r;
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
  if (res.cached)
    std::printf("%s: up to date (%d frames, %s, seed %llu)\n", r.out_dir.c_str(), res.frames, r.condition.c_str(),
                (unsigned long long)r.seed);
  else
    std::printf("%s: wrote %d stereo frames (%s, %.0f m, seed %llu, world %llu) in %.1f s render + %.1f s write\n",
                r.out_dir.c_str(), res.frames, r.condition.c_str(), r.length_m, (unsigned long long)r.seed,
                (unsigned long long)r.world.world, res.render_seconds, res.write_seconds);
  return 0;
}

int cmd_contact_sheet(int argc, char** argv) {
  dub4::sim::WorldParams wp;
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

}  // namespace

int main(int argc, char** argv) {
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
  return usage_error("dub4-sim: unknown command " + cmd);
}
