// Also: a low status rate does not delay the pod's exit.
// Issue 14: `dub4 run` with a configuration or calibration it refuses (YAML that hung, aborted or
// crashed OpenCV's reader; a value out of range) exits non-zero with the reason, quickly, and while it
// does the pod still publishes its heartbeat on the configured CAN backend: DUB4_Status in FAULT and
// DUB4_StatusExt with FaultConfigRefused (and FaultCalibrationError for a refused calib.yml).
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

#include "firmware/can/dub4_messages.h"
#include "hal/can/candump_reader.h"
#include "tests/hal/log_test_util.h"

namespace dub4 {
namespace {

namespace fs = std::filesystem;

struct Scratch {
  fs::path dir = fs::temp_directory_path() / ("dub4_refused_" + std::to_string(::getpid()) + "_" +
                                              ::testing::UnitTest::GetInstance()->current_test_info()->name());
  Scratch() { fs::create_directories(dir); }
  ~Scratch() { fs::remove_all(dir); }
  std::string write(const std::string& name, const std::string& text) const {
    const fs::path p = dir / name;
    fs::create_directories(p.parent_path());
    std::ofstream(p, std::ios::binary) << text;
    return p.string();
  }
  std::string path(const std::string& name) const { return (dir / name).string(); }
};

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct PodRun {
  int rc = -1;
  std::string err;
  double seconds = 0;
};

PodRun run_pod(const Scratch& s, const std::string& args) {
  const std::string err = s.path("stderr.txt");
  const auto start = std::chrono::steady_clock::now();
  const int status = std::system(("timeout 20 '" DUB4_POD_TOOL "' run " + args + " >/dev/null 2>'" + err + "'").c_str());
  PodRun r;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.err = read_file(err);
  return r;
}

struct Heartbeats {
  int status = 0, fault = 0, refused = 0, calibration = 0;
};

Heartbeats heartbeats(const std::string& candump) {
  Heartbeats h;
  hal::CandumpReader reader;
  EXPECT_TRUE(reader.open(candump).ok) << candump;
  hal::CanFrame f;
  while (reader.receive(f, std::chrono::microseconds(0)) == hal::CanError::ok) {
    can::StatusMessage s;
    std::uint8_t counter = 0;
    if (can::decode_status(f, s, counter) == can::DecodeResult::ok) {
      ++h.status;
      h.fault += s.state == can::PodState::fault;
      h.calibration += (s.faults & can::kFaultCalibrationError) != 0;
    } else if (can::decode_status_ext(f, s, counter) == can::DecodeResult::ok) {
      h.refused += s.config_refused;
    } else {
      ADD_FAILURE() << "a frame that is no heartbeat: id " << f.id;
    }
  }
  return h;
}

const std::string kCases[] = {
    "%YAML:1.\n a:d\n :",                                       // OpenCV: std::length_error, SIGABRT
    "%YAML:1.\n!!binary ., 15., 20., 25., 30., 35., 40. ]\n",   // OpenCV: an endless loop
    "%YAML:1.0\n---\npod: " + std::string(40000, '[') + "\n",  // OpenCV: stack overflow, SIGSEGV
    "%YAML:1.0\n---\npod:\n  rate_hz: 1e-9\n",                  // a frame period of 31 years
};

TEST(RefusedConfig, Issue14BadPodYmlExitsWithTheReasonAndSendsFaultStatus) {
  for (const std::string& text : kCases) {
    Scratch s;
    const std::string config = s.write("pod.yml", text), candump = s.path("can.log");
    const PodRun r = run_pod(s, "--config '" + config + "' --can candump:'" + candump +
                                 "' --set pod.status_rate_hz=50 --linger 0.1 --map m.dub4map --camera log:none");
    EXPECT_EQ(r.rc, 5) << text.substr(0, 40) << "\n" << r.err;
    EXPECT_NE(r.err.find("configuration refused: " + config), std::string::npos) << r.err;
    EXPECT_LT(r.seconds, 5);
    const Heartbeats h = heartbeats(candump);
    EXPECT_GE(h.status, 2) << "50 Hz for 0.1 s";
    EXPECT_EQ(h.fault, h.status);
    EXPECT_EQ(h.refused, h.status);
    EXPECT_EQ(h.calibration, 0);
  }
}

TEST(RefusedConfig, Issue14FlagOutOfRangeSendsOneFaultHeartbeatAtLeast) {
  Scratch s;
  const std::string candump = s.path("can.log");
  const PodRun r = run_pod(s, "--can candump:'" + candump + "' --rate 1e-9 --map m.dub4map --camera log:none");
  EXPECT_EQ(r.rc, 5) << r.err;
  EXPECT_NE(r.err.find("pod.rate_hz"), std::string::npos) << r.err;
  const Heartbeats h = heartbeats(candump);
  EXPECT_GE(h.status, 1);
  EXPECT_EQ(h.refused, h.status);
  // A refused --set still leaves the bus the command line named.
  const PodRun r2 = run_pod(s, "--can candump:'" + candump + "' --set vo.fast.threshold=999 --map m --camera log:none");
  EXPECT_EQ(r2.rc, 5) << r2.err;
  EXPECT_NE(r2.err.find("vo.fast.threshold: 999 is out of range"), std::string::npos) << r2.err;
  EXPECT_GE(heartbeats(candump).refused, 1);
}

TEST(RefusedConfig, Issue14BadCalibrationSendsFaultStatusWithTheCalibrationFlag) {
  for (const std::string& text : kCases) {
    Scratch s;
    s.write("log/calib.yml", text);
    const std::string candump = s.path("can.log");
    const PodRun r = run_pod(s, "--can candump:'" + candump + "' --set pod.status_rate_hz=50 --linger 0.1 --map m.dub4map"
                             " --camera log:'" + s.path("log") + "'");
    EXPECT_EQ(r.rc, 1) << r.err;
    EXPECT_NE(r.err.find("calib.yml"), std::string::npos) << r.err;
    EXPECT_LT(r.seconds, 5);
    const Heartbeats h = heartbeats(candump);
    EXPECT_GE(h.status, 2);
    EXPECT_EQ(h.fault, h.status);
    EXPECT_EQ(h.calibration, h.status);
    EXPECT_EQ(h.refused, h.status);
  }
}

// Issue 14: the heartbeat waited out its whole period before the pod could exit (1000 s at 0.001 Hz).
// A 3-frame log with no usable map: the pod runs in FAULT, publishing status, and must exit at once.
TEST(PromptExit, Issue14ALowStatusRateDoesNotDelayExit) {
  Scratch s;
  test::write_test_log(s.path("log"), 3, 3, false);
  const std::string candump = s.path("can.log");
  const PodRun r = run_pod(s, "--can candump:'" + candump + "' --set pod.status_rate_hz=0.001 --rate 0 --no-mlock"
                           " --map '" + s.path("missing.dub4map") + "' --camera log:'" + s.path("log") + "'");
  EXPECT_EQ(r.rc, 3) << "the map fault: " << r.err;
  EXPECT_LT(r.seconds, 5) << "the pod waited for its heartbeat";
  EXPECT_GE(heartbeats(candump).status, 1) << "at least the one sent as the pod stops";
}

// Issue 14: a 6 GB map cache passed validation and ended in an uncaught std::bad_alloc at init.
// Against the memory ceiling it is refused before anything is allocated, with the figures.
TEST(MemoryCeiling, Issue14A6GbMapCacheIsRefusedByValidation) {
  Scratch s;
  test::write_test_log(s.path("log"), 1, 3, false);
  const std::string candump = s.path("can.log");
  const PodRun r = run_pod(s, "--can candump:'" + candump + "' --set map.cache_nodes=25000 --no-mlock --map m.dub4map"
                           " --camera log:'" + s.path("log") + "'");
  EXPECT_EQ(r.rc, 5) << r.err;
  EXPECT_NE(r.err.find("pod.memory_ceiling_mb: the capacities need"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("more than the ceiling of 512 MiB: map cache 65"), std::string::npos) << r.err;
  EXPECT_GE(heartbeats(candump).refused, 1);
}

// With the ceiling raised past what the system has, the allocation at init fails: a named error with
// the figure and the FAULT heartbeat, never an abort. (Address space limited with ulimit -v, which
// the sanitizers' shadow memory does not survive: skipped under them.)
TEST(MemoryCeiling, Issue14AnAllocationThatFailsAtInitIsANamedError) {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  GTEST_SKIP() << "ulimit -v and sanitizer shadow memory do not mix";
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
  GTEST_SKIP() << "ulimit -v and sanitizer shadow memory do not mix";
#endif
#endif
  Scratch s;
  test::write_test_log(s.path("log"), 1, 3, false);
  const std::string candump = s.path("can.log"), err = s.path("stderr.txt");
  const std::string cmd = "ulimit -v 1000000; exec '" DUB4_POD_TOOL "' run --can candump:'" + candump +
                          "' --set map.cache_nodes=25000 --set pod.memory_ceiling_mb=1048576 --no-mlock"
                          " --map m.dub4map --camera log:'" + s.path("log") + "' 2>'" + err + "'";
  const int status = std::system(("timeout 20 sh -c \"" + cmd + "\"").c_str());
  ASSERT_TRUE(WIFEXITED(status)) << "killed by a signal";
  EXPECT_EQ(WEXITSTATUS(status), 1);
  const std::string text = read_file(err);
  EXPECT_NE(text.find("out of memory at init allocating the frame pipeline (map cache, localiser, VO, cues) (65"),
            std::string::npos)
      << text;
  const Heartbeats h = heartbeats(candump);
  EXPECT_GE(h.status, 1);
  EXPECT_EQ(h.refused, h.status);
}

// Issue 14: the same YAML as a log's calib.yml or meta.yml hung dub4-vo and dub4-map build. Each
// now ends at once with the file and the line.
TEST(HostTools, Issue14DubVoAndMapBuildRefuseTheYamlThatHungThem) {
  for (const char* file : {"calib.yml", "meta.yml"}) {
    for (const std::string& text : {kCases[0], kCases[1], kCases[2]}) {
      Scratch s;
      test::write_test_log(s.path("log"), 2, 3, false);
      s.write(std::string("log/") + file, text);
      const std::string err = s.path("stderr.txt");
      for (const std::string& cmd : {"'" DUB4_VO_TOOL "' '" + s.path("log") + "'",
                                     "'" DUB4_MAP_TOOL "' build '" + s.path("log") + "' --map '" + s.path("m.db") + "'"}) {
        const auto start = std::chrono::steady_clock::now();
        const int status = std::system(("timeout 20 " + cmd + " >/dev/null 2>'" + err + "'").c_str());
        const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        ASSERT_TRUE(WIFEXITED(status)) << cmd;
        EXPECT_NE(WEXITSTATUS(status), 0) << cmd;
        EXPECT_NE(WEXITSTATUS(status), 124) << "timed out: " << cmd;
        EXPECT_LT(seconds, 5) << cmd;
        const std::string text_err = read_file(err);
        EXPECT_NE(text_err.find(std::string("log/") + file), std::string::npos) << cmd << ": " << text_err;
      }
    }
  }
}

}  // namespace
}  // namespace dub4
