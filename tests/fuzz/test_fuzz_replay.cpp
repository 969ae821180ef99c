// The fuzz targets' inputs through the normal (gcc) suite: every seed of fuzz/corpus/<target>/ must be
// accepted by its target's body (so the fuzzer starts from inputs that reach past the first checks),
// and every file of tests/fuzz/crashes/<target>/ (an input that once crashed, hung or tripped a
// sanitizer) must now be refused with a message: a clean error, not a crash. The bodies are the
// libFuzzer programs' own (fuzz/fuzz_targets.h), so the replay goes through the same entry points.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <string>
#include <vector>

#include "fuzz/fuzz_targets.h"

namespace {

namespace fs = std::filesystem;

std::vector<std::string> target_names() {
  std::size_t n = 0;
  const dub4::fuzz::Target* t = dub4::fuzz::targets(n);
  std::vector<std::string> names;
  for (std::size_t i = 0; i < n; ++i) names.push_back(t[i].name);
  return names;
}

std::vector<fs::path> files_in(const fs::path& dir) {
  std::vector<fs::path> out;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && !e.path().filename().string().starts_with(".")) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<std::uint8_t> read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::vector<std::uint8_t>(std::istreambuf_iterator<char>(in), {});
}

const fs::path kCorpus = fs::path(DUB4_SOURCE_DIR) / "fuzz" / "corpus";
const fs::path kCrashes = fs::path(DUB4_SOURCE_DIR) / "tests" / "fuzz" / "crashes";

class FuzzReplay : public ::testing::TestWithParam<std::string> {};

TEST_P(FuzzReplay, EverySeedIsAccepted) {
  const dub4::fuzz::Target* t = dub4::fuzz::find_target(GetParam());
  ASSERT_NE(t, nullptr);
  const std::vector<fs::path> seeds = files_in(kCorpus / GetParam());
  ASSERT_FALSE(seeds.empty()) << "no seeds in " << (kCorpus / GetParam());
  for (const fs::path& p : seeds) {
    const std::vector<std::uint8_t> bytes = read_bytes(p);
    EXPECT_LE(bytes.size(), 16u << 10) << p << ": seeds stay small";
    const dub4::fuzz::Outcome o = t->run(bytes.data(), bytes.size());
    EXPECT_TRUE(o.accepted) << p << ": " << o.message;
  }
}

TEST_P(FuzzReplay, EveryCrashFileIsRefusedCleanly) {
  const dub4::fuzz::Target* t = dub4::fuzz::find_target(GetParam());
  ASSERT_NE(t, nullptr);
  for (const fs::path& p : files_in(kCrashes / GetParam())) {
    const std::vector<std::uint8_t> bytes = read_bytes(p);
    const dub4::fuzz::Outcome o = t->run(bytes.data(), bytes.size());
    EXPECT_FALSE(o.accepted) << p << " was accepted";
    EXPECT_FALSE(o.message.empty()) << p << " was refused without a message";
  }
}

INSTANTIATE_TEST_SUITE_P(Targets, FuzzReplay, ::testing::ValuesIn(target_names()),
                         [](const ::testing::TestParamInfo<std::string>& i) { return i.param; });

// A crash directory must name a target, or its files would never be replayed.
TEST(FuzzReplayLayout, EveryCrashDirectoryNamesATarget) {
  const std::vector<std::string> names = target_names();
  const std::set<std::string> known(names.begin(), names.end());
  std::error_code ec;
  if (!fs::is_directory(kCrashes, ec)) return;
  for (const auto& e : fs::directory_iterator(kCrashes))
    if (e.is_directory()) {
      EXPECT_TRUE(known.count(e.path().filename().string())) << e.path();
    }
  for (const auto& e : fs::directory_iterator(kCorpus))
    if (e.is_directory()) {
      EXPECT_TRUE(known.count(e.path().filename().string())) << e.path();
    }
}

}  // namespace
