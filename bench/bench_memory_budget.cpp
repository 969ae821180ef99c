// The pod's init-time memory budget (firmware/config/memory_budget.cpp, pod_memory_budget) for a
// pod.yml, term by term, at given camera sizes: what PodRuntime::init reserves before the first
// frame (tests/config/test_memory_budget.cpp checks each term against the real allocations). Built
// for aarch64 too (scripts/cross-aarch64.sh with DUB4_CROSS_BENCH=1), where it runs under QEMU:
// docs/BENCHMARKS.md "Issue 16: aarch64 (helper E)".
//   bench_memory_budget [POD.YML] [WxH ...]     default: firmware/config/pod.yml at 640x480 (the
//                                               synthetic town) and 1241x376 (the KITTI excerpt)
#include <cstdio>
#include <string>
#include <vector>

#include "firmware/config/pod_config.h"

int main(int argc, char** argv) {
  std::string path = DUB4_SOURCE_DIR "/firmware/config/pod.yml";
  std::vector<std::pair<int, int>> sizes;
  for (int i = 1; i < argc; ++i) {
    int w = 0, h = 0;
    char tail = 0;
    if (std::sscanf(argv[i], "%dx%d%c", &w, &h, &tail) == 2 && w > 0 && h > 0) {
      sizes.emplace_back(w, h);
    } else if (i == 1) {
      path = argv[i];
    } else {
      std::fprintf(stderr, "bench_memory_budget: '%s' is not WxH (e.g. 640x480)\n", argv[i]);
      return 2;
    }
  }
  if (sizes.empty()) sizes = {{640, 480}, {1241, 376}};
  dub4::config::PodConfig cfg;
  std::string error;
  if (!dub4::config::load_pod_config(path, cfg, error)) {
    std::fprintf(stderr, "bench_memory_budget: %s: %s\n", path.c_str(), error.c_str());
    return 1;
  }
  std::printf("config %s, pointer size %zu bytes\n", path.c_str(), sizeof(void*));
  std::printf("%-11s %12s %12s %12s %12s %12s %12s %12s %12s %14s\n", "image", "map_cache", "map_search", "localiser",
              "vo", "cues", "patches", "journal", "records", "total");
  const auto row = [](const char* name, const dub4::config::PodMemoryBudget& b) {
    std::printf("%-11s %12llu %12llu %12llu %12llu %12llu %12llu %12llu %12llu %14llu\n", name,
                (unsigned long long)b.map_cache, (unsigned long long)b.map_search, (unsigned long long)b.localiser,
                (unsigned long long)b.vo, (unsigned long long)b.cues, (unsigned long long)b.patches,
                (unsigned long long)b.journal, (unsigned long long)b.records, (unsigned long long)b.total());
  };
  row("(no image)", dub4::config::pod_memory_budget(cfg));
  for (const auto& [w, h] : sizes) {
    char name[32];
    std::snprintf(name, sizeof name, "%dx%d", w, h);
    const dub4::config::PodMemoryBudget b = dub4::config::pod_memory_budget(cfg, w, h);
    row(name, b);
    std::printf("%-11s total %.2f MiB\n", "", double(b.total()) / (1024.0 * 1024.0));
  }
  return 0;
}
