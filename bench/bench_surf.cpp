// SURF-style blobs (core/features/surf.h), issue 11's figures:
//  1. Speed: SurfExtractor::extract (detection + description) on the left frames of stereo logs
//     (640x480, converted to gray), one core: median and p99 ms over the frames, median keypoints.
//  2. Peer (bench_surf_sift only): OpenCV SIFT (features2d, cv::SIFT::create() defaults, one thread)
//     detect + compute on the same frames of the first log.
//  3. Repeatability on Graffiti graf1 -> graf3 with H1to3p (Debian opencv-doc), Mikolajczyk's
//     protocol (see repeatability() below), ours and (peer build) SIFT's, best 1000 keypoints each.
// Usage: bench_surf [--log DIR]... [--frames N] [--repeat R] [--graf DIR | --no-graf]
//   --log DIR   a stereo log (hal/log/stereo_log.h); repeatable. Default: /work/logs/overcast-1000m-s0.
//   --frames N  frames per log, evenly spaced over it (default 200).
//   --repeat R  also times each frame R times and reports the median over frames of each frame's
//               best run (the time without other processes' interference, for A/B comparisons).
//   --graf DIR  holds graf1.png, graf3.png, H1to3p.xml (default /usr/share/doc/opencv-doc/examples/data).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <string>
#include <tuple>
#include <vector>

#include <opencv2/core.hpp>
#ifdef DUB4_BENCH_SURF_SIFT
#include <opencv2/features2d.hpp>
#endif

#include "core/features/surf.h"
#include "core/image/grayscale.h"
#include "hal/log/stereo_log.h"
#include "tools/common/png_io.h"

namespace {

using Clock = std::chrono::steady_clock;
using namespace dub4;

struct Gray {
  int width = 0, height = 0;
  std::vector<std::uint8_t> pixels;
  ConstImageU8 view() const { return {pixels.data(), width, height, 1, width}; }
};

// CPU time of this thread: under other processes' load it counts only the time we ran.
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

bool load_log_frames(const std::string& dir, int frames, std::vector<Gray>& out) {
  static const host::PngDecoder png;
  hal::StereoLogReader log;
  const hal::Status st = hal::StereoLogReader::open(dir, log, &png);
  if (!st) {
    std::fprintf(stderr, "bench_surf: %s\n", st.message);
    return false;
  }
  const int w = log.calib().width, h = log.calib().height, ch = log.channels();
  std::vector<std::uint8_t> left(std::size_t(w) * h * ch), right(left.size());
  const int n = std::min(frames, log.frame_count());
  for (int k = 0; k < n; ++k) {
    const int i = int(std::int64_t(k) * log.frame_count() / n);
    const hal::Status r = log.read_frame(i, {left.data(), w, h, ch, std::ptrdiff_t(w) * ch},
                                         {right.data(), w, h, ch, std::ptrdiff_t(w) * ch});
    if (!r) {
      std::fprintf(stderr, "bench_surf: %s\n", r.message);
      return false;
    }
    Gray g{w, h, std::vector<std::uint8_t>(std::size_t(w) * h)};
    to_gray({left.data(), w, h, ch, std::ptrdiff_t(w) * ch}, {g.pixels.data(), w, h, 1, w});
    out.push_back(std::move(g));
  }
  return true;
}

bool load_png_gray(const std::string& path, Gray& out) {
  const host::PngDecoder png;
  int w = 0, h = 0, ch = 0;
  hal::Status st = png.probe(path, w, h, ch);
  if (!st) {
    std::fprintf(stderr, "bench_surf: %s\n", st.message);
    return false;
  }
  std::vector<std::uint8_t> raw(std::size_t(w) * h * ch);
  st = png.decode(path, {raw.data(), w, h, ch, std::ptrdiff_t(w) * ch});
  if (!st) {
    std::fprintf(stderr, "bench_surf: %s\n", st.message);
    return false;
  }
  out = {w, h, std::vector<std::uint8_t>(std::size_t(w) * h)};
  return to_gray({raw.data(), w, h, ch, std::ptrdiff_t(w) * ch}, {out.pixels.data(), w, h, 1, w});
}

// ---------------------------------------------------------------------------------------------
// Repeatability, Mikolajczyk et al. (IJCV 2005): every keypoint is a circle of radius r (its blob
// sigma). A region of image 2 maps into image 1 by H^-1, linearised at its centre (an ellipse).
// Only regions whose whole extent lies inside both images count (n1, n2). Before the overlap is
// measured, both regions of a pair are scaled about their own centres so that the image-1 region
// has radius 30 px (the centres' offset is not scaled), so that large regions are not favoured.
// Two regions correspond when the overlap error 1 - |A n B| / |A u B| < 0.4; correspondences are
// made one-to-one greedily by overlap, largest first. Repeatability = correspondences / min(n1, n2).

struct Region {
  double x, y;
  double a, b, c;  // a u^2 + 2 b u v + c v^2 <= 1, (u, v) = offset from the centre
  double half_w, half_h;  // axis-aligned half extents
};

Region make_region(double x, double y, double a, double b, double c) {
  const double det = a * c - b * b;
  return {x, y, a, b, c, std::sqrt(c / det), std::sqrt(a / det)};
}

struct Homography {
  double h[9];
  void apply(double x, double y, double& u, double& v) const {
    const double w = h[6] * x + h[7] * y + h[8];
    u = (h[0] * x + h[1] * y + h[2]) / w;
    v = (h[3] * x + h[4] * y + h[5]) / w;
  }
  // The image of the circle (x, y, r): an ellipse, through the Jacobian at the centre.
  Region map_circle(double x, double y, double r) const {
    double u, v;
    apply(x, y, u, v);
    const double w = h[6] * x + h[7] * y + h[8];
    const double j00 = (h[0] - u * h[6]) / w, j01 = (h[1] - u * h[7]) / w;
    const double j10 = (h[3] - v * h[6]) / w, j11 = (h[4] - v * h[7]) / w;
    // Covariance J (r^2 I) J^T, inverted.
    const double s00 = r * r * (j00 * j00 + j01 * j01), s01 = r * r * (j00 * j10 + j01 * j11);
    const double s11 = r * r * (j10 * j10 + j11 * j11);
    const double det = s00 * s11 - s01 * s01;
    return make_region(u, v, s11 / det, -s01 / det, s00 / det);
  }
  Homography inverse() const {
    const cv::Matx33d m(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    const cv::Matx33d i = m.inv();
    Homography out{};
    for (int k = 0; k < 9; ++k) out.h[k] = i.val[k];
    return out;
  }
};

struct Circle {
  double x, y, r, response;
};

bool inside(const Region& r, int width, int height) {
  return r.x - r.half_w > 0 && r.x + r.half_w < width && r.y - r.half_h > 0 && r.y + r.half_h < height;
}

// Overlap |A n B| / |A u B| of two ellipses by sampling their joint bounding box (about 100 x 100).
double overlap(const Region& A, const Region& B) {
  const double x0 = std::min(A.x - A.half_w, B.x - B.half_w), x1 = std::max(A.x + A.half_w, B.x + B.half_w);
  const double y0 = std::min(A.y - A.half_h, B.y - B.half_h), y1 = std::max(A.y + A.half_h, B.y + B.half_h);
  const double step = std::min(x1 - x0, y1 - y0) / 100;
  long both = 0, any = 0;
  for (double y = y0 + step / 2; y < y1; y += step)
    for (double x = x0 + step / 2; x < x1; x += step) {
      const double ua = x - A.x, va = y - A.y, ub = x - B.x, vb = y - B.y;
      const bool ina = A.a * ua * ua + 2 * A.b * ua * va + A.c * va * va <= 1;
      const bool inb = B.a * ub * ub + 2 * B.b * ub * vb + B.c * vb * vb <= 1;
      both += ina && inb;
      any += ina || inb;
    }
  return any > 0 ? double(both) / double(any) : 0;
}

struct Repeatability {
  int n1 = 0, n2 = 0, correspondences = 0;
  double value() const { return std::min(n1, n2) > 0 ? double(correspondences) / std::min(n1, n2) : 0; }
};

Repeatability repeatability(const std::vector<Circle>& k1, const std::vector<Circle>& k2, const Homography& H12,
                            int w1, int h1, int w2, int h2) {
  const Homography H21 = H12.inverse();
  std::vector<Region> r1, r2t;  // image-1 regions, and image-2 regions mapped into image 1
  for (const Circle& c : k1) {
    const Region own = make_region(c.x, c.y, 1 / (c.r * c.r), 0, 1 / (c.r * c.r));
    if (inside(own, w1, h1) && inside(H12.map_circle(c.x, c.y, c.r), w2, h2)) r1.push_back(own);
  }
  for (const Circle& c : k2) {
    const Region own = make_region(c.x, c.y, 1 / (c.r * c.r), 0, 1 / (c.r * c.r));
    const Region back = H21.map_circle(c.x, c.y, c.r);
    if (inside(own, w2, h2) && inside(back, w1, h1)) r2t.push_back(back);
  }
  struct Pair {
    double overlap;
    int i, j;
  };
  std::vector<Pair> pairs;
  for (int i = 0; i < int(r1.size()); ++i) {
    const Region& A = r1[std::size_t(i)];
    const double rA = std::sqrt(1 / A.a);  // a circle
    const double f = 30 / rA;              // normalises A to radius 30
    const Region An = make_region(A.x, A.y, A.a / (f * f), A.b / (f * f), A.c / (f * f));
    for (int j = 0; j < int(r2t.size()); ++j) {
      const Region& B = r2t[std::size_t(j)];
      // Area ratio beyond 0.6 .. 1/0.6 cannot reach overlap 0.6; nor can centres too far apart.
      const double areaB = 1 / std::sqrt(B.a * B.c - B.b * B.b), areaA = rA * rA;
      if (areaB < 0.6 * areaA || areaB > areaA / 0.6) continue;
      const Region Bn = make_region(B.x, B.y, B.a / (f * f), B.b / (f * f), B.c / (f * f));
      if (std::fabs(A.x - B.x) > An.half_w + Bn.half_w || std::fabs(A.y - B.y) > An.half_h + Bn.half_h) continue;
      const double ov = overlap(An, Bn);
      if (ov > 0.6) pairs.push_back({ov, i, j});
    }
  }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& p, const Pair& q) {
    return p.overlap != q.overlap ? p.overlap > q.overlap : (p.i != q.i ? p.i < q.i : p.j < q.j);
  });
  std::vector<char> used1(r1.size(), 0), used2(r2t.size(), 0);
  Repeatability rep;
  rep.n1 = int(r1.size());
  rep.n2 = int(r2t.size());
  for (const Pair& p : pairs)
    if (!used1[std::size_t(p.i)] && !used2[std::size_t(p.j)]) {
      used1[std::size_t(p.i)] = used2[std::size_t(p.j)] = 1;
      ++rep.correspondences;
    }
  return rep;
}

// Our keypoints as circles: radius = the blob sigma, s / 0.74 (surf.h: det of the box filters peaks
// at s = 0.74 sigma on a Gaussian blob of sigma), so both detectors' circles mean the same thing.
std::vector<Circle> surf_circles(const Gray& img, const SurfConfig& cfg) {
  SurfExtractor surf(img.width, img.height, cfg);
  std::vector<SurfKeypoint> kps(std::size_t(cfg.max_keypoints));
  std::vector<SurfDescriptor> desc(kps.size());
  const int n = surf.extract(img.view(), kps.data(), desc.data(), int(kps.size()));
  std::vector<Circle> out;
  for (int i = 0; i < n; ++i) out.push_back({kps[std::size_t(i)].x, kps[std::size_t(i)].y, kps[std::size_t(i)].scale / 0.74,
                                             kps[std::size_t(i)].response});
  return out;
}

#ifdef DUB4_BENCH_SURF_SIFT
cv::Mat as_mat(const Gray& g) { return cv::Mat(g.height, g.width, CV_8UC1, const_cast<std::uint8_t*>(g.pixels.data())); }

// SIFT's keypoints, one per (position, size) (SIFT repeats a keypoint per dominant orientation),
// then the best `n` by response. Radius = size / 2, OpenCV's sigma of the keypoint.
std::vector<Circle> sift_circles(const Gray& img, int n) {
  std::vector<cv::KeyPoint> kps;
  cv::SIFT::create()->detect(as_mat(img), kps);
  auto key = [](const cv::KeyPoint& k) { return std::make_tuple(k.pt.x, k.pt.y, k.size); };
  std::sort(kps.begin(), kps.end(), [&](const cv::KeyPoint& a, const cv::KeyPoint& b) {
    return key(a) != key(b) ? key(a) < key(b) : a.response > b.response;
  });
  kps.erase(std::unique(kps.begin(), kps.end(), [&](const cv::KeyPoint& a, const cv::KeyPoint& b) { return key(a) == key(b); }),
            kps.end());
  std::stable_sort(kps.begin(), kps.end(), [](const cv::KeyPoint& a, const cv::KeyPoint& b) { return a.response > b.response; });
  if (int(kps.size()) > n) kps.resize(std::size_t(n));
  std::vector<Circle> out;
  for (const cv::KeyPoint& k : kps) out.push_back({k.pt.x, k.pt.y, k.size / 2, k.response});
  return out;
}
#endif

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> logs;
  int frames = 200, repeat = 1;
  std::string graf = "/usr/share/doc/opencv-doc/examples/data";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--log" && i + 1 < argc)
      logs.push_back(argv[++i]);
    else if (a == "--frames" && i + 1 < argc)
      frames = std::atoi(argv[++i]);
    else if (a == "--repeat" && i + 1 < argc)
      repeat = std::max(1, std::atoi(argv[++i]));
    else if (a == "--no-graf")
      graf.clear();
    else if (a == "--graf" && i + 1 < argc)
      graf = argv[++i];
    else {
      std::fprintf(stderr, "usage: bench_surf [--log DIR]... [--frames N] [--repeat R] [--graf DIR | --no-graf]\n");
      return 2;
    }
  }
  if (logs.empty()) logs.push_back("/work/logs/overcast-1000m-s0");
  if (frames < 1) {
    std::fprintf(stderr, "bench_surf: --frames must be >= 1\n");
    return 2;
  }
#ifdef DUB4_BENCH_SURF_SIFT
  cv::setNumThreads(1);
  std::printf("bench_surf: OpenCV %s (threads %d)\n", CV_VERSION, cv::getNumThreads());
#endif
  const SurfConfig cfg;
  std::printf("SurfConfig: octaves %d, scales %d, init_sample %d, min_response %g, max_keypoints %d, grid %dx%d x %d, border %d\n",
              cfg.octaves, cfg.scales, cfg.init_sample, double(cfg.min_response), cfg.max_keypoints, cfg.grid_cols,
              cfg.grid_rows, cfg.per_cell, cfg.border);

  std::vector<Gray> first_frames;
  for (std::size_t li = 0; li < logs.size(); ++li) {
    std::vector<Gray> imgs;
    if (!load_log_frames(logs[li], frames, imgs) || imgs.empty()) return 1;
    SurfExtractor surf(imgs[0].width, imgs[0].height, cfg);
    if (surf.error() != nullptr) {
      std::fprintf(stderr, "bench_surf: %s\n", surf.error());
      return 1;
    }
    std::vector<SurfKeypoint> kps(std::size_t(cfg.max_keypoints));
    std::vector<SurfDescriptor> desc(kps.size());
    for (int warm = 0; warm < 5; ++warm) surf.extract(imgs[0].view(), kps.data(), desc.data(), int(kps.size()));
    std::vector<double> ms, cpu_ms, best_ms, counts, cands;
    std::uint64_t hash = 1469598103934665603ull;  // FNV-1a over every keypoint field and descriptor byte
    auto mix = [&hash](const void* data, std::size_t n) {
      for (std::size_t i = 0; i < n; ++i) hash = (hash ^ static_cast<const std::uint8_t*>(data)[i]) * 1099511628211ull;
    };
    for (const Gray& g : imgs) {
      const double c0 = thread_cpu_ms();
      const auto t0 = Clock::now();
      const int n = surf.extract(g.view(), kps.data(), desc.data(), int(kps.size()));
      ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      cpu_ms.push_back(thread_cpu_ms() - c0);
      double best = ms.back();
      for (int r = 1; r < repeat; ++r) {
        const auto t1 = Clock::now();
        surf.extract(g.view(), kps.data(), desc.data(), int(kps.size()));
        best = std::min(best, std::chrono::duration<double, std::milli>(Clock::now() - t1).count());
      }
      best_ms.push_back(best);
      counts.push_back(n);
      cands.push_back(surf.last_candidates());
      for (int k = 0; k < n; ++k) {
        const SurfKeypoint& kp = kps[std::size_t(k)];
        mix(&kp.x, sizeof kp.x), mix(&kp.y, sizeof kp.y), mix(&kp.scale, sizeof kp.scale);
        mix(&kp.response, sizeof kp.response), mix(&kp.laplacian, 1), mix(desc[std::size_t(k)].v.data(), 64);
      }
    }
    std::printf("ours  %s: %zu frames %dx%d, extract (detect + describe) wall median %.3f ms, p99 %.3f ms; "
                "thread CPU median %.3f ms, p99 %.3f ms; keypoints median %.0f (min %.0f); maxima above the floor "
                "median %.0f\n",
                logs[li].c_str(), imgs.size(), imgs[0].width, imgs[0].height, percentile(ms, 0.5), percentile(ms, 0.99),
                percentile(cpu_ms, 0.5), percentile(cpu_ms, 0.99), percentile(counts, 0.5), percentile(counts, 0.0),
                percentile(cands, 0.5));
    std::printf("ours  %s: output hash %016llx\n", logs[li].c_str(), static_cast<unsigned long long>(hash));
    if (repeat > 1)
      std::printf("ours  %s: best of %d runs per frame: median %.3f ms, p99 %.3f ms\n", logs[li].c_str(), repeat,
                  percentile(best_ms, 0.5), percentile(best_ms, 0.99));
    if (li == 0) first_frames = std::move(imgs);
  }

#ifdef DUB4_BENCH_SURF_SIFT
  {
    const cv::Ptr<cv::SIFT> sift = cv::SIFT::create();
    std::vector<cv::KeyPoint> kp;
    cv::Mat d;
    sift->detectAndCompute(as_mat(first_frames[0]), cv::noArray(), kp, d);  // warm
    std::vector<double> ms, cpu_ms, counts;
    for (const Gray& g : first_frames) {
      kp.clear();
      const double c0 = thread_cpu_ms();
      const auto t0 = Clock::now();
      sift->detectAndCompute(as_mat(g), cv::noArray(), kp, d);
      ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      cpu_ms.push_back(thread_cpu_ms() - c0);
      counts.push_back(double(kp.size()));
    }
    std::printf("SIFT  %s: %zu frames, detectAndCompute wall median %.3f ms, p99 %.3f ms; thread CPU median %.3f ms, "
                "p99 %.3f ms; keypoints median %.0f\n",
                logs[0].c_str(), first_frames.size(), percentile(ms, 0.5), percentile(ms, 0.99), percentile(cpu_ms, 0.5),
                percentile(cpu_ms, 0.99), percentile(counts, 0.5));
  }
#endif

  if (graf.empty()) return 0;
  // Graffiti 1 -> 3.
  Gray g1, g3;
  if (!load_png_gray(graf + "/graf1.png", g1) || !load_png_gray(graf + "/graf3.png", g3)) return 1;
  Homography H{};
  {
    cv::FileStorage fs(graf + "/H1to3p.xml", cv::FileStorage::READ);
    cv::Mat m;
    if (fs.isOpened()) fs["H13"] >> m;
    if (m.rows != 3 || m.cols != 3) {
      std::fprintf(stderr, "bench_surf: %s/H1to3p.xml: no 3x3 matrix H13\n", graf.c_str());
      return 1;
    }
    m.convertTo(m, CV_64F);
    for (int k = 0; k < 9; ++k) H.h[k] = m.at<double>(k / 3, k % 3);
  }
  constexpr int kBest = 1000;
  SurfConfig top = cfg, spread = cfg;
  top.max_keypoints = kBest, top.grid_cols = top.grid_rows = 1, top.per_cell = kBest;
  spread.max_keypoints = kBest, spread.per_cell = (kBest + spread.grid_cols * spread.grid_rows - 1) /
                                                  (spread.grid_cols * spread.grid_rows) * 2;
  auto report = [&](const char* name, const std::vector<Circle>& a, const std::vector<Circle>& b) {
    const Repeatability r = repeatability(a, b, H, g1.width, g1.height, g3.width, g3.height);
    std::printf("repeatability graf1->graf3 %-34s %4zu / %4zu keypoints, in both views %4d / %4d, correspondences %4d, "
                "repeatability %.3f\n",
                name, a.size(), b.size(), r.n1, r.n2, r.correspondences, r.value());
    return r.value();
  };
  std::printf("Graffiti %dx%d; overlap error < 40 %%, regions normalised to radius 30, one-to-one\n", g1.width, g1.height);
  {  // The protocol on itself: the same keypoints under the identity must all correspond.
    const std::vector<Circle> own = surf_circles(g1, top);
    const Homography I{{1, 0, 0, 0, 1, 0, 0, 0, 1}};
    const Repeatability r = repeatability(own, own, I, g1.width, g1.height, g1.width, g1.height);
    std::printf("self-check: graf1's keypoints against themselves, identity: repeatability %.3f (%d of %d)\n", r.value(),
                r.correspondences, std::min(r.n1, r.n2));
    if (r.value() != 1.0) return 1;
  }
  const double ours_top = report("ours, best 1000 by det", surf_circles(g1, top), surf_circles(g3, top));
  const double ours_spread = report("ours, 1000 over the 8x6 grid", surf_circles(g1, spread), surf_circles(g3, spread));
#ifdef DUB4_BENCH_SURF_SIFT
  const double sift = report("SIFT, best 1000 by response", sift_circles(g1, kBest), sift_circles(g3, kBest));
  std::printf("ratio ours / SIFT: best 1000 %.2f, grid %.2f\n", ours_top / sift, ours_spread / sift);
#else
  (void)ours_top, (void)ours_spread;
#endif
  return 0;
}
