// dub4-import: converts recorded datasets into dub4 stereo logs (docs/LOG_FORMAT.md).
#include <cstdio>
#include <cstring>
#include <vector>

#include "tools/common/euroc_import.h"
#include "tools/common/kitti_import.h"

namespace {

void print_usage(std::FILE* to) {
  std::fprintf(to,
               "usage: dub4-import SOURCE [--rectify] IN_DIR OUT_LOG_DIR\n"
               "  SOURCE  kitti   KITTI odometry sequence: calib.txt, image_l/ image_r/ (or image_0/ image_1/),\n"
               "                  optional poses.txt and times.txt\n"
               "          euroc   EuRoC MAV sequence (ASL layout): mav0/cam0, mav0/cam1 (sensor.yaml, data.csv,\n"
               "                  data/*.png), optional mav0/state_groundtruth_estimate0/data.csv. Writes the raw\n"
               "                  images and a raw_stereo calib.yml; --rectify writes rectified images instead.\n"
               "OUT_LOG_DIR is written atomically; an existing log there is replaced.\n");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 2 && (std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0)) {
    print_usage(stdout);
    return 0;
  }
  bool rectify = false;
  std::vector<const char*> args;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--rectify") == 0) {
      rectify = true;
    } else {
      args.push_back(argv[i]);
    }
  }
  if (args.size() != 3) {
    print_usage(stderr);
    return 2;
  }
  const char* source = args[0];
  dub4::hal::Status status;
  if (rectify && std::strcmp(source, "euroc") != 0) {
    std::fprintf(stderr, "dub4-import: --rectify applies to euroc only\n");
    return 2;
  }
  if (std::strcmp(source, "kitti") == 0) {
    status = dub4::host::import_kitti(args[1], args[2]);
  } else if (std::strcmp(source, "euroc") == 0) {
    dub4::host::EurocImportOptions options;
    options.rectify = rectify;
    dub4::host::EurocImportSummary summary;
    status = dub4::host::import_euroc(args[1], args[2], options, &summary);
    if (status)
      std::printf("%d stereo pairs (%d unpaired images skipped, %d pairs outside the ground truth dropped), %s\n",
                  summary.frames, summary.unpaired, summary.outside_ground_truth,
                  summary.ground_truth ? "with ground truth" : "no ground truth");
  } else {
    std::fprintf(stderr, "dub4-import: unknown source '%s' (known: kitti, euroc)\n", source);
    return 2;
  }
  if (!status) {
    std::fprintf(stderr, "dub4-import: %s\n", status.message);
    return 1;
  }
  std::printf("wrote %s\n", args[2]);
  return 0;
}
