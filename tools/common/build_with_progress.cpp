#include "tools/common/build_with_progress.h"

#include <memory>
#include <string>

#include "tools/common/progress.h"

namespace dub4::host {

mapstore::Result build_experience_with_progress(mapstore::MapDb& db, const std::string& log_dir, const PngDecoder* png,
                                                BuildSummary& summary, const BuildConfig& config) {
  ProgressReporter vo("build " + log_dir + ": VO", "frames");
  std::unique_ptr<ProgressReporter> patches;
  std::unique_ptr<Heartbeat> closures;
  const auto start_closures = [&] {
    if (config.closures) closures = std::make_unique<Heartbeat>("build " + log_dir + ": loop closures");
  };
  const auto report = [&](const char* stage, int done, int total) {
    if (std::string(stage) == "patches") {  // patch mining, after the frames, before the closures
      if (!patches) patches = std::make_unique<ProgressReporter>("build " + log_dir + ": patch mining", "places");
      patches->update(done, total);
      if (done == total && !closures) {
        patches->finish();
        start_closures();
      }
      return;
    }
    vo.update(done, total);
    if (done == total && !closures && !patches) {  // the frames are done: mining or loop closures next
      vo.finish();
      if (!config.patches) start_closures();
    }
  };
  const mapstore::Result r = build_experience(db, log_dir, png, report, summary, config);
  vo.finish(r ? "" : "failed");
  if (closures) closures->stop(r ? std::to_string(summary.closures) + " closures" : "failed");
  return r;
}

}  // namespace dub4::host
