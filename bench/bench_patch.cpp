// ACF channels and patch detection (core/patch), issue 12's figures, one core:
//  1. AcfExtractor::compute on the left frames of a stereo log (640x480): median and p99 ms per frame.
//     Also the share of gradient-magnitude bytes (channel 3) at the clamp, for the default
//     magnitude_gain and for 0.25 (how much of the channel the quantisation keeps).
//  2. Detection per candidate node: 200 detectors (100 of 16x16 cells, 100 of 8x32; weights random,
//     the speed does not depend on them), each searched by detect_patch around its own cell in a window
//     of +-6 cells (13x13 positions) and of +-10 cells (21x21), exclusion 3 (the aliasing second best):
//     median and p99 ms per node (all 200 detectors) over the frames' ACF images.
// Times are this thread's CPU time (under other processes' load it counts only the time we ran).
// Usage: bench_patch [--log DIR] [--frames N] [--repeat R]
//   --log DIR   a stereo log (hal/log/stereo_log.h). Default: /work/logs/overcast-1000m-s0.
//   --frames N  frames, evenly spaced over the log (default 100).
//   --repeat R  times each frame R times and keeps each frame's best run (default 1; best-of runs are
//               the time without other processes' interference, for A/B comparisons).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <random>
#include <string>
#include <vector>

#include "core/patch/acf.h"
#include "core/patch/patch_detector.h"
#include "hal/log/stereo_log.h"
#include "tools/common/png_io.h"

namespace {

using namespace dub4;

double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) * 1e-6;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double pos = p * double(v.size() - 1);
  const std::size_t i = std::size_t(pos);
  const double f = pos - double(i);
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

struct Frame {
  int width = 0, height = 0, channels = 0;
  std::vector<std::uint8_t> pixels;
  ConstImageU8 view() const { return {pixels.data(), width, height, channels, std::ptrdiff_t(width) * channels}; }
};

bool load_frames(const std::string& dir, int frames, std::vector<Frame>& out) {
  static const host::PngDecoder png;
  hal::StereoLogReader log;
  const hal::Status st = hal::StereoLogReader::open(dir, log, &png);
  if (!st) {
    std::fprintf(stderr, "bench_patch: %s\n", st.message);
    return false;
  }
  const int w = log.calib().width, h = log.calib().height, ch = log.channels();
  std::vector<std::uint8_t> right(std::size_t(w) * h * ch);
  const int n = std::min(frames, log.frame_count());
  for (int k = 0; k < n; ++k) {
    const int i = int(std::int64_t(k) * log.frame_count() / n);
    Frame f{w, h, ch, std::vector<std::uint8_t>(std::size_t(w) * h * ch)};
    const hal::Status r = log.read_frame(i, {f.pixels.data(), w, h, ch, std::ptrdiff_t(w) * ch},
                                         {right.data(), w, h, ch, std::ptrdiff_t(w) * ch});
    if (!r) {
      std::fprintf(stderr, "bench_patch: %s\n", r.message);
      return false;
    }
    out.push_back(std::move(f));
  }
  return true;
}

struct Placed {
  PatchDetector d;
  int cx, cy;  // the predicted top-left cell
};

}  // namespace

int main(int argc, char** argv) {
  std::string dir = "/work/logs/overcast-1000m-s0";
  int frames = 100, repeat = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--log" && i + 1 < argc) {
      dir = argv[++i];
    } else if (a == "--frames" && i + 1 < argc) {
      frames = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--repeat" && i + 1 < argc) {
      repeat = std::max(1, std::atoi(argv[++i]));
    } else {
      std::fprintf(stderr, "usage: bench_patch [--log DIR] [--frames N] [--repeat R]\n");
      return 2;
    }
  }
  std::vector<Frame> images;
  if (!load_frames(dir, frames, images) || images.empty()) return 1;
  const int W = images[0].width, H = images[0].height;
  std::printf("log %s: %zu frames %dx%d, %d channel(s)\n", dir.c_str(), images.size(), W, H, images[0].channels);

  // 1. ACF.
  AcfExtractor acf(W, H);
  const std::size_t bytes = AcfExtractor::output_bytes(W, H);
  std::vector<std::vector<std::uint8_t>> channels(images.size(), std::vector<std::uint8_t>(bytes));
  std::vector<double> acf_ms;
  for (std::size_t f = 0; f < images.size(); ++f) {
    double best = 1e30;
    for (int r = 0; r < repeat; ++r) {
      const double t0 = thread_cpu_ms();
      const AcfView v = acf.compute(images[f].view(), true, channels[f].data());
      best = std::min(best, thread_cpu_ms() - t0);
      if (v.empty()) {
        std::fprintf(stderr, "bench_patch: ACF failed\n");
        return 1;
      }
    }
    acf_ms.push_back(best);
  }
  std::printf("ACF %dx%d -> %dx%d cells: median %.3f ms, p99 %.3f ms per frame (buffers %.2f MB)\n", W, H,
              acf.cells_w(), acf.cells_h(), percentile(acf_ms, 0.5), percentile(acf_ms, 0.99),
              double(AcfExtractor::buffer_bytes(W, H)) / 1e6);
  for (float gain : {1.0f, 0.25f}) {
    AcfConfig cfg;
    cfg.magnitude_gain = gain;
    AcfExtractor a(W, H, cfg);
    std::vector<std::uint8_t> out(bytes);
    long clamped = 0, zero = 0, total = 0;
    double sum = 0;
    for (std::size_t f = 0; f < images.size(); f += std::max<std::size_t>(1, images.size() / 10)) {
      a.compute(images[f].view(), true, out.data());
      for (std::size_t i = 3; i < bytes; i += kAcfChannels) {
        clamped += out[i] == 255;
        zero += out[i] == 0;
        sum += out[i];
        ++total;
      }
    }
    std::printf("  magnitude_gain %.2f: channel 3 at 255 in %.1f%% of cells, at 0 in %.1f%%, mean %.1f\n", gain,
                100.0 * double(clamped) / double(total), 100.0 * double(zero) / double(total), sum / double(total));
  }

  // 2. Detection: 200 detectors spread over the image, each searched around its own cell.
  std::mt19937 rng(12);
  std::vector<Placed> bank;
  for (int k = 0; k < 200; ++k) {
    Placed p;
    const bool square = k % 2 == 0;
    p.d.cells_w = square ? 16 : 8;
    p.d.cells_h = square ? 16 : 32;
    p.d.scale = 1e-4f;
    p.d.bias = -1.0f;
    for (int i = 0; i < p.d.weight_count(); ++i) p.d.w[std::size_t(i)] = std::int8_t(int(rng() % 255) - 127);
    p.cx = int(rng() % std::uint32_t(acf.cells_w() - p.d.cells_w + 1));
    p.cy = int(rng() % std::uint32_t(acf.cells_h() - p.d.cells_h + 1));
    bank.push_back(p);
  }
  for (int radius : {6, 10}) {
    std::vector<double> node_ms;
    double checksum = 0;
    long positions = 0;
    for (std::size_t f = 0; f < images.size(); ++f) {
      const AcfView v{channels[f].data(), acf.cells_w(), acf.cells_h()};
      double best = 1e30;
      for (int r = 0; r < repeat; ++r) {
        const double t0 = thread_cpu_ms();
        double s = 0;
        for (const Placed& p : bank) {
          const PatchHit hit = detect_patch(v, p.d, p.cx - radius, p.cy - radius, p.cx + radius, p.cy + radius, 3);
          s += hit.score + hit.u * 1e-3;
        }
        best = std::min(best, thread_cpu_ms() - t0);
        checksum = s;
      }
      node_ms.push_back(best);
      if (f == 0)
        for (const Placed& p : bank) {
          const int x0 = std::max(0, p.cx - radius), x1 = std::min(acf.cells_w() - p.d.cells_w, p.cx + radius);
          const int y0 = std::max(0, p.cy - radius), y1 = std::min(acf.cells_h() - p.d.cells_h, p.cy + radius);
          positions += long(x1 - x0 + 1) * (y1 - y0 + 1);
        }
    }
    std::printf("detect 200 detectors (100 16x16 + 100 8x32), +-%d cells (%dx%d, %ld positions after clipping): "
                "median %.3f ms, p99 %.3f ms per node (%.2f us per detector position; checksum %.3f)\n",
                radius, 2 * radius + 1, 2 * radius + 1, positions, percentile(node_ms, 0.5), percentile(node_ms, 0.99),
                1e3 * percentile(node_ms, 0.5) / double(positions), checksum);
  }
  return 0;
}
