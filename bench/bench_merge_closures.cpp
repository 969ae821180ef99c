// Loop closures along new experiences (issue #10 figures): renders the town (cached), builds a day map
// from one traverse and exports the pod bundle, then drives the pod twice at night with its journal
// (the day map cannot localise the night: each drive records new experience) and merges each journal
// into the host map as `dub4-map merge` does. Reports per merge the closures along the new experience
// (found by the builder's closure finder from the anchor, no ground truth) and their error against
// the renderer's ground truth (tools/common/closure_error), and, for comparison, what `dub4-map build`
// finds between the same two night traverses.
// Usage: bench_merge_closures [LENGTH_M] [DIR]   (default 500, .cache/bench-merge)
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "firmware/pod/pod_runtime.h"
#include "mapstore/export_bundle.h"
#include "mapstore/journal_merge.h"
#include "tools/common/closure_error.h"
#include "tools/common/map_builder.h"
#include "tools/common/png_io.h"
#include "tools/sim/render_log.h"

namespace {

using namespace dub4;
using Clock = std::chrono::steady_clock;

double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

bool render(const std::string& dir, const char* condition, std::uint64_t seed, double length) {
  sim::RenderRequest r;
  r.condition = condition, r.seed = seed, r.length_m = length, r.out_dir = dir;
  sim::RenderResult res;
  const auto t0 = Clock::now();
  if (!sim::render_log(r, res)) return std::fprintf(stderr, "render %s failed\n", dir.c_str()), false;
  std::printf("log %s: %d frames (%s, %.0f s)\n", dir.c_str(), res.frames, res.cached ? "cached" : "rendered", since(t0));
  return true;
}

void remove_db(const std::string& p) {
  for (const char* s : {"", "-wal", "-shm"}) std::filesystem::remove(p + s);
}

void print_errors(const char* what, const std::vector<host::ClosureError>& e) {
  const host::ErrorSummary s = host::summarise(e);
  std::printf("%s: %d closures; error median %.4f m, p95 %.4f m, max %.4f m; rotation median %.3f deg, max %.3f deg\n",
              what, s.count, s.median_m, s.p95_m, s.max_m, s.median_deg, s.max_deg);
}

}  // namespace

int main(int argc, char** argv) {
  const double length = argc > 1 ? std::atof(argv[1]) : 500;
  const std::string dir = argc > 2 ? argv[2] : ".cache/bench-merge";
  std::filesystem::create_directories(dir);
  const std::string L = std::to_string(int(length));
  const std::string day = dir + "/overcast-" + L + "m-s0", night1 = dir + "/night-" + L + "m-s1",
                    night2 = dir + "/night-" + L + "m-s2";
  if (!render(day, "overcast", 0, length) || !render(night1, "night", 1, length) || !render(night2, "night", 2, length))
    return 1;
  const host::PngDecoder png;
  const std::string db_path = dir + "/host.db", bundle = dir + "/pod.dub4map";
  remove_db(db_path);
  mapstore::MapDb db;
  host::BuildSummary sum;
  auto t0 = Clock::now();
  if (auto r = db.open(db_path, true); !r) return std::fprintf(stderr, "%s\n", r.message.c_str()), 1;
  if (auto r = host::build_experience(db, day, &png, nullptr, sum); !r) return std::fprintf(stderr, "%s\n", r.message.c_str()), 1;
  mapstore::ExportReport ex;
  if (auto r = mapstore::export_bundle(db, bundle, ex); !r) return std::fprintf(stderr, "%s\n", r.message.c_str()), 1;
  std::printf("day map: %d nodes (%.0f s)\n", sum.nodes, since(t0));
  std::map<std::int64_t, std::string> logs;
  {
    std::vector<mapstore::ExperienceInfo> e;
    db.experiences(e);
    logs[e[0].id] = day;
  }

  int experiences_before = 1;
  for (const std::string& night : {night1, night2}) {
    const std::string journal = night + ".journal";
    remove_db(journal);
    pod::PodOptions o;
    o.map_path = bundle;
    o.camera = "log:" + night;
    o.rate_hz = 0;
    o.mlock = false;
    o.virtual_clock = true;
    o.journal = journal;
    pod::PodRuntime pod;
    if (auto st = pod.init(o); !st) return std::fprintf(stderr, "pod: %s\n", st.message), 1;
    t0 = Clock::now();
    const pod::PodReport r = pod.run();
    std::printf("pod on %s: %d frames, %d localised, %llu experiences written (%.0f s)\n", night.c_str(), r.frames,
                r.localised, (unsigned long long)r.experiences_written, since(t0));
    t0 = Clock::now();
    const mapstore::MergeReport m = mapstore::merge_journal(db, journal);
    if (!m.ok()) return std::fprintf(stderr, "merge: %s\n", m.message.c_str()), 1;
    std::printf("merge: %d experiences, %d nodes, %d closures along them (%d match attempts), %d loop-closure edges in "
                "all (%.0f s)\n",
                m.experiences, m.nodes, m.closures_along, m.closure_attempts, m.loop_closures, since(t0));
    std::vector<mapstore::ExperienceInfo> e;
    db.experiences(e);
    std::vector<host::ClosureError> along, links;
    for (std::size_t i = std::size_t(experiences_before); i < e.size(); ++i) logs[e[i].id] = night;
    for (std::size_t i = std::size_t(experiences_before); i < e.size(); ++i) {
      std::vector<host::ClosureError> from;
      if (auto res = host::closure_errors(db, logs, e[i].id, from); !res) return std::fprintf(stderr, "%s\n", res.message.c_str()), 1;
      for (const auto& c : from) (c.dst_experience == logs.begin()->first ? links : along).push_back(c);
    }
    print_errors("  closures along, to older night experience", along);
    print_errors("  anchor and resume links, to the day map", links);
    experiences_before = int(e.size());
  }

  // The builder on the same two night traverses, for comparison.
  const std::string nn = dir + "/night-night.db";
  remove_db(nn);
  mapstore::MapDb b;
  t0 = Clock::now();
  if (auto r = b.open(nn, true); !r) return 1;
  host::BuildSummary s1, s2;
  if (auto r = host::build_experience(b, night1, &png, nullptr, s1); !r) return std::fprintf(stderr, "%s\n", r.message.c_str()), 1;
  if (auto r = host::build_experience(b, night2, &png, nullptr, s2); !r) return std::fprintf(stderr, "%s\n", r.message.c_str()), 1;
  std::vector<mapstore::ExperienceInfo> be;
  b.experiences(be);
  std::vector<host::ClosureError> built;
  if (auto r = host::closure_errors(b, {{be[0].id, night1}, {be[1].id, night2}}, be[1].id, built); !r)
    return std::fprintf(stderr, "%s\n", r.message.c_str()), 1;
  std::printf("dub4-map build night + night: %d nodes in the second, %d closures (%.0f s)\n", s2.nodes, s2.closures, since(t0));
  print_errors("  builder's closures", built);
  return 0;
}
