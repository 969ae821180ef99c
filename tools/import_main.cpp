// dub4-import: converts recorded datasets into dub4 stereo logs (docs/LOG_FORMAT.md).
#include <cstdio>
#include <cstring>

#include "tools/common/kitti_import.h"

namespace {

void print_usage(std::FILE* to) {
  std::fprintf(to,
               "usage: dub4-import SOURCE IN_DIR OUT_LOG_DIR\n"
               "  SOURCE  kitti   KITTI odometry sequence: calib.txt, image_l/ image_r/ (or image_0/ image_1/),\n"
               "                  optional poses.txt and times.txt\n"
               "OUT_LOG_DIR is written atomically; an existing log there is replaced.\n");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 2 && (std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0)) {
    print_usage(stdout);
    return 0;
  }
  if (argc != 4) {
    print_usage(stderr);
    return 2;
  }
  const char* source = argv[1];
  dub4::hal::Status status;
  if (std::strcmp(source, "kitti") == 0) {
    status = dub4::host::import_kitti(argv[2], argv[3]);
  } else {  // euroc will join here
    std::fprintf(stderr, "dub4-import: unknown source '%s' (known: kitti)\n", source);
    return 2;
  }
  if (!status) {
    std::fprintf(stderr, "dub4-import: %s\n", status.message);
    return 1;
  }
  std::printf("wrote %s\n", argv[3]);
  return 0;
}
