// The pod's map loader at scale (issue #4 figures): writes synthetic bundles of 10 experiences with
// 500 landmarks per node and loop closures every 10 m, then, in a fresh child process per size, times
// open() plus the first prefetch (radius 20 m) with the file dropped from the page cache (cold) and
// again warm, and reads resident memory after open, after the first query and after driving 1 km
// (prefetch at every node); and what the truncation guard costs (a guarded read of the mapping, the
// fstat of prefetch's size check). Usage: bench_bundle [DIR] [NODES...]   (default /tmp, 10000 100000)
#include <fcntl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "mapstore/bundle_writer.h"
#include "mapstore/map_bundle.h"
#include "../tests/graph/synthetic_graph.h"

namespace {

using Clock = std::chrono::steady_clock;
constexpr int kLandmarks = 500, kExperiences = 10;

long rss_kib() {
  std::FILE* f = std::fopen("/proc/self/status", "r");
  char line[256];
  long kib = -1;
  while (f && std::fgets(line, sizeof line, f))
    if (std::strncmp(line, "VmRSS:", 6) == 0) kib = std::atol(line + 6);
  if (f) std::fclose(f);
  return kib;
}

void drop_from_page_cache(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd >= 0) {
    ::posix_fadvise(fd, 0, 0, POSIX_FADV_DONTNEED);
    ::close(fd);
  }
}

bool write_bundle(const std::string& path, int nodes) {
  const auto g = dub4::test::make_synthetic_graph(kExperiences, nodes / kExperiences, 10);
  dub4::mapstore::BundleWriter w;
  if (auto r = w.open(path, 1, 0xfeed, kExperiences, std::uint32_t(g.T_world_node.size())); !r) {
    std::fprintf(stderr, "%s\n", r.message.c_str());
    return false;
  }
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<float> depth(3, 50), side(-20, 20), up(-4, 2);
  std::vector<dub4::MapLandmark> lms(kLandmarks);
  for (std::uint32_t n = 0; n < g.T_world_node.size(); ++n) {
    for (auto& l : lms) {
      l.X = Eigen::Vector4f(depth(rng), side(rng), up(rng), 1);
      for (auto& b : l.descriptor.brief.bits) b = rng();
    }
    if (auto r = w.add_node(n / g.nodes_per_experience, n % g.nodes_per_experience, lms.data(), lms.size()); !r) {
      std::fprintf(stderr, "%s\n", r.message.c_str());
      return false;
    }
  }
  if (auto r = w.finish(g.offsets, g.edges, {}); !r) {
    std::fprintf(stderr, "%s\n", r.message.c_str());
    return false;
  }
  return true;
}

// Runs in a freshly exec'd child: one process per map size, so resident memory is this map's alone.
int measure(const std::string& path, int nodes) {
  const long rss_start = rss_kib();
  dub4::mapstore::MapBundle b({1024, 600, 4096});
  const long rss_init = rss_kib();
  double cold_ms = 0, warm_ms = 0;
  std::size_t region_nodes = 0;
  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 0) drop_from_page_cache(path);
    b.close();
    dub4::BoundedVector<dub4::NodePose> region(4096);
    const auto t0 = Clock::now();
    auto s = b.open(path.c_str(), 0xfeed);
    if (s) s = b.prefetch(std::uint32_t(nodes / 20), Eigen::Isometry3d::Identity(), 20.0, &region);
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    if (!s) {
      std::fprintf(stderr, "%s\n", s.message);
      return 1;
    }
    (pass == 0 ? cold_ms : warm_ms) = ms;
    region_nodes = region.size();
  }
  const long rss_first = rss_kib();
  const auto t_drive = Clock::now();
  for (std::uint32_t n = 0; n < 1000; ++n) b.prefetch(n, Eigen::Isometry3d::Identity(), 20.0);
  const double drive_us = std::chrono::duration<double, std::micro>(Clock::now() - t_drive).count() / 1000;
  const long rss_drive = rss_kib();
  // What surviving a file truncated under the mapping costs (issue 14): a guarded() call around a
  // read of the mapping (sigsetjmp without the signal mask), and prefetch's size check (one fstat).
  constexpr int kCalls = 1000000, kStats = 100000;
  const dub4::GraphView g = b.graph();
  std::uint64_t sum = 0;
  auto t0 = Clock::now();
  for (int i = 0; i < kCalls; ++i) b.guarded([&] { sum += g.offsets[std::uint32_t(i) % g.node_count]; });
  const double guarded_ns = std::chrono::duration<double, std::nano>(Clock::now() - t0).count() / kCalls;
  t0 = Clock::now();
  for (int i = 0; i < kCalls; ++i) sum += static_cast<const volatile std::uint32_t*>(g.offsets)[std::uint32_t(i) % g.node_count];
  const double bare_ns = std::chrono::duration<double, std::nano>(Clock::now() - t0).count() / kCalls;
  const int fd = ::open(path.c_str(), O_RDONLY);
  struct stat st {};
  t0 = Clock::now();
  for (int i = 0; i < kStats; ++i) sum += ::fstat(fd, &st) == 0 ? std::uint64_t(st.st_size & 1) : 0;
  const double fstat_ns = std::chrono::duration<double, std::nano>(Clock::now() - t0).count() / kStats;
  ::close(fd);
  std::printf("{\"nodes\": %d, \"bundle_bytes\": %llu, \"bytes_per_node\": %.0f, \"landmarks_per_node\": %d, "
              "\"open_first_query_cold_ms\": %.1f, \"open_first_query_warm_ms\": %.1f, \"region_nodes\": %zu, "
              "\"cache_nodes\": 1024, \"cache_reserved_kib\": %llu, \"rss_kib\": {\"start\": %ld, \"after_init\": %ld, "
              "\"after_first_query\": %ld, \"after_1km_drive\": %ld}, \"prefetch_along_drive_us\": %.1f, "
              "\"guarded_read_ns\": %.1f, \"bare_read_ns\": %.1f, \"fstat_ns\": %.0f, \"checksum\": %llu}\n",
              nodes, (unsigned long long)b.header().file_bytes, double(b.header().file_bytes) / nodes, kLandmarks, cold_ms,
              warm_ms, region_nodes, (unsigned long long)(b.cache_bytes() / 1024), rss_start, rss_init, rss_first, rss_drive,
              drive_us, guarded_ns, bare_ns, fstat_ns, (unsigned long long)(sum & 1));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 4 && std::strcmp(argv[1], "--measure") == 0) return measure(argv[2], std::atoi(argv[3]));
  const std::string dir = argc > 1 ? argv[1] : "/tmp";
  std::vector<int> sizes;
  for (int i = 2; i < argc; ++i) sizes.push_back(std::atoi(argv[i]));
  if (sizes.empty()) sizes = {10000, 100000};
  for (int nodes : sizes) {
    const std::string path = dir + "/bench_bundle_" + std::to_string(nodes) + ".dub4map";
    const auto t0 = Clock::now();
    if (!write_bundle(path, nodes)) return 1;
    std::fprintf(stderr, "wrote %s in %.1f s\n", path.c_str(), std::chrono::duration<double>(Clock::now() - t0).count());
    std::fflush(nullptr);
    const pid_t pid = ::fork();
    if (pid == 0) {  // a fresh image: resident memory starts from nothing this process wrote
      const std::string n = std::to_string(nodes);
      ::execl("/proc/self/exe", argv[0], "--measure", path.c_str(), n.c_str(), static_cast<char*>(nullptr));
      std::_Exit(127);
    }
    int st = 0;
    ::waitpid(pid, &st, 0);
    std::remove(path.c_str());
    if (!WIFEXITED(st) || WEXITSTATUS(st) != 0) return 1;
  }
  return 0;
}
