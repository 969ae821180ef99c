// Feature front-end speed: grayscale, binomial blur, FAST-9 + NMS, grid bucketing and BRIEF-256 on
// one image, each stage timed alone; prints the median of 200 runs per stage and the keypoint counts.
// Usage: bench_features [image.pgm|image.ppm] [fast_threshold]
// Without an image: a synthetic 640x480 RGB scene (textured blocks, edges, noise).
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "core/common/fixed_vector.h"
#include "core/features/brief.h"
#include "core/features/fast.h"
#include "core/features/grid_bucketing.h"
#include "core/image/blur.h"
#include "core/image/grayscale.h"

namespace {

struct Image {
  int width = 0, height = 0, channels = 0;
  std::vector<std::uint8_t> pixels;
};

// Binary PGM (P5) or PPM (P6), maxval 255, '#' comments allowed in the header.
bool read_pnm(const std::string& path, Image& img) {
  std::ifstream in(path, std::ios::binary);
  std::string magic;
  in >> magic;
  if (magic != "P5" && magic != "P6") return false;
  int values[3], n = 0;
  while (n < 3 && in) {
    in >> std::ws;
    if (in.peek() == '#') {
      std::string comment;
      std::getline(in, comment);
      continue;
    }
    in >> values[n++];
  }
  if (n < 3 || values[2] != 255) return false;
  in.get();  // the single whitespace before the raster
  img.width = values[0];
  img.height = values[1];
  img.channels = magic == "P6" ? 3 : 1;
  img.pixels.resize(std::size_t(img.width) * img.height * img.channels);
  in.read(reinterpret_cast<char*>(img.pixels.data()), std::streamsize(img.pixels.size()));
  return bool(in);
}

// Random rectangles of random colour over a smooth gradient, plus sensor-like noise.
Image synthetic_scene(int width, int height) {
  Image img{width, height, 3, std::vector<std::uint8_t>(std::size_t(width) * height * 3)};
  std::mt19937 rng(7);
  std::vector<int> base(std::size_t(width) * height * 3);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      for (int c = 0; c < 3; ++c) base[(std::size_t(y) * width + x) * 3 + c] = 60 + (x + y * (c + 1)) % 80;
  for (int r = 0; r < 900; ++r) {
    const int w = 4 + int(rng() % 40), h = 4 + int(rng() % 40);
    const int x0 = int(rng() % unsigned(width - w)), y0 = int(rng() % unsigned(height - h));
    const int col[3] = {int(rng() % 256), int(rng() % 256), int(rng() % 256)};
    for (int y = y0; y < y0 + h; ++y)
      for (int x = x0; x < x0 + w; ++x)
        for (int c = 0; c < 3; ++c) base[(std::size_t(y) * width + x) * 3 + c] = col[c];
  }
  for (std::size_t i = 0; i < base.size(); ++i)
    img.pixels[i] = std::uint8_t(std::clamp(base[i] + int(rng() % 9) - 4, 0, 255));
  return img;
}

template <typename F>
double median_ms(F&& run, int repeats = 200) {
  std::vector<double> ms;
  ms.reserve(std::size_t(repeats));
  run();  // warm caches
  for (int i = 0; i < repeats; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    run();
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::nth_element(ms.begin(), ms.begin() + repeats / 2, ms.end());
  return ms[std::size_t(repeats / 2)];
}

}  // namespace

int main(int argc, char** argv) {
  using namespace dub4;
  Image input;
  std::string source = "synthetic";
  if (argc > 1) {
    source = argv[1];
    if (!read_pnm(source, input)) {
      std::fprintf(stderr, "cannot read %s (binary PGM/PPM, maxval 255)\n", argv[1]);
      return 2;
    }
  } else {
    input = synthetic_scene(640, 480);
  }
  FastConfig fast;
  if (argc > 2) fast.threshold = std::atoi(argv[2]);
  const int w = input.width, h = input.height;
  const BucketConfig grid{12, 8, 14};
  const BlurConfig smoothing{BlurKernel::binomial, 2};

  // Init: every buffer sized once.
  std::vector<std::uint8_t> gray(std::size_t(w) * h), smooth(gray.size()), score(gray.size());
  std::vector<std::uint16_t> blur_scratch(blur_scratch_size(w));
  BoundedVector<Keypoint> raw(20000), kept(std::size_t(grid.cols * grid.rows * grid.per_cell));
  BoundedVector<Keypoint> bucket_input(raw.capacity());
  std::vector<Descriptor256> descriptors(kept.capacity());
  std::vector<std::uint8_t> valid(kept.capacity());
  const BriefPattern pattern = make_brief_pattern();
  const ConstImageU8 in_view{input.pixels.data(), w, h, input.channels, std::ptrdiff_t(w) * input.channels};
  const ImageU8 gray_view = make_view(gray.data(), w, h), smooth_view = make_view(smooth.data(), w, h);
  const ImageU8 score_view = make_view(score.data(), w, h);

  std::size_t found = 0, described = 0;
  const double t_gray = median_ms([&] { to_gray(in_view, gray_view); });
  const double t_blur = median_ms([&] { blur(as_const(gray_view), smooth_view, smoothing, blur_scratch); });
  const double t_fast = median_ms([&] { found = detect_fast(as_const(gray_view), fast, score_view, raw); });
  const double t_bucket = median_ms([&] {
    bucket_input.clear();  // bucketing permutes its input: start each run from the same order
    for (const Keypoint& k : raw) bucket_input.push_back(k);
    bucket_keypoints(bucket_input, w, h, grid, kept);
  });
  const double t_brief = median_ms([&] { described = compute_brief(as_const(smooth_view), kept, pattern, descriptors, valid); });

  std::printf("image %s: %dx%d, %d channel(s); FAST threshold %d, border %d, nonmax %d\n", source.c_str(), w, h,
              input.channels, fast.threshold, fast.border, int(fast.nonmax));
  std::printf("grayscale  %7.3f ms\n", t_gray);
  std::printf("blur       %7.3f ms  (binomial, radius %d)\n", t_blur, smoothing.radius);
  std::printf("fast       %7.3f ms  %zu corners (kept %zu)\n", t_fast, found, raw.size());
  std::printf("bucketing  %7.3f ms  %zu kept (grid %dx%d, %d per cell)\n", t_bucket, kept.size(), grid.cols,
              grid.rows, grid.per_cell);
  std::printf("brief      %7.3f ms  %zu descriptors\n", t_brief, described);
  std::printf("total      %7.3f ms\n", t_gray + t_blur + t_fast + t_bucket + t_brief);
  return 0;
}
