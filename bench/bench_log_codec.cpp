// Compressed stereo logs (issue #10, docs/BENCHMARKS.md "Issue #10: compressed logs"): renders a log
// per condition with render_log (as `dub4-sim render` does; reused when already rendered with the
// same parameters), then prints per condition
//   - bytes stored per km: the log's bytes per stereo frame times the frames a 1 km traverse has,
//     plus times/groundtruth/calib/meta per km; and the PPM log of the same frames for comparison;
//   - bits per sample of the frame files;
//   - decoding per stereo frame (both images) on one core: the codec alone on bytes in memory, and
//     read_frame (open, read, check, decode) from the file system; min and median over the frames;
//   - the sensor-noise floor: the entropy (bits per sample) of the simulator's shot and read noise
//     at each pixel's value (gain 1), which no lossless coder can go below.
// Usage: bench_log_codec [--length M] [--dir DIR] [--reps N] [condition ...]
#include <sys/stat.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "core/image/lossless_codec.h"
#include "hal/log/stereo_log.h"
#include "tools/sim/render_log.h"
#include "tools/sim/traverse.h"
#include "tools/sim/world.h"

namespace fs = std::filesystem;
using namespace dub4;

namespace {

double thread_cpu_ms() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}
double wall_ms() {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}
std::string load_average() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return a + " " + b + " " + c;
}
std::vector<std::uint8_t> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<std::uint8_t>(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// Entropy in bits of round(mu + sigma g), g standard normal, averaged over the offset of mu.
double quantised_gaussian_bits(double sigma) {
  double total = 0;
  const int offsets = 8;
  for (int o = 0; o < offsets; ++o) {
    const double mu = double(o) / offsets;
    double h = 0;
    for (int k = -80; k <= 80; ++k) {
      const double p = 0.5 * (std::erfc(-(k + 0.5 - mu) / (sigma * std::sqrt(2.0))) -
                              std::erfc(-(k - 0.5 - mu) / (sigma * std::sqrt(2.0))));
      if (p > 1e-300) h -= p * std::log2(p);
    }
    total += h;
  }
  return total / offsets;
}

}  // namespace

int main(int argc, char** argv) {
  double length = 150;
  std::string root = (fs::temp_directory_path() / "dub4-bench-logs").string();
  int reps = 3;
  std::vector<std::string> conditions;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--length") && i + 1 < argc) length = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--dir") && i + 1 < argc) root = argv[++i];
    else if (!std::strcmp(argv[i], "--reps") && i + 1 < argc) reps = std::max(1, std::atoi(argv[++i]));
    else if (argv[i][0] == '-') {
      std::fprintf(stderr, "usage: bench_log_codec [--length M (150)] [--dir DIR] [--reps N (3)] [condition ...]\n");
      return 2;
    } else conditions.push_back(argv[i]);
  }
  if (conditions.empty()) conditions = {"overcast", "night", "fog", "rain", "sunny-morning"};

  // Frames in 1 km of the default traverse (seed 0): what a 1 km log holds.
  sim::WorldParams wp;
  const sim::World world = sim::build_world(wp);
  sim::TraverseParams tp;
  tp.length_m = 1000;
  const int frames_per_km = int(sim::plan_traverse(world, tp).frames.size());

  // Noise entropy per 8-bit value at gain 1 (tools/sim/camera_response.cpp: full well 15000 e-,
  // read noise 8 e-), for the floor.
  std::vector<double> floor_bits(256);
  for (int v = 0; v < 256; ++v)
    floor_bits[std::size_t(v)] =
        quantised_gaussian_bits(255.0 * std::sqrt(v / 255.0 / 15000.0 + std::pow(8.0 / 15000.0, 2)));

  std::printf("bench_log_codec: %.0f m per condition, %d frames per km, load %s\n", length, frames_per_km,
              load_average().c_str());
  std::printf("%-15s %6s %9s %9s %8s %7s %7s %9s %9s %9s %9s\n", "condition", "frames", "GB/km", "PPM GB/km", "ratio",
              "bits", "floor", "dec min", "dec med", "read min", "read med");
  std::string json = "{\"frames_per_km\": " + std::to_string(frames_per_km) + ", \"conditions\": [";
  double worst_gb = 0, worst_decode_med = 0;
  for (std::size_t c = 0; c < conditions.size(); ++c) {
    const std::string& cond = conditions[c];
    sim::RenderRequest req;
    req.condition = cond;
    req.length_m = length;
    req.out_dir = root + "/" + cond;
    sim::RenderResult rr;
    const auto t0 = wall_ms();
    if (auto st = sim::render_log(req, rr); !st) {
      std::fprintf(stderr, "%s: %s\n", cond.c_str(), st.message);
      return 1;
    }
    std::fprintf(stderr, "%s: %d frames %s in %.0f s\n", cond.c_str(), rr.frames, rr.cached ? "(cached)" : "rendered",
                 (wall_ms() - t0) / 1e3);
    hal::StereoLogReader reader;
    if (auto st = hal::StereoLogReader::open(req.out_dir, reader); !st) {
      std::fprintf(stderr, "%s\n", st.message);
      return 1;
    }
    const StereoCalib& cal = reader.calib();
    const int ch = reader.channels(), n = reader.frame_count();
    std::uintmax_t image_bytes = 0, other_bytes = 0;
    for (const auto& e : fs::recursive_directory_iterator(req.out_dir)) {
      if (!e.is_regular_file()) continue;
      (e.path().extension() == ".d4i" ? image_bytes : other_bytes) += e.file_size();
    }
    const double per_frame = double(image_bytes) / n;
    const double per_km = per_frame * frames_per_km + double(other_bytes) / n * frames_per_km;
    const std::size_t raw_image = std::size_t(cal.width) * cal.height * ch;
    const double ppm_per_km = (2.0 * (double(raw_image) + 15) + double(other_bytes) / n) * frames_per_km;
    const double bits = 8.0 * double(image_bytes) / (2.0 * n * double(raw_image));

    // Decoding: the codec alone (files loaded first), then read_frame from the file system.
    std::vector<std::uint8_t> left(raw_image), right(raw_image);
    const ImageU8 lv = make_view(left.data(), cal.width, cal.height, ch), rv = make_view(right.data(), cal.width, cal.height, ch);
    lossless::Decoder decoder(cal.width, ch);
    std::vector<double> decode_ms, read_ms;
    double floor_sum = 0;
    std::size_t floor_count = 0;
    char name[32];
    for (int i = 0; i < n; ++i) {
      std::snprintf(name, sizeof name, "%06d.d4i", i);
      const auto l = read_bytes(req.out_dir + "/left/" + name), r = read_bytes(req.out_dir + "/right/" + name);
      double best = 1e30;
      for (int k = 0; k < reps; ++k) {
        const double a = thread_cpu_ms();
        const bool ok = decoder.decode(l.data(), l.size(), lv) == lossless::Error::kNone &&
                        decoder.decode(r.data(), r.size(), rv) == lossless::Error::kNone;
        best = std::min(best, thread_cpu_ms() - a);
        if (!ok) {
          std::fprintf(stderr, "%s: frame %d does not decode\n", cond.c_str(), i);
          return 1;
        }
      }
      decode_ms.push_back(best);
      if (i % 16 == 0)
        for (std::size_t k = 0; k < raw_image; k += 7, ++floor_count) floor_sum += floor_bits[left[k]];
    }
    for (int i = 0; i < n; ++i) {
      const double a = wall_ms();
      if (auto st = reader.read_frame(i, lv, rv); !st) {
        std::fprintf(stderr, "%s\n", st.message);
        return 1;
      }
      read_ms.push_back(wall_ms() - a);
    }
    const double dmin = *std::min_element(decode_ms.begin(), decode_ms.end()), dmed = median(decode_ms);
    const double rmin = *std::min_element(read_ms.begin(), read_ms.end()), rmed = median(read_ms);
    const double floor = floor_sum / double(std::max<std::size_t>(1, floor_count));
    std::printf("%-15s %6d %9.3f %9.3f %8.2f %7.3f %7.3f %9.3f %9.3f %9.3f %9.3f\n", cond.c_str(), n, per_km / 1e9,
                ppm_per_km / 1e9, ppm_per_km / per_km, bits, floor, dmin, dmed, rmin, rmed);
    worst_gb = std::max(worst_gb, per_km / 1e9);
    worst_decode_med = std::max(worst_decode_med, dmed);
    char item[512];
    std::snprintf(item, sizeof item,
                  "%s{\"condition\": \"%s\", \"frames\": %d, \"bytes_per_km\": %.0f, \"ppm_bytes_per_km\": %.0f, "
                  "\"bits_per_sample\": %.3f, \"noise_floor_bits\": %.3f, \"decode_ms_min\": %.3f, "
                  "\"decode_ms_median\": %.3f, \"read_frame_ms_min\": %.3f, \"read_frame_ms_median\": %.3f}",
                  c ? ", " : "", cond.c_str(), n, per_km, ppm_per_km, bits, floor, dmin, dmed, rmin, rmed);
    json += item;
  }
  json += "]}";
  std::printf("(GB = 1e9 bytes; ms per stereo frame, both images, one core: dec = codec on bytes in memory, thread\n"
              " CPU time, best of %d; read = read_frame from files, wall; floor = sensor-noise entropy at gain 1)\n",
              reps);
  std::printf("targets: <= 1.2 GB/km: %s (worst %.3f); decode <= 3 ms per stereo frame: %s (worst median %.3f)\n",
              worst_gb <= 1.2 ? "met" : "NOT met", worst_gb, worst_decode_med <= 3.0 ? "met" : "NOT met",
              worst_decode_med);
  std::printf("load after: %s\n%s\n", load_average().c_str(), json.c_str());
  return 0;
}
