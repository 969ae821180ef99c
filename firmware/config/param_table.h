#pragma once
// The one table of pod parameters (RTAB-Map style): each entry names one PodConfig field by its
// dotted name and gives its default, allowed range and documentation. The field's type comes from the
// accessor's pointer, so an entry cannot disagree with the struct about it. Entries sharing a dotted
// prefix are contiguous, which the YAML writer relies on to emit each section once.
#include <span>
#include <string>
#include <string_view>
#include <variant>

#include "firmware/config/pod_config.h"

namespace dub4::config {

using FieldRef = std::variant<bool*, int*, std::uint32_t*, long long*, double*, float*, std::string*,
                              RankingPolicy*, BlurKernel*, FrameClockKind*, runtime::Micros*>;

// Inclusive [lo, hi]; (lo, hi] when lo_open; or_zero: 0 is allowed too ("0 or [1, 1000]", for a value
// whose 0 means "off" or "as fast as possible"). Numbers only.
struct Range {
  double lo = 0, hi = 0;
  bool lo_open = false;
  bool or_zero = false;
};

struct Param {
  const char* name;                   // dotted, e.g. "localiser.search_radius_m"
  FieldRef (*field)(PodConfig&);      // the field's address in a config
  const char* default_text;           // as apply_override reads it; a test checks it equals PodConfig{}
  Range range;
  const char* doc;
  const char* (*check_text)(const std::string&) = nullptr;  // strings: why a value is refused, or nullptr
};

std::span<const Param> pod_params();
const Param* find_param(std::string_view name);

// "bool", "int", "uint32", "int64", "double", "float", "string", "enum", "microseconds".
const char* param_type(const Param& p);
// What a value may be, for messages: "[1, 254]", "(0, 1000]", "true|false", "distance|path", ...
std::string allowed_values(const Param& p);

// The value as apply_override and the YAML read it back exactly (shortest round-trip numbers).
std::string format_value(const Param& p, const PodConfig& cfg);
// Parses text as the field's type and checks its range or form; cfg is changed only on success.
// error: "NAME: 'TEXT' is not ..." / "NAME: VALUE is out of range ...".
bool set_from_text(const Param& p, std::string_view text, PodConfig& cfg, std::string& error);
// The field's current value against its range or form (validation of configs built in code).
bool check_value(const Param& p, const PodConfig& cfg, std::string& error);

}  // namespace dub4::config
