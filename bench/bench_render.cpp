// Rendering speed of the synthetic town: stereo frames per second at the rig's 640x480, on this
// machine's cores (left and right render in parallel). Prints one line per condition and JSON.
//   bench_render [FRAMES] [--grid] [CONDITION...]
// Default: the loop, the first FRAMES frames of a 400 m traverse. --grid: the network town, FRAMES
// frames spread evenly over a random 500 m route (seed 0) with its traffic, as dub4-sim render draws it.
#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "tools/sim/drive_path.h"
#include "tools/sim/renderer.h"
#include "tools/sim/traffic.h"
#include "tools/sim/traverse.h"

int main(int argc, char** argv) {
  using namespace dub4::sim;
  const int frames = argc > 1 ? std::atoi(argv[1]) : 160;
  std::vector<std::string> names;
  bool grid = false;
  for (int i = 2; i < argc; ++i) {
    if (std::string(argv[i]) == "--grid") grid = true;
    else names.push_back(argv[i]);
  }
  if (names.empty()) names = {"overcast", "sunny-morning", "night", "rain"};
  WorldParams wp;
  if (grid) wp.layout = Layout::Grid;
  const World world = build_world(wp);
  TraverseParams tp;
  tp.length_m = grid ? 500 : 400;
  DrivePath drive;
  if (grid && !plan_drive(*world.network, RouteSpec{}, tp.length_m, drive)) return 2;
  const Traverse trav = grid ? plan_traverse(world, *drive.path, tp) : plan_traverse(world, tp);
  const std::size_t stride = grid ? std::max<std::size_t>(1, trav.frames.size() / std::size_t(frames)) : 1;
  std::unique_ptr<Traffic> traffic;
  if (grid) {
    std::vector<Eigen::Isometry3d> ego;
    for (const auto& f : trav.frames) ego.push_back(f.T_world_vehicle);
    traffic = std::make_unique<Traffic>(world, TrafficParams{}, ego);
  }
  MovingScene moving;
  const auto calib = default_rig_calib();
  std::vector<std::uint8_t> l(std::size_t(calib.width) * calib.height * 3), r(l.size());
  std::printf("{\"town\": \"%s\", \"frames\": %d, \"width\": %d, \"height\": %d, \"results\": [\n", grid ? "grid" : "loop",
              frames, calib.width, calib.height);
  for (std::size_t k = 0; k < names.size(); ++k) {
    const Condition* c = find_condition(names[k]);
    if (!c) {
      std::fprintf(stderr, "unknown condition %s\n", names[k].c_str());
      return 2;
    }
    StereoRenderer renderer(world, *c, calib, 0);
    const auto cpu_seconds = [] {
      rusage u{};
      getrusage(RUSAGE_SELF, &u);
      return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
    };
    const double c0 = cpu_seconds();
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < frames; ++i) {
      const std::size_t f = (std::size_t(i) * stride) % trav.frames.size();
      const auto& T = trav.frames[f].T_world_vehicle;
      if (traffic) traffic->scene(int(f), renderer.camera(0, T).centre_w().cast<double>(), moving);
      renderer.render(i, T, dub4::make_view(l.data(), calib.width, calib.height, 3),
                      dub4::make_view(r.data(), calib.width, calib.height, 3), nullptr, traffic ? &moving : nullptr);
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double cpu = cpu_seconds() - c0;
    // cpu_fps_2_cores: frames per second if the process had both cores to itself (CPU time / 2), the
    // figure to read when other jobs share the machine.
    std::printf("  {\"condition\": \"%s\", \"stereo_fps\": %.1f, \"ms_per_frame\": %.1f, \"cpu_ms_per_frame\": %.1f, "
                "\"cpu_fps_2_cores\": %.1f}%s\n",
                names[k].c_str(), frames / s, 1000 * s / frames, 1000 * cpu / frames, 2 * frames / cpu,
                k + 1 < names.size() ? "," : "");
  }
  std::printf("]}\n");
  return 0;
}
