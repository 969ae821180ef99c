#include "firmware/config/cli_flags.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdint>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>

namespace dub4::cli {
namespace {

std::string quoted(const std::string& v) { return "'" + v + "'"; }

template <class T>
Flag integer_flag(std::string name, std::string value_name, std::string meaning, T& target, long long lo,
                  long long hi) {
  Flag f;
  f.name = std::move(name);
  f.value_name = std::move(value_name);
  f.meaning = std::move(meaning);
  f.default_text = std::to_string(target);
  f.set = [&target, lo, hi](const std::string& v, std::string& error) {
    long long x = 0;
    if (!parse_integer(v, x)) {
      error = quoted(v) + " is not an integer";
      return false;
    }
    if (x < lo || x > hi) {
      error = v + " is out of range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
      return false;
    }
    target = T(x);
    return true;
  };
  return f;
}

}  // namespace

bool parse_number(const std::string& text, double& out) {
  if (text.empty()) return false;
  char* end = nullptr;
  errno = 0;
  out = std::strtod(text.c_str(), &end);
  return end && *end == 0 && errno == 0 && std::isfinite(out);
}

bool parse_integer(const std::string& text, long long& out) {
  if (text.empty()) return false;
  char* end = nullptr;
  errno = 0;
  out = std::strtoll(text.c_str(), &end, 10);
  return end && *end == 0 && errno == 0;
}

std::string format_number(double v) {
  char b[64];
  if (v == std::floor(v) && std::fabs(v) < 1e15) {  // whole numbers as written: 1000, not 1e+03
    std::snprintf(b, sizeof b, "%.0f", v);
    return b;
  }
  for (int digits = 1; digits <= 17; ++digits) {
    std::snprintf(b, sizeof b, "%.*g", digits, v);
    if (std::strtod(b, nullptr) == v) break;
  }
  return b;
}

Flag flag(std::string name, std::string meaning, bool& target) {
  Flag f;
  f.name = std::move(name);
  f.meaning = std::move(meaning);
  f.default_text = target ? "on" : "off";
  f.arity = Arity::None;
  f.set = [&target](const std::string&, std::string&) {
    target = true;
    return true;
  };
  return f;
}

Flag value(std::string name, std::string value_name, std::string meaning, std::string& target) {
  Flag f;
  f.name = std::move(name);
  f.value_name = std::move(value_name);
  f.meaning = std::move(meaning);
  f.default_text = target.empty() ? "none" : target;
  f.set = [&target](const std::string& v, std::string&) {
    target = v;
    return true;
  };
  return f;
}

Flag value(std::string name, std::string value_name, std::string meaning, double& target, double lo, double hi) {
  Flag f;
  f.name = std::move(name);
  f.value_name = std::move(value_name);
  f.meaning = std::move(meaning);
  f.default_text = format_number(target);
  f.set = [&target, lo, hi](const std::string& v, std::string& error) {
    double x = 0;
    if (!parse_number(v, x)) {
      error = quoted(v) + " is not a number";
      return false;
    }
    if (!(x >= lo && x <= hi)) {
      error = v + " is out of range [" + format_number(lo) + ", " + format_number(hi) + "]";
      return false;
    }
    target = x;
    return true;
  };
  return f;
}

Flag value(std::string name, std::string value_name, std::string meaning, int& target, int lo, int hi) {
  return integer_flag(std::move(name), std::move(value_name), std::move(meaning), target, lo, hi);
}

Flag value(std::string name, std::string value_name, std::string meaning, std::uint32_t& target, std::uint32_t lo,
           std::uint32_t hi) {
  return integer_flag(std::move(name), std::move(value_name), std::move(meaning), target, lo, hi);
}

Flag value(std::string name, std::string value_name, std::string meaning, std::uint64_t& target, std::uint64_t lo,
           std::uint64_t hi) {
  // Values above 2^63 are not needed by any flag; the range keeps the conversion exact.
  return integer_flag(std::move(name), std::move(value_name), std::move(meaning), target, (long long)lo,
                      (long long)std::min<std::uint64_t>(hi, std::uint64_t(INT64_MAX)));
}

Flag list(std::string name, std::string value_name, std::string meaning, std::vector<std::string>& target) {
  Flag f;
  f.name = std::move(name);
  f.value_name = std::move(value_name);
  f.meaning = std::move(meaning);
  f.default_text = "none";
  f.arity = Arity::Many;
  f.set = [&target](const std::string& v, std::string&) {
    target.push_back(v);
    return true;
  };
  return f;
}

Flag custom(std::string name, std::string value_name, std::string meaning, std::string default_text,
            std::function<bool(const std::string&, std::string&)> set, Arity arity) {
  Flag f;
  f.name = std::move(name);
  f.value_name = std::move(value_name);
  f.meaning = std::move(meaning);
  f.default_text = std::move(default_text);
  f.arity = arity;
  f.set = std::move(set);
  return f;
}

Flag required(Flag f) {
  f.required = true;
  f.default_text = "required";
  return f;
}

bool wants_help(int argc, char** argv) {
  for (int i = 0; i < argc; ++i)
    if (!std::strcmp(argv[i], "--help") || !std::strcmp(argv[i], "-h")) return true;
  return false;
}

bool parse(const Command& c, int argc, char** argv, std::string& error) {
  std::vector<bool> seen(c.flags.size(), false);
  int positionals = 0;
  const auto fail = [&](const std::string& what) {
    error = c.name + ": " + what;
    return false;
  };
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.size() > 1 && a[0] == '-' && !(a.size() > 1 && (std::isdigit((unsigned char)a[1]) || a[1] == '.'))) {
      std::size_t k = 0;
      while (k < c.flags.size() && c.flags[k].name != a) ++k;
      if (k == c.flags.size()) return fail("unknown option " + a + " (see --help)");
      const Flag& f = c.flags[k];
      seen[k] = true;
      std::string why;
      if (f.arity == Arity::None) {
        if (!f.set("", why)) return fail(a + ": " + why);
        continue;
      }
      if (i + 1 >= argc) return fail("missing " + (f.value_name.empty() ? std::string("value") : f.value_name) + " after " + a);
      int values = 0;
      do {
        const std::string v = argv[++i];
        if (!f.set(v, why)) return fail(a + ": " + why);
        ++values;
      } while (f.arity == Arity::Many && i + 1 < argc && argv[i + 1][0] != '-');
      (void)values;
      continue;
    }
    if (!c.positional || (c.max_positionals >= 0 && positionals >= c.max_positionals))
      return fail("unexpected argument " + a + " (see --help)");
    std::string why;
    if (!c.positional(a, why)) return fail(why);
    ++positionals;
  }
  for (std::size_t k = 0; k < c.flags.size(); ++k)
    if (c.flags[k].required && !seen[k]) return fail("needs " + c.flags[k].name + " " + c.flags[k].value_name);
  if (positionals < c.min_positionals) return fail("needs " + c.positionals);
  return true;
}

int usage_error(const std::string& error, const Command* c, const std::string& program) {
  std::string out = error;
  out += "\n\n";
  if (c) {
    out += help(*c);
  } else {
    out += "usage: ";
    out += program;
    out += " COMMAND [options]; ";
    out += program;
    out += " --help lists the commands and their options\n";
  }
  std::fputs(out.c_str(), stderr);
  return 2;
}

namespace {

std::string flag_lines(const Command& c) {
  std::size_t width = 0;
  std::vector<std::string> heads;
  for (const Flag& f : c.flags) {
    std::string h = "  " + f.name;
    if (!f.value_name.empty()) h += " " + f.value_name + (f.arity == Arity::Many ? "..." : "");
    width = std::max(width, h.size());
    heads.push_back(std::move(h));
  }
  width = std::min<std::size_t>(width + 2, 30);
  std::string out;
  for (std::size_t k = 0; k < c.flags.size(); ++k) {
    std::string line = heads[k];
    line += line.size() < width ? std::string(width - line.size(), ' ') : std::string("  ");
    const Flag& f = c.flags[k];
    line += f.meaning + (f.required ? " (required)" : " (default: " + f.default_text + ")");
    out += line + "\n";
  }
  return out;
}

std::string usage_line(const Command& c) {
  std::string u = "usage: " + c.name;
  for (const Flag& f : c.flags)
    if (f.required) u += " " + f.name + " " + f.value_name;
  if (!c.flags.empty()) u += " [options]";
  if (!c.positionals.empty()) u += " " + c.positionals;
  return u + "\n";
}

}  // namespace

std::string help(const Command& c) {
  std::string out = usage_line(c);
  if (!c.summary.empty()) out += c.summary + (c.summary.back() == '\n' ? "" : "\n");
  if (!c.flags.empty()) out += "options:\n" + flag_lines(c);
  return out;
}

std::string help(const std::string& program, const std::string& summary, const std::vector<const Command*>& commands) {
  std::string out = "usage: " + program + " COMMAND [options]   (" + program + " COMMAND --help: one command)\n";
  if (!summary.empty()) out += summary + (summary.back() == '\n' ? "" : "\n");
  for (const Command* c : commands) {
    out += '\n';
    out += help(*c);
  }
  return out;
}

namespace {

const char* guarded_program = "dub4";

void report_exception(std::exception_ptr e) {
  try {
    if (e) std::rethrow_exception(e);
    std::fprintf(stderr, "%s: error: terminated without an exception\n", guarded_program);
  } catch (const std::exception& x) {
    std::fprintf(stderr, "%s: error: %s\n", guarded_program, x.what());
  } catch (...) {
    std::fprintf(stderr, "%s: error: an exception of unknown type\n", guarded_program);
  }
}

[[noreturn]] void on_terminate() {
  report_exception(std::current_exception());
  std::fflush(stderr);
  std::_Exit(kUncaughtExitStatus);
}

}  // namespace

int guarded_main(const char* program, int argc, char** argv, int (*body)(int, char**)) {
  guarded_program = program;
  std::set_terminate(on_terminate);
  try {
    return body(argc, argv);
  } catch (...) {
    report_exception(std::current_exception());
    std::fflush(stdout);
    return kUncaughtExitStatus;
  }
}

}  // namespace dub4::cli
