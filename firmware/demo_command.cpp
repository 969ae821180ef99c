// dub4 demo (README command 1, after the build): renders the default town where it is not cached,
// builds a host map from two conditions, exports the pod map, evaluates a third condition against
// ground truth (dub4-eval: P(x > 20 m), RMS errors, the HTML report), runs the pod on that condition
// with CAN written to a candump log, and prints one screen. The host programs run as separate
// processes from the build tree, so the pod binary links no host code.
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>

#include "firmware/pod_commands.h"
#include "tools/common/progress.h"

namespace dub4::pod {
namespace {

namespace fs = std::filesystem;

std::string self_dir() { return fs::canonical("/proc/self/exe").parent_path().string(); }

// Runs a shell command, capturing stdout; stderr passes through (progress, warnings).
int run_capture(const std::string& cmd, std::string& out) {
  out.clear();
  std::FILE* p = popen(cmd.c_str(), "r");
  if (!p) return -1;
  char buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) out.append(buf, n);
  const int st = pclose(p);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

double json_number(const std::string& json, const std::string& key) {
  const auto at = json.find("\"" + key + "\":");
  return at == std::string::npos ? NAN : std::atof(json.c_str() + at + key.size() + 3);
}

}  // namespace

cli::Command demo_flags(DemoFlags& f) {
  return {"dub4 demo",
          "",
          "README command 1 after the build: renders the town where not cached, builds a host map from two\n"
          "conditions, exports the pod map, evaluates a third condition against ground truth, runs the pod on it\n"
          "with CAN written to a candump log, and prints one screen. Every step shows its progress on stderr.",
          {cli::value("--length", "M", "metres of the 1 km town to drive", f.length_m, 50, 1000),
           cli::value("--cache", "DIR", "where the rendered logs, the maps, the report and the CAN log go", f.cache),
           cli::flag("--json", "print the figures as one JSON object instead of the screen", f.json)},
          nullptr,
          0,
          0};
}

int demo_command(int argc, char** argv) {
  DemoFlags f;
  const cli::Command c = demo_flags(f);
  if (cli::wants_help(argc, argv)) {
    std::printf("%s", cli::help(c).c_str());
    return 0;
  }
  if (std::string error; !cli::parse(c, argc, argv, error)) return cli::usage_error(error, &c, "dub4");
  const bool json = f.json;
  const double length = f.length_m;
  const std::string& cache = f.cache;
  const auto t0 = std::chrono::steady_clock::now();
  const auto step = [&t0](int k, const std::string& what) {
    std::fprintf(stderr, "demo [%d/5, %.0f s]: %s\n", k, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
                 what.c_str());
  };
  const std::string bin = self_dir(), tools = bin + "/../tools";
  const std::string sim = tools + "/dub4-sim", map = tools + "/dub4-map", eval = tools + "/eval/dub4-eval";
  fs::create_directories(cache);
  const std::string L = std::to_string(int(length));
  struct Traverse { const char* condition; int seed; std::string dir; };
  Traverse t[3] = {{"overcast", 0, ""}, {"sunny-afternoon", 1, ""}, {"dusk", 4, ""}};
  std::string out, renders;
  const char* user_progress = std::getenv("DUB4_PROGRESS");
  const std::string render_progress = user_progress && !std::strcmp(user_progress, "off") ? "off" : "lines";
  step(1, "render " + L + " m of the town in three conditions, in parallel (kept when already in " + cache + ")");
  for (int k = 0; k < 3; ++k) {  // in parallel: the renderer uses one core, the machine has more
    Traverse& x = t[k];
    x.dir = cache + "/" + x.condition + "-" + L + "m-s" + std::to_string(x.seed);
    // Three processes share the terminal: each reports in whole lines, named by its log.
    renders += "DUB4_PROGRESS=" + render_progress + " " + sim + " render --layout loop --condition " + x.condition + " --length " + L + " --seed " +
               std::to_string(x.seed) + " --out " + x.dir + " >&2 & p" + std::to_string(k) + "=$!; ";
  }
  // Wait for all three even when one fails, so none is left writing after the demo has given up.
  if (run_capture("sh -c '" + renders + "wait $p0; a=$?; wait $p1; b=$?; wait $p2; c=$?; [ $a$b$c = 000 ]'", out) != 0) {
    std::fprintf(stderr, "demo: rendering failed\n");
    return 1;
  }
  const std::string db = cache + "/host.db", bundle = cache + "/pod.dub4map", report = cache + "/report.html",
                    candump = cache + "/pose.candump", poses = cache + "/pod-poses.txt";
  for (const auto& p : {db, db + "-wal", db + "-shm"}) fs::remove(p);
  step(2, std::string("build the host map from ") + t[0].condition + " and " + t[1].condition + " (VO, nodes, loop closures)");
  if (run_capture(map + " build " + t[0].dir + " " + t[1].dir + " --map " + db + " >&2", out) != 0) return 1;
  step(3, "export the pod map");
  if (run_capture(map + " export " + db + " --out " + bundle, out) != 0) return 1;
  std::fprintf(stderr, "%s", out.c_str());
  step(4, std::string("evaluate ") + t[2].condition + " against ground truth (dub4-eval, N_p = 2, N_r = 2)");
  std::string ev;
  if (run_capture(eval + " --map " + db + " --log " + t[2].dir + " --np 2 --nr 2 --json --report " + report, ev) != 0) return 1;
  step(5, std::string("run the pod on ") + t[2].condition + ", CAN to " + candump);
  PodOptions o = default_options();
  o.map_path = bundle;
  o.camera = "log:" + t[2].dir;
  o.can = "candump:" + candump;
  o.rate_hz = 0;  // as fast as it runs; every frame still has the 16 Hz deadline
  o.pose_log = poses;
  o.mlock = false;
  RunSummary s;
  {
    // The pod reports nothing until its run ends: say that it is alive.
    host::Heartbeat beat(std::string("pod on ") + t[2].condition);
    const int rc = run_pod(o, s);
    beat.stop(rc == 0 ? std::to_string(s.report.frames) + " frames" : "failed");
    if (rc != 0) return 1;
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double p20 = json_number(ev, "p_fail_20m"), lat = json_number(ev, "rms_lateral_m"),
               lon = json_number(ev, "rms_longitudinal_m"), head = json_number(ev, "rms_heading_deg");
  const PodReport& r = s.report;
  if (json) {
    std::printf("{\"p_fail_20m\": %.6f, \"rms_lateral_m\": %.4f, \"rms_longitudinal_m\": %.4f, \"rms_heading_deg\": %.4f, "
                "\"latency_ms_median\": %.3f, \"latency_ms_p99\": %.3f, \"deadline_misses\": %d, \"can_frames\": %llu, "
                "\"candump_log\": \"%s\", \"pose_log\": \"%s\", \"report\": \"%s\", \"frames\": %d, \"localised\": %d, "
                "\"seconds\": %.1f}\n",
                p20, lat, lon, head, r.latency_ms_median, r.latency_ms_p99, r.deadline_misses,
                (unsigned long long)r.can_frames, candump.c_str(), poses.c_str(), report.c_str(), r.frames, r.localised, secs);
    return 0;
  }
  std::printf("\n dub4 demo: map from %s + %s, pod on %s (%s m of the 1 km town)\n", t[0].condition, t[1].condition,
              t[2].condition, L.c_str());
  std::printf("   P(x > 20 m)              %.4f\n", p20);
  std::printf("   RMS lateral/long./head.  %.3f m / %.3f m / %.3f deg\n", lat, lon, head);
  std::printf("   frames localised         %d of %d\n", r.localised, r.frames);
  std::printf("   latency frame->CAN       median %.1f ms, p99 %.1f ms, %d deadline misses at 16 Hz\n", r.latency_ms_median,
              r.latency_ms_p99, r.deadline_misses);
  std::printf("   CAN frames written       %llu -> %s\n", (unsigned long long)r.can_frames, candump.c_str());
  std::printf("   HTML report              %s\n", report.c_str());
  std::printf("   took                     %.0f s\n", secs);
  return 0;
}

}  // namespace dub4::pod
