// dub4 pod runtime. For now: opens a stereo log as the camera source, reads every frame into buffers
// allocated once at start-up, and reports what it read. VO, localisation and CAN follow (#3-#6).
#include <chrono>
#include <cstdio>
#include <cstring>
#include <vector>

#include "hal/camera/rectifying_source.h"

int main(int argc, char** argv) {
  if (argc != 2 || !std::strcmp(argv[1], "--help")) {
    std::printf("usage: dub4 LOG_DIR\n  runs the pod pipeline on a stereo log (frame source only, for now)\n");
    return argc == 2 ? 0 : 2;
  }
  // Raw (distorted) rigs are rectified with maps built here, once; rectified logs pass through.
  dub4::hal::RectifyingSource source;
  if (auto st = dub4::hal::RectifyingSource::open(argv[1], source); !st) {
    std::fprintf(stderr, "dub4: %s\n", st.message);
    return 1;
  }
  const dub4::hal::StereoLogReader& log = source.log();
  const auto& c = source.calib();
  const std::size_t bytes = std::size_t(c.width) * c.height * log.channels();
  std::vector<std::uint8_t> left(bytes), right(bytes);  // the only frame buffers, allocated once
  const auto t0 = std::chrono::steady_clock::now();
  double mean = 0;
  for (int i = 0; i < log.frame_count(); ++i) {
    auto st = source.read_frame(i, dub4::make_view(left.data(), c.width, c.height, log.channels()),
                             dub4::make_view(right.data(), c.width, c.height, log.channels()));
    if (!st) {
      std::fprintf(stderr, "dub4: frame %d: %s\n", i, st.message);
      return 1;
    }
    double sum = 0;
    for (std::size_t k = 0; k < bytes; k += 97) sum += left[k];
    mean += sum / double((bytes + 96) / 97);
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("dub4: %s: %d stereo frames %dx%dx%d, baseline %.3f m, condition %s, mean level %.1f, read at %.0f fps\n",
              argv[1], log.frame_count(), c.width, c.height, log.channels(), c.baseline, log.meta().condition.c_str(),
              log.frame_count() ? mean / log.frame_count() : 0.0, log.frame_count() / std::max(s, 1e-9));
  return 0;
}
