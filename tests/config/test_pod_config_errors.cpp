// Every way a config file or an override can be wrong gives an error that names the file, the key and
// what is allowed, and leaves the config as it was.
#include <gtest/gtest.h>

#include <chrono>

#include "config_test_support.h"
#include "firmware/config/pod_config.h"

namespace dub4::config {
namespace {

using test::differences;
using test::ScratchDir;
using test::scrambled;

struct BadFile {
  const char* what;
  const char* body;                   // after the YAML header
  std::vector<const char*> mentions;  // the error must contain each
};

std::ostream& operator<<(std::ostream& os, const BadFile& b) { return os << b.what; }

class BadConfigFile : public ::testing::TestWithParam<BadFile> {};

TEST_P(BadConfigFile, IsRefusedNamingTheProblem) {
  ScratchDir dir;
  const std::string path = dir.write("bad.yml", std::string("%YAML:1.0\n---\n") + GetParam().body);
  const PodConfig before = scrambled();
  PodConfig cfg = before;
  std::string error;
  EXPECT_FALSE(load_pod_config(path, cfg, error));
  EXPECT_NE(error.find(path), std::string::npos) << error;
  for (const char* m : GetParam().mentions)
    EXPECT_NE(error.find(m), std::string::npos) << "'" << m << "' not in: " << error;
  EXPECT_EQ(differences(cfg, before), "") << "a refused file changed the config";
}

INSTANTIATE_TEST_SUITE_P(
    Cases, BadConfigFile,
    ::testing::Values(
        BadFile{"unknown key", "localiser:\n  search_radius_m: 15\n  search_radius: 15\n",
                {"unknown key", "localiser.search_radius'"}},
        BadFile{"unknown section", "localizer:\n  search_radius_m: 15\n", {"unknown key", "'localizer'"}},
        BadFile{"section given a value", "vo: 3\n", {"'vo' must be a map"}},
        BadFile{"duplicate key", "vo:\n  fast:\n    threshold: 20\n    threshold: 21\n",
                {"line 6, column 5: duplicate key 'threshold'"}},
        BadFile{"duplicate key, dotted and nested", "vo.fast.threshold: 20\nvo:\n  fast:\n    threshold: 21\n",
                {"line 6: duplicate key 'vo.fast.threshold'"}},
        BadFile{"string for an integer", "vo:\n  fast:\n    threshold: abc\n",
                {"vo.fast.threshold", "expects an integer in [1, 254]", "string 'abc'"}},
        BadFile{"real for an integer", "vo:\n  fast:\n    threshold: 20.5\n",
                {"vo.fast.threshold", "an integer in [1, 254]", "20.5"}},
        BadFile{"bad bool", "pod:\n  mlockall: yes\n", {"pod.mlockall", "true or false", "'yes'"}},
        BadFile{"bad enum", "localiser:\n  policy: fastest\n", {"localiser.policy", "distance|path", "'fastest'"}},
        BadFile{"number for a string", "map:\n  path: 123\n", {"map.path", "expects a string", "quote it"}},
        BadFile{"map for a number", "localiser:\n  search_radius_m:\n    x: 1\n",
                {"localiser.search_radius_m", "got a map"}},
        BadFile{"integer out of range", "vo:\n  fast:\n    threshold: 300\n",
                {"vo.fast.threshold", "300 is out of range [1, 254]"}},
        BadFile{"real out of range", "localiser:\n  search_radius_m: -1\n",
                {"localiser.search_radius_m", "out of range (0, 1000]"}},
        BadFile{"not a number", "localiser:\n  search_radius_m: .nan\n", {"localiser.search_radius_m", "(0, 1000]"}},
        BadFile{"negative rate", "pod:\n  rate_hz: -16\n", {"pod.rate_hz", "0 or [1, 1000]"}},
        BadFile{"a rate whose period is 31 years", "pod:\n  rate_hz: 1e-9\n", {"pod.rate_hz", "0 or [1, 1000]"}},
        BadFile{"bad CAN spec", "pod:\n  can: \"usb:0\"\n", {"pod.can", "socketcan:IFACE, candump:FILE or none"}},
        BadFile{"integer beyond 32 bits", "localiser:\n  max_nodes: 4294967312\n",
                {"line 4: localiser.max_nodes: 4294967312 is out of range"}},
        BadFile{"octal-looking integer", "pod:\n  start_node: 010\n", {"line 4: pod.start_node: 010", "leading zero"}},
        BadFile{"bad indentation", "pod:\n  rate_hz: 16\n   status_rate_hz: [\n", {"malformed YAML", "line 5"}},
        BadFile{"a sequence, not a map", "- 1\n- 2\n", {"not a YAML map"}},
        BadFile{"header only", "", {"not a YAML map"}}));

TEST(BadConfigFile, MissingFileIsNamed) {
  PodConfig cfg;
  std::string error;
  EXPECT_FALSE(load_pod_config("/nonexistent/dub4/pod.yml", cfg, error));
  EXPECT_NE(error.find("/nonexistent/dub4/pod.yml: cannot open"), std::string::npos) << error;
}

TEST(BadConfigFile, EmptyFileAndMissingHeaderAreNamed) {
  ScratchDir dir;
  PodConfig cfg;
  std::string error;
  EXPECT_FALSE(load_pod_config(dir.write("empty.yml", ""), cfg, error));
  EXPECT_NE(error.find("empty file"), std::string::npos) << error;
  EXPECT_FALSE(load_pod_config(dir.write("plain.yml", "pod:\n  rate_hz: 16\n"), cfg, error));
  EXPECT_NE(error.find("first line must be %YAML:1.0"), std::string::npos) << error;
}

// Issue 14: inputs that made OpenCV's YAML reader throw std::length_error (SIGABRT), loop for ever or
// overflow the stack are refused at once, naming the file and the line; so is an oversized file.
TEST(BadConfigFile, Issue14YamlThatHungOrCrashedTheReaderIsRefused) {
  ScratchDir dir;
  const std::string cases[] = {
      "%YAML:1.\n a:d\n :",
      "%YAML:1.0\n a:d\n :",
      "%YAML:1.\n!!binary ., 15., 20., 25., 30., 35., 40. ]\n",
      "%YAML:1.0\n!!binary ., 15., 20., 25., 30., 35., 40. ]\n",
      "%YAML:1.0\n---\npod: " + std::string(40000, '[') + "\n",
      "%YAML:1.0\n---\n" + [] {
        std::string deep;
        for (int d = 0; d < 200; ++d) deep += std::string(std::size_t(d), ' ') + "pod:\n";
        return deep;
      }(),
  };
  const auto start = std::chrono::steady_clock::now();
  for (const std::string& text : cases) {
    const std::string path = dir.write("bad.yml", text);
    PodConfig cfg;
    std::string error;
    EXPECT_FALSE(load_pod_config(path, cfg, error)) << text.substr(0, 60);
    EXPECT_NE(error.find(path), std::string::npos) << error;
    EXPECT_TRUE(error.find("line ") != std::string::npos || error.find("not a YAML map") != std::string::npos) << error;
    EXPECT_FALSE(parse_pod_config_text(text, "mem", cfg, error));
    EXPECT_EQ(error.rfind("mem: ", 0), 0u) << error;
  }
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(60));  // native: 0.2 s; a hang never ends
  PodConfig cfg;
  std::string error;
  const std::string big = dir.write("big.yml", "%YAML:1.0\n---\n" + std::string(std::size_t(5) << 20, '#'));
  EXPECT_FALSE(load_pod_config(big, cfg, error));
  EXPECT_NE(error.find("larger than 4194304 bytes"), std::string::npos) << error;
  // Beyond 32 bits an int64 now reads exactly as written (OpenCV's reader wrapped it).
  ASSERT_TRUE(parse_pod_config_text("%YAML:1.0\n---\njournal:\n  max_file_bytes: 5000000000\n", "mem", cfg, error))
      << error;
  EXPECT_EQ(cfg.journal.capacity.max_file_bytes, 5'000'000'000);
}

TEST(Override, AppliesOneParameter) {
  PodConfig cfg;
  std::string error;
  ASSERT_TRUE(apply_override("localiser.search_radius_m=15", cfg, error)) << error;
  ASSERT_TRUE(apply_override("localiser.policy=distance", cfg, error)) << error;
  ASSERT_TRUE(apply_override("pod.mlockall=false", cfg, error)) << error;
  ASSERT_TRUE(apply_override("map.path=/maps/a=b c.dub4map", cfg, error)) << error;
  ASSERT_TRUE(apply_override("pool.first_round_estimate_us=5000", cfg, error)) << error;
  ASSERT_TRUE(apply_override("vo.ratio=0.7", cfg, error)) << error;
  ASSERT_TRUE(apply_override("journal.max_file_bytes=5e9", cfg, error)) << error;
  EXPECT_EQ(cfg.localiser.search_radius_m, 15);
  EXPECT_EQ(cfg.localiser.policy, RankingPolicy::Distance);
  EXPECT_FALSE(cfg.pod.mlockall);
  EXPECT_EQ(cfg.map.path, "/maps/a=b c.dub4map");  // only the first '=' separates
  EXPECT_EQ(cfg.pool.first_round_estimate, runtime::Micros(5000));
  EXPECT_EQ(cfg.vo.ratio, 0.7f);
  EXPECT_EQ(cfg.journal.capacity.max_file_bytes, 5'000'000'000);
}

TEST(Override, RefusesBadAssignmentsAndKeepsTheConfig) {
  const struct {
    const char* assignment;
    const char* mentions;
  } cases[] = {
      {"nonsense.key=1", "unknown parameter 'nonsense.key'"},
      {"localiser.search_radius_m", "expected NAME=VALUE"},
      {"=5", "unknown parameter ''"},
      {"vo.fast.threshold=abc", "vo.fast.threshold: 'abc' is not an integer in [1, 254]"},
      {"vo.fast.threshold=300", "vo.fast.threshold: 300 is out of range [1, 254]"},
      {"vo.fast.threshold= 20", "is not an integer"},
      {"vo.fast.threshold=20.0", "is not an integer"},
      {"localiser.search_radius_m=15m", "is not a number in (0, 1000]"},
      {"localiser.search_radius_m=inf", "out of range (0, 1000]"},
      {"localiser.policy=fastest", "is not one of distance|path"},
      {"pod.mlockall=1", "is not true or false"},
      {"pod.can=usb:0", "must be socketcan:IFACE, candump:FILE or none"},
      {"pod.camera=/dev/video0", "must be log:DIR"},
      {"journal.max_file_bytes=1.5", "is not an integer"},
      {"pool.threads=65", "out of range [1, 64]"},
      // Issue 14's run flags (--rate, --start-node are these parameters): none slips through as 0.
      {"pod.rate_hz=1e-9", "pod.rate_hz: 1e-9 is out of range 0 or [1, 1000]"},
      {"pod.rate_hz=inf", "pod.rate_hz: inf is out of range"},
      {"pod.rate_hz=nan", "pod.rate_hz: nan is out of range"},
      {"pod.start_node=4294967296", "pod.start_node: 4294967296 is out of range [-1, 2147483647]"},
      {"pod.start_node=nan", "pod.start_node: 'nan' is not an integer"},
      {"pod.start_node=0.5", "pod.start_node: '0.5' is not an integer"},
      {"pod.status_rate_hz=0", "pod.status_rate_hz: 0 is out of range (0, 1000]"},
  };
  for (const auto& c : cases) {
    PodConfig cfg;
    std::string error;
    EXPECT_FALSE(apply_override(c.assignment, cfg, error)) << c.assignment;
    EXPECT_NE(error.find(c.mentions), std::string::npos) << c.assignment << " -> " << error;
    EXPECT_EQ(differences(cfg, PodConfig{}), "") << c.assignment;
  }
}

}  // namespace
}  // namespace dub4::config
