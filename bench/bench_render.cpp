// Rendering speed of the synthetic town: stereo frames per second at the rig's 640x480, on this
// machine's cores (left and right render in parallel). Prints one line per condition and JSON.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "tools/sim/renderer.h"
#include "tools/sim/traverse.h"

int main(int argc, char** argv) {
  using namespace dub4::sim;
  const int frames = argc > 1 ? std::atoi(argv[1]) : 160;
  std::vector<std::string> names;
  for (int i = 2; i < argc; ++i) names.push_back(argv[i]);
  if (names.empty()) names = {"overcast", "sunny-morning", "night", "rain"};
  WorldParams wp;
  const World world = build_world(wp);
  TraverseParams tp;
  tp.length_m = 400;
  const Traverse trav = plan_traverse(world, tp);
  const auto calib = default_rig_calib();
  std::vector<std::uint8_t> l(std::size_t(calib.width) * calib.height * 3), r(l.size());
  std::printf("{\"frames\": %d, \"width\": %d, \"height\": %d, \"results\": [\n", frames, calib.width, calib.height);
  for (std::size_t k = 0; k < names.size(); ++k) {
    const Condition* c = find_condition(names[k]);
    if (!c) {
      std::fprintf(stderr, "unknown condition %s\n", names[k].c_str());
      return 2;
    }
    StereoRenderer renderer(world, *c, calib, 0);
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < frames; ++i)
      renderer.render(i, trav.frames[std::size_t(i) % trav.frames.size()].T_world_vehicle,
                      dub4::make_view(l.data(), calib.width, calib.height, 3),
                      dub4::make_view(r.data(), calib.width, calib.height, 3));
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("  {\"condition\": \"%s\", \"stereo_fps\": %.1f, \"ms_per_frame\": %.1f}%s\n", names[k].c_str(),
                frames / s, 1000 * s / frames, k + 1 < names.size() ? "," : "");
  }
  std::printf("]}\n");
  return 0;
}
