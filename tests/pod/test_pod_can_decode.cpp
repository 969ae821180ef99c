// The pod's CAN output read by someone else's decoder: candied (npm) decodes the candump log with our
// DBC; every pose must match the pose the pod held within quantisation, counters must run in
// sequence and every CRC must verify (tests/can/node/check_pose_log.js, which has its own CRC code).
// The pose log is streamed while the pod runs (memory holds only the last few records).
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "firmware/pod/run_pod.h"
#include "pod_fixture.h"

using namespace dub4;

namespace {
int sh(const std::string& cmd) { return std::system(cmd.c_str()); }
std::string slurp(const std::string& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}
}  // namespace

TEST(PodCan, AnIndependentDecoderFindsThePodsPoses) {
  if (sh("command -v node >/dev/null 2>&1 && command -v npm >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "node and npm are not on PATH: the independent DBC decoder (npm candied) cannot run";
  const auto& w = test::PodWorld::get();
  ASSERT_TRUE(w.ok);
  const std::string node_dir = std::string(DUB4_SOURCE_DIR) + "/tests/can/node";
  // flock: the CAN encoder's decoder test may be installing the same package at the same time.
  if (sh("cd '" + node_dir + "' && flock /tmp/dub4-npm.lock sh -c 'test -f node_modules/candied/package.json || "
         "npm ci --offline --no-audit --no-fund || npm ci --no-audit --no-fund' >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "npm could not install candied (no registry, not in npm's cache): no independent decoder here";
  pod::PodOptions o;
  o.map_path = w.bundle;
  o.camera = "log:" + w.live_log;
  o.can = "candump:" + w.dir + "/decode.candump";
  o.pose_log = w.dir + "/decode-poses.txt";
  o.rate_hz = 0;
  o.mlock = false;
  o.virtual_clock = true;  // what localises must not depend on the machine's load
  o.pose_records = 16;     // far fewer than the run's frames: the pose log is streamed, not kept
  pod::RunSummary s;
  ASSERT_EQ(pod::run_pod(o, s), 0);
  ASSERT_GT(s.report.localised, 50);
  const std::string out = w.dir + "/check.json";
  const int rc = sh("node '" + node_dir + "/check_pose_log.js' '" + std::string(DUB4_SOURCE_DIR) + "/firmware/can/dub4.dbc' '" +
                    w.dir + "/decode.candump' '" + o.pose_log + "' > '" + out + "' 2>&1");
  const std::string report = slurp(out);
  EXPECT_EQ(rc, 0) << report;
  EXPECT_NE(report.find("\"ok\":true"), std::string::npos) << report;
  EXPECT_NE(report.find("\"counter_breaks\":0"), std::string::npos) << report;
  EXPECT_NE(report.find("\"crc_failures\":0"), std::string::npos) << report;
}
