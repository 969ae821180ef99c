#pragma once
// Command-line flags from one table per command: the same entries drive the parser and the --help
// text, so a flag cannot be accepted without being documented, and its documented default is the
// value the option starts from (formatted from the bound variable when the table is made).
// Used by every dub4 executable: the host tools and the dub4 command (whose `run` flags are
// aliases of the pod's parameter table, firmware/config/param_table.h). Standard library only;
// parsing happens once at start-up, never on the pod's frame path.
//
//   double length = 500; bool json = false;
//   cli::Command c{"dub4 demo", "", "renders, builds, evaluates and runs the pod", {
//       cli::value("--length", "M", "metres of the town to drive", length, 1, 1000),
//       cli::flag("--json", "one JSON object on stdout", json)}};
//   std::string error;
//   if (!cli::parse(c, argc, argv, error)) ...          // argv: what follows the command's name
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace dub4::cli {

enum class Arity {
  None,  // a switch: --json
  One,   // one value: --length 500
  Many,  // one or more values, up to the next flag: --log A B C
};

struct Flag {
  std::string name;          // "--length"
  std::string value_name;    // "METRES" ("" for a switch)
  std::string meaning;       // one line
  std::string default_text;  // "500", "off", "none"; "required" when the command cannot run without it
  Arity arity = Arity::One;
  bool required = false;
  // Applies one value (a switch gets ""). false with error set: the value is refused.
  std::function<bool(const std::string& value, std::string& error)> set;
};

struct Command {
  std::string name;         // "dub4-sim render"
  std::string positionals;  // "LOG..." for the usage line, "" when none
  std::string summary;      // what the command does (one or more lines, printed under the usage line)
  std::vector<Flag> flags;
  // Positional arguments in order (nullptr: none accepted); min/max counts (max < 0: no limit).
  std::function<bool(const std::string& value, std::string& error)> positional;
  int min_positionals = 0, max_positionals = 0;
};

// Bound flags. Numbers are parsed whole ("12x" is refused) and checked against [lo, hi].
Flag flag(std::string name, std::string meaning, bool& target);  // switch: sets target = true
Flag value(std::string name, std::string value_name, std::string meaning, std::string& target);
Flag value(std::string name, std::string value_name, std::string meaning, double& target, double lo, double hi);
Flag value(std::string name, std::string value_name, std::string meaning, int& target, int lo, int hi);
Flag value(std::string name, std::string value_name, std::string meaning, std::uint32_t& target, std::uint32_t lo,
           std::uint32_t hi);
Flag value(std::string name, std::string value_name, std::string meaning, std::uint64_t& target, std::uint64_t lo,
           std::uint64_t hi);
Flag list(std::string name, std::string value_name, std::string meaning, std::vector<std::string>& target);  // Arity::Many
// Anything else: the caller's setter and default text.
Flag custom(std::string name, std::string value_name, std::string meaning, std::string default_text,
            std::function<bool(const std::string&, std::string&)> set, Arity arity = Arity::One);
Flag required(Flag f);  // marks it required (default text "required")

// Strict number parsing (whole text, no trailing characters). Shared by the bound flags.
bool parse_number(const std::string& text, double& out);
bool parse_integer(const std::string& text, long long& out);
// Shortest text that reads back to v ("0.5", "1000", "1e-06").
std::string format_number(double v);

// argv[0..argc) are the arguments after the command's name. Applies every flag in order; checks
// required flags and positional counts. error: "dub4-sim render: --length: 'x' is not a number".
// "--help"/"-h" is not handled here: callers check wants_help first.
bool parse(const Command& c, int argc, char** argv, std::string& error);
bool wants_help(int argc, char** argv);
// A refused command line: the error, then the command's help (c) or where to find it (c null:
// "usage: PROGRAM COMMAND [options]; PROGRAM --help lists ..."), on stderr. Returns 2, the exit status.
int usage_error(const std::string& error, const Command* c, const std::string& program);

// Every dub4 executable's main (issue 14): runs body(argc, argv) and returns its exit status. An
// exception that escapes it (std::bad_alloc, std::length_error, cv::Exception, anything else) ends
// the program with "PROGRAM: error: WHAT" on stderr and status kUncaughtExitStatus; so does one that
// reaches std::terminate from another thread or a noexcept function. Never an abort (SIGABRT).
constexpr int kUncaughtExitStatus = 70;  // EX_SOFTWARE
int guarded_main(const char* program, int argc, char** argv, int (*body)(int, char**));

// "usage: NAME [flags] POSITIONALS", the summary, then one line per flag:
//   "  --length METRES      metres of the route to render (default: 1000)"
std::string help(const Command& c);
// Several commands of one program, each with its flags.
std::string help(const std::string& program, const std::string& summary, const std::vector<const Command*>& commands);

}  // namespace dub4::cli
