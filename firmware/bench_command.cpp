// dub4 bench: the pod on constrained hardware. Sweeps N_p in {1, 2} and N_r in {1, 2, 4} with workers
// pinned to CPUs, and reports per setting the frame->CAN latency percentiles, deadline misses and
// P(x > 20 m) (from the pod's own localisation flags and the camera log's ground-truth distance).
// Defaults to the demo's map and third condition (run `dub4 demo` first).
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "core/localise/open_loop.h"
#include "firmware/pod_commands.h"
#include "hal/log/stereo_log.h"

namespace dub4::pod {
namespace {

// P(x > 20 m) of one pass over the log: the pod's own localisation flags cut the traverse into
// open-loop stretches, measured along the log's ground truth (scoring only).
double p_fail_20m(const std::vector<PoseRecord>& poses, const hal::StereoLogReader& log) {
  OpenLoopStretches s;
  for (std::size_t i = 1; i < poses.size(); ++i) {
    const int a = int(poses[i - 1].frame) % log.frame_count(), b = int(poses[i].frame) % log.frame_count();
    const double step = b > a ? (log.ground_truth(b).translation() - log.ground_truth(a).translation()).norm() : 0;
    s.frame(step, poses[i].localised);
  }
  s.finish();
  return p_open_loop(s.stretches(), s.driven_m(), 20);
}

}  // namespace

cli::Command bench_flags(BenchFlags& f) {
  return {"dub4 bench",
          "",
          "the pod on constrained hardware: N_p in {1, 2} x N_r in {1, 2, 4} with workers pinned to CPUs;\n"
          "latency percentiles, deadline misses and P(x > 20 m) per setting (docs/POD.md). Run `dub4 demo` first\n"
          "for the default map and camera log.",
          {cli::value("--map", "pod.dub4map", "the pod map", f.map),
           cli::value("--camera", "log:DIR", "the camera log (with ground truth, for P(x > 20 m))", f.camera),
           cli::value("--rate", "HZ", "camera rate; 0: as fast as the pod runs (every frame keeps the 16 Hz deadline)",
                      f.rate_hz, 0, 1000),
           cli::flag("--json", "one JSON object per setting", f.json)},
          nullptr,
          0,
          0};
}

int bench_command(int argc, char** argv) {
  BenchFlags f;
  const cli::Command c = bench_flags(f);
  if (cli::wants_help(argc, argv)) {
    std::printf("%s", cli::help(c).c_str());
    return 0;
  }
  if (std::string error; !cli::parse(c, argc, argv, error)) return cli::usage_error(error, &c, "dub4");
  const bool json = f.json;
  const std::string &map = f.map, &camera = f.camera;
  const double rate = f.rate_hz;
  hal::StereoLogReader log;
  if (auto st = hal::StereoLogReader::open(camera.substr(camera.find(':') + 1), log); !st || !log.has_ground_truth()) {
    std::fprintf(stderr, "dub4 bench: %s\n", st ? "the camera log has no ground truth" : st.message);
    return 1;
  }
  if (!json) std::printf("%-4s %-4s %10s %10s %10s %8s %12s\n", "N_p", "N_r", "median ms", "p99 ms", "max ms", "misses", "P(x>20 m)");
  for (int np : {1, 2})
    for (int nr : {1, 2, 4}) {
      PodOptions o = default_options();
      o.map_path = map;
      o.camera = camera;
      o.can = "none";
      o.rate_hz = rate;
      o.mlock = false;
      o.pose_records = std::uint32_t(log.frame_count());  // every frame of the pass, for P(x > 20 m)
      o.pipeline.pool.threads = np;
      o.pipeline.pool.max_rounds = nr;
      o.pipeline.pool.pin_cpus = true;
      PodRuntime pod;
      if (auto st = pod.init(o); !st) {
        std::fprintf(stderr, "dub4 bench: %s\n", st.message);
        return 1;
      }
      const PodReport r = pod.run();
      const double p20 = p_fail_20m(pod.poses(), log);
      if (json)
        std::printf("{\"np\": %d, \"nr\": %d, \"latency_ms_median\": %.3f, \"latency_ms_p99\": %.3f, \"latency_ms_max\": %.3f, "
                    "\"deadline_misses\": %d, \"rounds_skipped\": %d, \"frames\": %d, \"localised\": %d, \"p_fail_20m\": %.6f}\n",
                    np, nr, r.latency_ms_median, r.latency_ms_p99, r.latency_ms_max, r.deadline_misses, r.rounds_skipped,
                    r.frames, r.localised, p20);
      else
        std::printf("%-4d %-4d %10.2f %10.2f %10.2f %8d %12.4f\n", np, nr, r.latency_ms_median, r.latency_ms_p99,
                    r.latency_ms_max, r.deadline_misses, p20);
    }
  return 0;
}

}  // namespace dub4::pod
