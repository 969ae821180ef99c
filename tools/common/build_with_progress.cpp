#include "tools/common/build_with_progress.h"

#include <memory>

#include "tools/common/progress.h"

namespace dub4::host {

mapstore::Result build_experience_with_progress(mapstore::MapDb& db, const std::string& log_dir, const PngDecoder* png,
                                                BuildSummary& summary, const BuildConfig& config) {
  ProgressReporter vo("build " + log_dir + ": VO", "frames");
  std::unique_ptr<Heartbeat> closures;
  const auto report = [&](const char*, int done, int total) {
    vo.update(done, total);
    if (done == total && !closures) {  // the frames are done: loop closures next
      vo.finish();
      closures = std::make_unique<Heartbeat>("build " + log_dir + ": loop closures");
    }
  };
  const mapstore::Result r = build_experience(db, log_dir, png, report, summary, config);
  vo.finish(r ? "" : "failed");
  if (closures) closures->stop(r ? std::to_string(summary.closures) + " closures" : "failed");
  return r;
}

}  // namespace dub4::host
