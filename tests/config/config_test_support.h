#pragma once
// Shared by the config tests: a scratch directory per test, and configs with every parameter moved
// off its default (so a load or a default that does nothing cannot pass for one that works).
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "firmware/config/param_table.h"

namespace dub4::config::test {

class ScratchDir {
 public:
  ScratchDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = std::filesystem::temp_directory_path() /
           ("dub4_config_" + std::to_string(::getpid()) + "_" + info->test_suite_name() + "_" + info->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  ~ScratchDir() { std::filesystem::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::string write(const std::string& name, const std::string& text) const {
    std::ofstream(path(name), std::ios::binary) << text;
    return path(name);
  }

 private:
  std::filesystem::path dir_;
};

// A value for p other than `avoid`'s, accepted by the table: a range end, the other bool or enum
// value, or a string of the parameter's form.
inline std::string other_value(const Param& p, const PodConfig& avoid) {
  const std::string current = format_value(p, avoid), type = param_type(p);
  std::vector<std::string> tries;
  if (type == "bool") tries = {"true", "false"};
  else if (type == "enum") tries = {"path", "distance", "box", "binomial", "wall", "virtual"};
  else if (type == "string") tries = {"log:/tmp/a \"b\" \\c", "candump:/tmp/can.log", "/tmp/x y/m\\a\"p"};
  else if (type == "double" || type == "float")
    tries = {format_value(p, avoid) == "0" ? "1" : std::to_string(p.range.lo + (p.range.hi - p.range.lo) / 3)};
  else tries = {std::to_string((long long)p.range.hi), std::to_string((long long)p.range.lo)};
  for (const std::string& t : tries) {
    PodConfig probe = avoid;
    std::string error;
    if (set_from_text(p, t, probe, error) && format_value(p, probe) != current) return t;
  }
  ADD_FAILURE() << p.name << ": no other value found";
  return current;
}

// Every parameter off its default.
inline PodConfig scrambled() {
  PodConfig c;
  const PodConfig defaults;
  for (const Param& p : pod_params()) {
    std::string error;
    EXPECT_TRUE(set_from_text(p, other_value(p, defaults), c, error)) << error;
  }
  return c;
}

// Differences between two configs, parameter by parameter ("name: a != b").
inline std::string differences(const PodConfig& a, const PodConfig& b) {
  std::string out;
  for (const Param& p : pod_params())
    if (format_value(p, a) != format_value(p, b))
      out += std::string(p.name) + ": " + format_value(p, a) + " != " + format_value(p, b) + "\n";
  return out;
}

}  // namespace dub4::config::test
