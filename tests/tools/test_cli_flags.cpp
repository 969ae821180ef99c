// The flag table (firmware/config/cli_flags.h): one table drives the parser and --help.
#include <gtest/gtest.h>

#include <new>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "firmware/config/cli_flags.h"

namespace dub4 {
namespace {

struct Args {
  explicit Args(std::vector<std::string> a) : s(std::move(a)) {
    for (auto& x : s) p.push_back(x.data());
  }
  int argc() const { return int(p.size()); }
  char** argv() { return p.data(); }
  std::vector<std::string> s;
  std::vector<char*> p;
};

struct Opts {
  double length = 500;
  int n = 3;
  std::string out;
  bool json = false;
  std::vector<std::string> logs, positionals;
};

cli::Command table(Opts& o) {
  cli::Command c{"prog cmd",
                 "FILE...",
                 "does a thing",
                 {cli::value("--length", "M", "metres to drive", o.length, 1, 1000),
                  cli::value("--n", "N", "how many", o.n, 1, 16),
                  cli::required(cli::value("--out", "DIR", "where to write", o.out)),
                  cli::flag("--json", "one JSON object", o.json),
                  cli::list("--log", "LOG", "logs", o.logs)},
                 [&o](const std::string& v, std::string&) {
                   o.positionals.push_back(v);
                   return true;
                 },
                 1,
                 -1};
  return c;
}

TEST(CliFlags, ParsesEveryKindInOrder) {
  Opts o;
  const cli::Command c = table(o);
  Args a({"a.db", "--length", "250.5", "--json", "--log", "x", "y", "--out", "d", "b.db", "--n", "4"});
  std::string error;
  ASSERT_TRUE(cli::parse(c, a.argc(), a.argv(), error)) << error;
  EXPECT_DOUBLE_EQ(o.length, 250.5);
  EXPECT_EQ(o.n, 4);
  EXPECT_EQ(o.out, "d");
  EXPECT_TRUE(o.json);
  EXPECT_EQ(o.logs, (std::vector<std::string>{"x", "y"}));
  EXPECT_EQ(o.positionals, (std::vector<std::string>{"a.db", "b.db"}));
}

TEST(CliFlags, RefusesWhatTheTableDoesNotAllowNamingTheFlag) {
  const auto fails = [](std::vector<std::string> args, const std::string& needle) {
    Opts o;
    const cli::Command c = table(o);
    Args a(std::move(args));
    std::string error;
    const bool ok = cli::parse(c, a.argc(), a.argv(), error);
    EXPECT_FALSE(ok);
    EXPECT_NE(error.find(needle), std::string::npos) << error;
    EXPECT_EQ(error.rfind("prog cmd: ", 0), 0u) << error;
  };
  fails({"f", "--out", "d", "--bogus"}, "unknown option --bogus");
  fails({"f", "--out", "d", "--length", "12x"}, "--length: '12x' is not a number");
  fails({"f", "--out", "d", "--length", "0"}, "--length: 0 is out of range [1, 1000]");
  fails({"f", "--out", "d", "--n", "2.5"}, "--n: '2.5' is not an integer");
  fails({"f", "--out", "d", "--n"}, "missing N after --n");
  fails({"f"}, "needs --out DIR");
  fails({"--out", "d"}, "needs FILE...");
}

TEST(CliFlags, HelpListsEveryFlagWithItsMeaningAndTheBoundDefault) {
  Opts o;
  o.length = 250;  // the default shown is the bound variable's value when the table is made
  const std::string h = cli::help(table(o));
  EXPECT_EQ(h.rfind("usage: prog cmd --out DIR [options] FILE...\ndoes a thing\n", 0), 0u) << h;
  for (const char* line : {"  --length M  ", "metres to drive (default: 250)\n", "  --n N ", "how many (default: 3)\n",
                           "where to write (required)\n", "one JSON object (default: off)\n", "  --log LOG... ",
                           "logs (default: none)\n"})
    EXPECT_NE(h.find(line), std::string::npos) << line << "\n" << h;
  Opts p;
  const cli::Command c = table(p);
  const cli::Command* both[] = {&c, &c};
  const std::string all = cli::help("prog", "two of them", {both[0], both[1]});
  EXPECT_EQ(all.rfind("usage: prog COMMAND [options]", 0), 0u);
}

TEST(CliFlags, NumbersAreParsedWholeAndFormattedShortest) {
  double d = 0;
  long long n = 0;
  EXPECT_TRUE(cli::parse_number("1e-3", d));
  EXPECT_DOUBLE_EQ(d, 1e-3);
  EXPECT_FALSE(cli::parse_number("", d));
  EXPECT_FALSE(cli::parse_number("nan", d));
  EXPECT_FALSE(cli::parse_number("3 ", d));
  EXPECT_TRUE(cli::parse_integer("-7", n));
  EXPECT_EQ(n, -7);
  EXPECT_FALSE(cli::parse_integer("7.0", n));
  EXPECT_EQ(cli::format_number(0.1), "0.1");
  EXPECT_EQ(cli::format_number(1000), "1000");
  EXPECT_EQ(cli::format_number(1.0 / 16), "0.0625");
}

}  // namespace
}  // namespace dub4

namespace dub4 {
namespace {

// Issue 14: an exception escaping a tool's main (std::length_error from a parser, bad_alloc, anything)
// was an abort (SIGABRT); through guarded_main it is "PROGRAM: error: WHAT" and status 70.
int throws_length_error(int, char**) { throw std::length_error("basic_string::_M_create"); }
int throws_bad_alloc(int, char**) { throw std::bad_alloc(); }
int throws_int(int, char**) { throw 42; }
int returns_three(int, char**) { return 3; }
int throws_in_a_thread(int, char**) {
  std::thread t([] { throw std::runtime_error("from a worker"); });
  t.join();
  return 0;
}

TEST(GuardedMain, Issue14AnyExceptionIsAnErrorAndStatus70NotAnAbort) {
  EXPECT_EQ(cli::guarded_main("tool", 0, nullptr, returns_three), 3);
  testing::internal::CaptureStderr();
  EXPECT_EQ(cli::guarded_main("dub4-vo", 0, nullptr, throws_length_error), cli::kUncaughtExitStatus);
  EXPECT_EQ(cli::guarded_main("dub4-map", 0, nullptr, throws_bad_alloc), 70);
  EXPECT_EQ(cli::guarded_main("dub4", 0, nullptr, throws_int), 70);
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_NE(err.find("dub4-vo: error: basic_string::_M_create"), std::string::npos) << err;
  EXPECT_NE(err.find("dub4-map: error: std::bad_alloc"), std::string::npos) << err;
  EXPECT_NE(err.find("dub4: error: an exception of unknown type"), std::string::npos) << err;
}

TEST(GuardedMainDeathTest, Issue14AnExceptionInAnotherThreadExits70) {
  EXPECT_EXIT(cli::guarded_main("dub4", 0, nullptr, throws_in_a_thread), testing::ExitedWithCode(70),
              "dub4: error: from a worker");
}

}  // namespace
}  // namespace dub4
