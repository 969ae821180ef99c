// Every program a user runs documents every flag it accepts: `--help` lists each flag on one line with
// its meaning and its default (or "required"). The flags come from one table per command
// (firmware/config/cli_flags.h) that also drives the parser; this test guards the other way in:
// any flag literal in a program's parsing sources ("--name" in quotes) must be in its --help, so a
// flag parsed by hand beside the table shows up here. README's tool synopses are checked too.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace {

struct Tool {
  const char* name;
  const char* binary;
  std::vector<std::string> commands;  // subcommands with their own --help ("" for none)
  std::vector<std::string> sources;   // where its flags are parsed, relative to the source tree
};

const std::vector<Tool>& tools() {
  static const std::vector<Tool> t = {
      {"dub4-sim", DUB4_SIM_TOOL, {"conditions", "render", "contact-sheet", "network"}, {"tools/sim_main.cpp"}},
      {"dub4-import", DUB4_IMPORT_TOOL, {"kitti", "euroc"}, {"tools/import_main.cpp"}},
      {"dub4-vo", DUB4_VO_TOOL, {""}, {"tools/vo_main.cpp"}},
      {"dub4-map", DUB4_MAP_TOOL, {"build", "export", "info", "verify", "merge", "vocab", "ingest", "close", "dump", "regions"}, {"tools/map_main.cpp"}},
      {"dub4-eval", DUB4_EVAL_TOOL, {""}, {"tools/eval/eval_main.cpp"}},
      {"dub4-place", DUB4_PLACE_TOOL, {"eval", "export"}, {"tools/place/place_main.cpp"}},
      {"dub4", DUB4_POD_TOOL, {"run", "demo", "bench"},
       {"firmware/main.cpp", "firmware/demo_command.cpp", "firmware/bench_command.cpp", "firmware/pod/run_pod.cpp"}},
  };
  return t;
}

int run(const std::string& cmd, std::string& out) {
  out.clear();
  std::FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return -1;
  char buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) out.append(buf, n);
  const int st = pclose(p);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

std::string read_file(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// The flag lines of a help text: "  --name [VALUE]   meaning (default: X)" -> name -> the line.
std::map<std::string, std::string> flag_lines(const std::string& help) {
  std::map<std::string, std::string> out;
  std::istringstream in(help);
  static const std::regex line(R"(^  (--[a-z][a-z0-9-]*)\b.*$)");
  for (std::string l; std::getline(in, l);) {
    std::smatch m;
    if (std::regex_match(l, m, line)) out[m[1]] = l;
  }
  return out;
}

TEST(ToolHelp, EveryFlagHasOneLineWithItsMeaningAndDefault) {
  static const std::regex documented(R"(^  --[a-z][a-z0-9-]*( \S+)?\s+\S.*\S \((default: \S.*|required)\)$)");
  for (const Tool& t : tools()) {
    std::string all;
    ASSERT_EQ(run(std::string(t.binary) + " --help", all), 0) << t.name << ":\n" << all;
    const auto all_flags = flag_lines(all);
    for (const auto& [name, l] : all_flags) EXPECT_TRUE(std::regex_match(l, documented)) << t.name << ": " << l;
    std::set<std::string> union_of_commands;
    for (const std::string& c : t.commands) {
      std::string one;
      const std::string cmd = std::string(t.binary) + (c.empty() ? "" : " " + c) + " --help";
      ASSERT_EQ(run(cmd, one), 0) << cmd << ":\n" << one;
      EXPECT_NE(one.find("usage: " + std::string(t.name) + (c.empty() ? "" : " " + c)), std::string::npos) << cmd << ":\n" << one;
      EXPECT_NE(all.find(one), std::string::npos) << t.name << " --help lacks what " << cmd << " prints:\n" << one;
      for (const auto& [name, l] : flag_lines(one)) union_of_commands.insert(name);
    }
    for (const auto& [name, l] : all_flags) EXPECT_TRUE(union_of_commands.count(name)) << t.name << ": " << name;
  }
}

TEST(ToolHelp, EveryFlagInTheParsingSourcesIsInTheHelp) {
  static const std::regex literal("\"(--[a-z][a-z0-9-]*)\"");
  int literals = 0;
  for (const Tool& t : tools()) {
    std::string help;
    ASSERT_EQ(run(std::string(t.binary) + " --help", help), 0) << t.name;
    const auto flags = flag_lines(help);
    for (const std::string& src : t.sources) {
      const std::string text = read_file(std::string(DUB4_SOURCE_DIR) + "/" + src);
      ASSERT_FALSE(text.empty()) << src;
      for (std::sregex_iterator it(text.begin(), text.end(), literal), end; it != end; ++it) {
        const std::string flag = (*it)[1];
        if (flag == "--help") continue;  // every program's, handled before the tables
        ++literals;
        EXPECT_TRUE(flags.count(flag)) << src << " parses " << flag << ", which `" << t.name << " --help` does not list";
      }
    }
  }
  EXPECT_GT(literals, 40);  // the tables' flags are literals in these sources
}

TEST(ToolHelp, ReadmeSynopsesUseOnlyFlagsTheToolsDocument) {
  const std::string readme = read_file(std::string(DUB4_SOURCE_DIR) + "/README.md");
  const auto at = readme.find("## Tools");
  ASSERT_NE(at, std::string::npos);
  const auto open = readme.find("```", at), close = readme.find("```", open + 3);
  ASSERT_NE(close, std::string::npos);
  std::istringstream block(readme.substr(open + 3, close - open - 3));
  std::map<std::string, std::map<std::string, std::string>> helps;
  for (const Tool& t : tools()) {
    std::string help;
    ASSERT_EQ(run(std::string(t.binary) + " --help", help), 0);
    helps[t.name] = flag_lines(help);
  }
  static const std::regex flag(R"((^|[\s\[|])(--[a-z][a-z0-9-]*))");
  std::string tool;
  int checked = 0;
  for (std::string l; std::getline(block, l);) {
    std::istringstream words(l);
    std::string first;
    words >> first;
    if (helps.count(first)) tool = first;  // a continuation line keeps the tool of the line before
    if (tool.empty()) continue;
    for (std::sregex_iterator it(l.begin(), l.end(), flag), end; it != end; ++it) {
      ++checked;
      EXPECT_TRUE(helps[tool].count((*it)[2])) << "README: " << tool << " " << (*it)[2] << " is not in its --help";
    }
  }
  EXPECT_GT(checked, 20);
}

}  // namespace
