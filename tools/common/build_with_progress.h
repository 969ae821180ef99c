#pragma once
// build_experience (tools/common/map_builder.h) with the tools' progress reporter: VO over the log's
// frames as a bar or lines, then a heartbeat while the loop closures into the map are searched (that
// stage has no count of its own). Used by dub4-map build and dub4-eval's N-vs-N and cross-validation.
#include <string>

#include "tools/common/map_builder.h"

namespace dub4::host {

mapstore::Result build_experience_with_progress(mapstore::MapDb& db, const std::string& log_dir, const PngDecoder* png,
                                                BuildSummary& summary, const BuildConfig& config = {});

}  // namespace dub4::host
