// dub4-sim: the synthetic stereo town. Renders logs of traverses under named conditions.
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "tools/sim/conditions.h"
#include "tools/sim/contact_sheet.h"
#include "tools/sim/render_log.h"

namespace {

const char* kUsage =
    "usage: dub4-sim <command> [options]\n"
    "\n"
    "commands:\n"
    "  conditions                      list the condition presets\n"
    "  render --condition NAME --length METRES --seed N --out DIR\n"
    "         [--world N] [--loop-length METRES] [--changes N] [--quiet]\n"
    "                                  render one traverse of the first METRES of the route as a\n"
    "                                  stereo log; a log already in DIR with the same parameters is\n"
    "                                  kept (cache). --seed varies only the traverse (offsets, speed,\n"
    "                                  vibration, noise); --world the town; --changes N a day's\n"
    "                                  structural changes (road works, buildings, parked cars).\n"
    "  contact-sheet --out FILE.png [--world N] [--places K]\n"
    "                                  the same K places under every condition, side by side\n"
    "\n"
    "defaults: --length 1000 --seed 0 --world 0 --loop-length 1000 --changes 0\n";

bool parse_u64(const char* s, std::uint64_t& out) {
  char* end = nullptr;
  out = std::strtoull(s, &end, 10);
  return end && *end == 0 && *s != '-';
}
bool parse_double(const char* s, double& out) {
  char* end = nullptr;
  out = std::strtod(s, &end);
  return end && *end == 0;
}

int usage_error(const char* what) {
  std::fprintf(stderr, "dub4-sim: %s\n\n%s", what, kUsage);
  return 2;
}

int cmd_render(int argc, char** argv) {
  dub4::sim::RenderRequest r;
  bool quiet = false, have_out = false;
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    const char* v = i + 1 < argc ? argv[i + 1] : nullptr;
    if (a == "--quiet") { quiet = true; continue; }
    if (!v) return usage_error(("missing value after " + a).c_str());
    ++i;
    bool ok = true;
    if (a == "--condition") r.condition = v;
    else if (a == "--length") ok = parse_double(v, r.length_m);
    else if (a == "--seed") ok = parse_u64(v, r.seed);
    else if (a == "--world") ok = parse_u64(v, r.world.world);
    else if (a == "--loop-length") ok = parse_double(v, r.world.loop_length);
    else if (a == "--changes") ok = parse_u64(v, r.world.changes);
    else if (a == "--out") { r.out_dir = v; have_out = true; }
    else return usage_error(("unknown option " + a).c_str());
    if (!ok) return usage_error(("bad value for " + a + ": " + v).c_str());
  }
  if (!have_out) return usage_error("render needs --out DIR");
  const bool tty = !quiet && isatty(2);
  dub4::sim::RenderResult res;
  auto progress = [&](int done, int total) {
    if (!tty || (done % 8 && done != total)) return;
    const int bar = 40 * done / total;
    std::fprintf(stderr, "\r[%.*s%*s] %d/%d frames", bar, "########################################", 40 - bar, "",
                 done, total);
    if (done == total) std::fprintf(stderr, "\n");
  };
  const auto st = dub4::sim::render_log(r, res, progress);
  if (!st) {
    std::fprintf(stderr, "dub4-sim: %s\n", st.message);
    return 1;
  }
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
  std::uint64_t places = 4;
  for (int i = 0; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    bool ok = true;
    if (a == "--out") out = argv[i + 1];
    else if (a == "--world") ok = parse_u64(argv[i + 1], wp.world);
    else if (a == "--places") ok = parse_u64(argv[i + 1], places) && places >= 1 && places <= 12;
    else return usage_error(("unknown option " + a).c_str());
    if (!ok) return usage_error(("bad value for " + a).c_str());
  }
  if (argc % 2) return usage_error("options take a value");
  if (out.empty()) return usage_error("contact-sheet needs --out FILE.png");
  const auto st = dub4::sim::write_contact_sheet(out, wp, int(places));
  if (!st) {
    std::fprintf(stderr, "dub4-sim: %s\n", st.message);
    return 1;
  }
  std::printf("%s: %d places x %zu conditions\n", out.c_str(), int(places), dub4::sim::conditions().size());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return usage_error("no command");
  const std::string cmd = argv[1];
  for (int i = 1; i < argc; ++i)
    if (!std::strcmp(argv[i], "--help") || !std::strcmp(argv[i], "-h")) {
      std::printf("%s", kUsage);
      return 0;
    }
  if (cmd == "conditions") {
    for (const auto& c : dub4::sim::conditions()) std::printf("%-16s %s\n", c.name.c_str(), c.description.c_str());
    return 0;
  }
  if (cmd == "render") return cmd_render(argc - 2, argv + 2);
  if (cmd == "contact-sheet") return cmd_contact_sheet(argc - 2, argv + 2);
  return usage_error(("unknown command " + cmd).c_str());
}
