#include "tools/common/cue_list.h"

namespace dub4::host {

bool parse_cue_list(const std::string& list, bool (&enabled)[kPointCueCount], std::string& error) {
  bool on[kPointCueCount] = {};
  bool any = false;
  std::size_t a = 0;
  while (a <= list.size()) {
    std::size_t b = list.find(',', a);
    if (b == std::string::npos) b = list.size();
    const std::string name = list.substr(a, b - a);
    FeatureType t;
    if (!parse_feature_type(name.c_str(), t) || int(t) >= kPointCueCount) {
      error = "'" + name + "' is not a point cue (brief-gray, brief-inv, surf-gray, surf-inv)";
      return false;
    }
    on[int(t)] = any = true;
    a = b + 1;
  }
  if (!any) return error = "the cue list is empty", false;
  for (int t = 0; t < kPointCueCount; ++t) enabled[t] = on[t];
  return true;
}

std::string cue_list(const bool (&enabled)[kPointCueCount]) {
  std::string s;
  for (int t = 0; t < kPointCueCount; ++t)
    if (enabled[t]) s += std::string(s.empty() ? "" : ",") + feature_type_name(FeatureType(t));
  return s;
}

cli::Flag cues_flag(bool (&enabled)[kPointCueCount]) {
  return cli::custom("--cues", "LIST",
                     "point cues, a comma-separated subset of brief-gray,brief-inv,surf-gray,surf-inv (a monochrome "
                     "camera turns the invariant ones off)",
                     cue_list(enabled), [&enabled](const std::string& v, std::string& e) { return parse_cue_list(v, enabled, e); });
}

}  // namespace dub4::host
