// Overrides and the printed table: both go through the parameter table, so the command line accepts
// exactly the names, types and ranges the YAML does.
#include "firmware/config/pod_config.h"

#include <algorithm>

#include "firmware/config/param_table.h"

namespace dub4::config {

const char* frame_clock_name(FrameClockKind k) { return k == FrameClockKind::virtual_clock ? "virtual" : "wall"; }

bool apply_override(std::string_view assignment, PodConfig& cfg, std::string& error) {
  const std::size_t eq = assignment.find('=');
  if (eq == std::string_view::npos) {
    error = std::string("'").append(assignment).append("': expected NAME=VALUE");
    return false;
  }
  const std::string_view name = assignment.substr(0, eq);
  const Param* p = find_param(name);
  if (!p) {
    error = std::string("unknown parameter '").append(name).append("'");
    return false;
  }
  return set_from_text(*p, assignment.substr(eq + 1), cfg, error);
}

std::string describe_pod_config(const PodConfig& cfg) {
  const PodConfig defaults;
  auto shown = [](const Param& p, const PodConfig& c) {
    const std::string v = format_value(p, c);
    return std::string_view(param_type(p)) == "string" ? "\"" + v + "\"" : v;
  };
  std::size_t name_w = 0, value_w = 0;
  for (const Param& p : pod_params()) {
    name_w = std::max(name_w, std::string_view(p.name).size());
    value_w = std::max(value_w, shown(p, cfg).size());
  }
  value_w = std::min<std::size_t>(value_w, 24);  // a long path should not push every doc off screen
  std::string out;
  for (const Param& p : pod_params()) {
    const std::string value = shown(p, cfg), fallback = shown(p, defaults);
    std::string line = p.name;
    line.resize(name_w + 2, ' ');
    line += value;
    line.resize(std::max(line.size(), name_w + 2 + value_w) + 2, ' ');
    line += p.doc;
    if (value != fallback) line += " [default " + fallback + "]";
    out += line + "\n";
  }
  return out;
}

}  // namespace dub4::config
