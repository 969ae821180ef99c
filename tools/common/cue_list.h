#pragma once
// The --cues flag of the host tools: a comma-separated subset of brief-gray,brief-inv,surf-gray,surf-inv
// (the pod's cues.*.enabled, as one list).
#include <string>

#include "core/geometry/association.h"
#include "firmware/config/cli_flags.h"

namespace dub4::host {

// Sets enabled[t] for each point cue named in `list`, clears the others. False (enabled unchanged, error
// set) on an empty list or a name that is no point cue.
bool parse_cue_list(const std::string& list, bool (&enabled)[kPointCueCount], std::string& error);
std::string cue_list(const bool (&enabled)[kPointCueCount]);

// "--cues LIST", default all four (what the camera cannot give, the pipeline turns off with a log line).
cli::Flag cues_flag(bool (&enabled)[kPointCueCount]);

}  // namespace dub4::host
