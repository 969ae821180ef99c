#pragma once
// The --cues flag of the host tools: a comma-separated subset of brief-gray,brief-inv,surf-gray,surf-inv,patch
// (the pod's cues.*.enabled, as one list).
#include <string>

#include "core/geometry/association.h"
#include "firmware/config/cli_flags.h"

namespace dub4::host {

// Sets enabled[t] for each cue named in `list`, clears the others. False (enabled unchanged, error
// set) on an empty list or a name that is no cue.
bool parse_cue_list(const std::string& list, bool (&enabled)[kFeatureTypeCount], std::string& error);
std::string cue_list(const bool (&enabled)[kFeatureTypeCount]);

// "--cues LIST", default all five (what the camera or the map cannot give, the pipeline turns off).
cli::Flag cues_flag(bool (&enabled)[kFeatureTypeCount]);

}  // namespace dub4::host
