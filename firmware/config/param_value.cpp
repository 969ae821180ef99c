// Reading, writing and checking one parameter's value. Numbers are written in their shortest form that
// reads back to the same bits, so a written config loads exactly; every value set goes through one
// range check, whether it came from YAML, a command line or a default.
#include <charconv>
#include <cmath>
#include <type_traits>

#include "firmware/config/param_table.h"

namespace dub4::config {
namespace {

template <class... F>
struct Overloaded : F... {
  using F::operator()...;
};
// C++20 deduces aggregates' template arguments without it; clang 14 does not implement that yet.
template <class... F>
Overloaded(F...) -> Overloaded<F...>;

// The one-time probe only supplies field addresses for their types; nothing is ever written to it.
FieldRef probe_field(const Param& p) {
  static PodConfig probe;
  return p.field(probe);
}

// Readers never write through the address; the accessors only form it, so one table serves both.
FieldRef field_of(const Param& p, const PodConfig& cfg) { return p.field(const_cast<PodConfig&>(cfg)); }

template <class E>
struct EnumNames;
template <>
struct EnumNames<RankingPolicy> {
  static constexpr RankingPolicy values[] = {RankingPolicy::Distance, RankingPolicy::Path};
  static const char* name(RankingPolicy v) { return ranking_policy_name(v); }
};
template <>
struct EnumNames<BlurKernel> {
  static constexpr BlurKernel values[] = {BlurKernel::box, BlurKernel::binomial};
  static const char* name(BlurKernel v) { return v == BlurKernel::box ? "box" : "binomial"; }
};
template <>
struct EnumNames<FrameClockKind> {
  static constexpr FrameClockKind values[] = {FrameClockKind::wall, FrameClockKind::virtual_clock};
  static const char* name(FrameClockKind v) { return frame_clock_name(v); }
};

template <class E>
std::string enum_choices() {
  std::string s;
  for (E v : EnumNames<E>::values) {
    if (!s.empty()) s += '|';
    s += EnumNames<E>::name(v);
  }
  return s;
}

std::string shortest(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

// A float's shortest text can, rarely, round differently when read as a double first (as the YAML
// reader does); nine significant digits never do.
std::string shortest(float v) {
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  double back = 0;
  std::from_chars(buf, r.ptr, back);
  if (float(back) != v) r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 9);
  return std::string(buf, r.ptr);
}

// Range ends are mostly whole numbers; print them so ("1000000", not "1e+06").
std::string bound(double v) {
  if (std::floor(v) != v || std::fabs(v) > 9007199254740992.0) return shortest(v);
  char buf[32];
  return std::string(buf, std::to_chars(buf, buf + sizeof buf, static_cast<long long>(v)).ptr);
}

std::string range_text(const Range& r) {
  std::string s(r.or_zero ? "0 or " : "");
  s += r.lo_open ? "(" : "[";
  return s.append(bound(r.lo)).append(", ").append(bound(r.hi)).append("]");
}

bool in_range(double v, const Range& r) {
  return (r.or_zero && v == 0) || ((r.lo_open ? v > r.lo : v >= r.lo) && v <= r.hi);
}

bool parse_whole(std::string_view t, long long& out) {
  const auto r = std::from_chars(t.data(), t.data() + t.size(), out);
  return r.ec == std::errc() && r.ptr == t.data() + t.size() && !t.empty();
}

bool parse_whole(std::string_view t, double& out) {
  const auto r = std::from_chars(t.data(), t.data() + t.size(), out);
  return r.ec == std::errc() && r.ptr == t.data() + t.size() && !t.empty();
}

std::string quoted(std::string_view t) { return std::string("'").append(t).append("'"); }

}  // namespace

const char* param_type(const Param& p) {
  return std::visit(Overloaded{[](bool*) { return "bool"; }, [](int*) { return "int"; },
                               [](std::uint32_t*) { return "uint32"; }, [](long long*) { return "int64"; },
                               [](double*) { return "double"; },
                               [](float*) { return "float"; }, [](std::string*) { return "string"; },
                               [](runtime::Micros*) { return "microseconds"; }, [](auto*) { return "enum"; }},
                    probe_field(p));
}

std::string allowed_values(const Param& p) {
  return std::visit(Overloaded{[](bool*) { return std::string("true|false"); },
                               [](std::string*) { return std::string("text"); },
                               [](RankingPolicy*) { return enum_choices<RankingPolicy>(); },
                               [](BlurKernel*) { return enum_choices<BlurKernel>(); },
                               [](FrameClockKind*) { return enum_choices<FrameClockKind>(); },
                               [&](auto*) { return range_text(p.range); }},
                    probe_field(p));
}

std::string format_value(const Param& p, const PodConfig& cfg) {
  return std::visit(Overloaded{[](bool* v) { return std::string(*v ? "true" : "false"); },
                               [](int* v) { return std::to_string(*v); },
                               [](std::uint32_t* v) { return std::to_string(*v); },
                               [](long long* v) { return std::to_string(*v); },
                               [](double* v) { return shortest(*v); }, [](float* v) { return shortest(*v); },
                               [](std::string* v) { return *v; },
                               [](RankingPolicy* v) { return std::string(EnumNames<RankingPolicy>::name(*v)); },
                               [](BlurKernel* v) { return std::string(EnumNames<BlurKernel>::name(*v)); },
                               [](FrameClockKind* v) { return std::string(EnumNames<FrameClockKind>::name(*v)); },
                               [](runtime::Micros* v) { return std::to_string(v->count()); }},
                    field_of(p, cfg));
}

bool set_from_text(const Param& p, std::string_view text, PodConfig& cfg, std::string& error) {
  const std::string name = p.name;
  auto refuse = [&](const std::string& what) {
    error = name + ": " + quoted(text) + " is not " + what;
    return false;
  };
  auto out_of_range = [&](const std::string& shown) {
    error = name + ": " + shown + " is out of range " + range_text(p.range);
    return false;
  };
  auto integer = [&](auto* field) {
    using T = std::remove_pointer_t<decltype(field)>;
    long long v = 0;
    // int64 values beyond 32 bits travel through YAML as reals ("5e+09"); they must still be whole
    // and exact in a double.
    double d = 0;
    const bool exact = parse_whole(text, v);
    const bool whole_real = !exact && std::is_same_v<T, long long> && parse_whole(text, d) && std::floor(d) == d &&
                            std::fabs(d) <= 9007199254740992.0;
    if (whole_real) v = static_cast<long long>(d);
    if (!exact && !whole_real) return refuse("an integer in " + range_text(p.range));
    if (!in_range(double(v), p.range)) return out_of_range(std::string(text));
    if constexpr (std::is_same_v<T, runtime::Micros>)
      *field = runtime::Micros(v);
    else
      *field = T(v);
    return true;
  };
  auto real = [&](auto* field) {
    double v = 0;
    if (!parse_whole(text, v)) return refuse("a number in " + range_text(p.range));
    using T = std::remove_pointer_t<decltype(field)>;
    const T stored = T(v);
    if (!in_range(double(stored), p.range)) return out_of_range(std::string(text));
    *field = stored;
    return true;
  };
  auto enumerated = [&](auto* field) {
    using E = std::remove_pointer_t<decltype(field)>;
    for (E v : EnumNames<E>::values)
      if (text == EnumNames<E>::name(v)) return *field = v, true;
    return refuse("one of " + enum_choices<E>());
  };
  return std::visit(Overloaded{[&](bool* v) {
                                 if (text != "true" && text != "false") return refuse("true or false");
                                 *v = text == "true";
                                 return true;
                               },
                               [&](std::string* v) {
                                 if (p.check_text)
                                   if (const char* why = p.check_text(std::string(text))) {
                                     error = name + ": " + quoted(text) + " " + why;
                                     return false;
                                   }
                                 *v = std::string(text);
                                 return true;
                               },
                               [&](int* v) { return integer(v); }, [&](std::uint32_t* v) { return integer(v); },
                               [&](long long* v) { return integer(v); },
                               [&](runtime::Micros* v) { return integer(v); }, [&](double* v) { return real(v); },
                               [&](float* v) { return real(v); }, [&](RankingPolicy* v) { return enumerated(v); },
                               [&](BlurKernel* v) { return enumerated(v); },
                               [&](FrameClockKind* v) { return enumerated(v); }},
                    p.field(cfg));
}

bool check_value(const Param& p, const PodConfig& cfg, std::string& error) {
  // Setting the current value onto a copy runs exactly the checks a load or an override would.
  PodConfig copy = cfg;
  return set_from_text(p, format_value(p, cfg), copy, error);
}

}  // namespace dub4::config
