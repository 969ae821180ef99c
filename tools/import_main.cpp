// dub4-import: converts recorded datasets into dub4 stereo logs (docs/LOG_FORMAT.md).
#include <cstdio>
#include <string>

#include "firmware/config/cli_flags.h"
#include "tools/common/euroc_import.h"
#include "tools/common/kitti_import.h"
#include "tools/common/progress.h"

namespace {

namespace cli = dub4::cli;

struct Options {
  std::string in, out;
  bool rectify = false;
};

cli::Command positional_dirs(cli::Command c, Options& o) {
  c.positionals = "IN_DIR OUT_LOG_DIR";
  c.positional = [&o](const std::string& v, std::string&) {
    (o.in.empty() ? o.in : o.out) = v;
    return true;
  };
  c.min_positionals = c.max_positionals = 2;
  return c;
}

cli::Command kitti_command(Options& o) {
  return positional_dirs({"dub4-import kitti", "",
                          "KITTI odometry sequence: calib.txt, image_l/ image_r/ (or image_0/ image_1/), optional\n"
                          "poses.txt and times.txt. OUT_LOG_DIR is written atomically; an existing log there is replaced.",
                          {}, nullptr, 0, 0},
                         o);
}

cli::Command euroc_command(Options& o) {
  return positional_dirs({"dub4-import euroc", "",
                          "EuRoC MAV sequence (ASL layout): mav0/cam0, mav0/cam1 (sensor.yaml, data.csv, data/*.png),\n"
                          "optional mav0/state_groundtruth_estimate0/data.csv. Writes the raw images and a raw_stereo\n"
                          "calib.yml. OUT_LOG_DIR is written atomically; an existing log there is replaced.",
                          {cli::flag("--rectify", "write rectified images and a rectified calib.yml instead of raw ones",
                                     o.rectify)},
                          nullptr, 0, 0},
                         o);
}

int usage_error(const std::string& what, const cli::Command* c = nullptr) { return cli::usage_error(what, c, "dub4-import"); }

}  // namespace

static int program_main(int argc, char** argv) {
  Options o;
  const cli::Command kitti = kitti_command(o), euroc = euroc_command(o);
  const std::string source = argc > 1 ? argv[1] : "";
  if (source == "--help" || source == "-h") {
    std::printf("%s", cli::help("dub4-import", "Converts recorded stereo datasets into dub4 logs.", {&kitti, &euroc}).c_str());
    return 0;
  }
  const cli::Command* c = source == "kitti" ? &kitti : source == "euroc" ? &euroc : nullptr;
  if (!c) return usage_error(source.empty() ? "dub4-import: no source" : "dub4-import: unknown source '" + source + "' (known: kitti, euroc)");
  if (cli::wants_help(argc - 2, argv + 2)) {
    std::printf("%s", cli::help(*c).c_str());
    return 0;
  }
  if (std::string error; !cli::parse(*c, argc - 2, argv + 2, error)) return usage_error(error, c);
  dub4::host::ProgressReporter progress("import " + source + " " + o.in, "frames");
  const auto report = [&progress](int done, int total) { progress.update(done, total); };
  dub4::hal::Status status;
  if (c == &kitti) {
    status = dub4::host::import_kitti(o.in, o.out, report);
    progress.finish(status ? "" : "failed");
  } else {
    dub4::host::EurocImportOptions options;
    options.rectify = o.rectify;
    options.progress = report;
    dub4::host::EurocImportSummary summary;
    status = dub4::host::import_euroc(o.in, o.out, options, &summary);
    progress.finish(status ? "" : "failed");
    if (status)
      std::printf("%d stereo pairs (%d unpaired images skipped, %d pairs outside the ground truth dropped), %s\n",
                  summary.frames, summary.unpaired, summary.outside_ground_truth,
                  summary.ground_truth ? "with ground truth" : "no ground truth");
  }
  if (!status) {
    std::fprintf(stderr, "dub4-import: %s\n", status.message);
    return 1;
  }
  std::printf("wrote %s\n", o.out.c_str());
  return 0;
}

// Any exception is an error message and exit status 70, never an abort (issue 14).
int main(int argc, char** argv) { return dub4::cli::guarded_main("dub4-import", argc, argv, program_main); }
