#include "tools/common/cue_list.h"

namespace dub4::host {

bool parse_cue_list(const std::string& list, bool (&enabled)[kFeatureTypeCount], std::string& error) {
  bool on[kFeatureTypeCount] = {};
  bool any = false;
  std::size_t a = 0;
  while (a <= list.size()) {
    std::size_t b = list.find(',', a);
    if (b == std::string::npos) b = list.size();
    const std::string name = list.substr(a, b - a);
    FeatureType t;
    if (!parse_feature_type(name.c_str(), t)) {
      error = "'" + name + "' is not a cue (brief-gray, brief-inv, surf-gray, surf-inv, patch)";
      return false;
    }
    on[int(t)] = any = true;
    a = b + 1;
  }
  if (!any) return error = "the cue list is empty", false;
  for (int t = 0; t < kFeatureTypeCount; ++t) enabled[t] = on[t];
  return true;
}

std::string cue_list(const bool (&enabled)[kFeatureTypeCount]) {
  std::string s;
  for (int t = 0; t < kFeatureTypeCount; ++t)
    if (enabled[t]) s += std::string(s.empty() ? "" : ",") + feature_type_name(FeatureType(t));
  return s;
}

cli::Flag cues_flag(bool (&enabled)[kFeatureTypeCount]) {
  return cli::custom("--cues", "LIST",
                     "cues, a comma-separated subset of brief-gray,brief-inv,surf-gray,surf-inv,patch (a monochrome "
                     "camera turns the invariant ones off; patch: place-dependent patch detectors, mined by the map builder)",
                     cue_list(enabled), [&enabled](const std::string& v, std::string& e) { return parse_cue_list(v, enabled, e); });
}

}  // namespace dub4::host
