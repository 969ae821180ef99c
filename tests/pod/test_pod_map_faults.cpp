// Issue 14, the map under a running pod:
// - a corrupt node record is named, the node and the check, in one rate-limited log line (it used to
//   show only as the map-error bit of `faults`), counted in the summary and on CAN (DUB4_StatusExt),
//   and localisation goes on around the node;
// - the bundle file truncated under the running pod (a map update that rewrites the file in place)
//   used to kill it with SIGBUS: now the map is FAULT with a named error, the pod keeps reading frames
//   and publishing status, and the run ends with rc 3.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "firmware/can/dub4_messages.h"
#include "firmware/pod/pod_runtime.h"
#include "firmware/pod/run_pod.h"
#include "hal/can/candump_reader.h"
#include "mapstore/bundle_format.h"
#include "pod_fixture.h"

using namespace dub4;
namespace fs = std::filesystem;

namespace {

pod::PodOptions options(const std::string& map, const std::string& candump) {
  const auto& w = test::PodWorld::get();
  pod::PodOptions o;
  o.map_path = map;
  o.camera = "log:" + w.live_log;
  o.can = "candump:" + candump;
  o.rate_hz = 0;
  o.mlock = false;
  o.virtual_clock = true;
  return o;
}

std::vector<char> read_all(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}

struct Heartbeat {
  can::StatusMessage s;  // DUB4_Status, then its DUB4_StatusExt fields
};
std::vector<Heartbeat> heartbeats(const std::string& candump) {
  std::vector<Heartbeat> out;
  hal::CandumpReader r;
  EXPECT_TRUE(r.open(candump));
  hal::CanFrame f;
  while (r.receive(f, std::chrono::microseconds(0)) == hal::CanError::ok) {
    std::uint8_t counter = 0;
    can::StatusMessage s;
    if (can::decode_status(f, s, counter) == can::DecodeResult::ok) out.push_back({s});
    else if (!out.empty() && can::decode_status_ext(f, out.back().s, counter) == can::DecodeResult::ok) continue;
  }
  return out;
}

}  // namespace

TEST(PodMapFaults, ACorruptNodeRecordIsNamedInOneLogLineAndCounted) {
  const auto& w = test::PodWorld::get();
  ASSERT_TRUE(w.ok);
  std::vector<char> bytes = read_all(w.bundle);
  mapstore::bundle::Header h;
  std::memcpy(&h, bytes.data(), sizeof h);
  const std::uint32_t node = h.node_count / 2;  // the live drive passes the middle of the map's
  mapstore::bundle::NodeEntry e;
  std::memcpy(&e, bytes.data() + h.node_table_offset + std::uint64_t(node) * sizeof e, sizeof e);
  bytes[e.record_offset + e.record_bytes / 2] ^= 0x08;
  const std::string map = w.dir + "/bad-record.dub4map", candump = w.dir + "/bad-record.candump";
  std::ofstream(map, std::ios::binary | std::ios::trunc).write(bytes.data(), std::streamsize(bytes.size()));

  pod::PodRuntime pod;
  ASSERT_TRUE(pod.init(options(map, candump)).ok);
  testing::internal::CaptureStderr();
  const pod::PodReport r = pod.run();
  const std::string err = testing::internal::GetCapturedStderr();
  const std::string line = "dub4: map: checksum mismatch: node " + std::to_string(node) +
                           ": record checksum mismatch; the node is left out (1 bad records so far)\n";
  EXPECT_NE(err.find(line), std::string::npos) << "stderr:\n" << err;
  std::size_t lines = 0;
  for (std::size_t at = err.find("dub4: map:"); at != std::string::npos; at = err.find("dub4: map:", at + 1)) ++lines;
  EXPECT_EQ(lines, 1u) << "one line for the one bad record:\n" << err;
  EXPECT_EQ(r.map_record_faults, 1u);
  EXPECT_TRUE(r.faults & can::kFaultMapError);
  EXPECT_GE(r.localised, r.frames * 8 / 10) << "localisation goes on around the node";
  pod::RunSummary s;
  s.report = r;
  EXPECT_NE(pod::run_summary_json(s).find("\"map_record_faults\": 1,"), std::string::npos);
  const auto hb = heartbeats(candump);
  ASSERT_FALSE(hb.empty());
  EXPECT_EQ(hb.back().s.map_record_faults, 1);
  EXPECT_TRUE(hb.back().s.faults & can::kFaultMapError);
}

// The live drive with the bundle truncated under the pod a little way in: no signal; the map becomes
// FAULT with a message that says what happened, the pod reads every frame of the log and keeps
// publishing status.
TEST(PodMapFaults, ABundleTruncatedUnderTheRunningPodIsAMapFaultNotASigbus) {
  const auto& w = test::PodWorld::get();
  ASSERT_TRUE(w.ok);
  const std::string map = w.dir + "/truncated-live.dub4map", candump = w.dir + "/truncated-live.candump";
  fs::copy_file(w.bundle, map, fs::copy_options::overwrite_existing);
  mapstore::bundle::Header h;
  std::memcpy(&h, read_all(map).data(), sizeof h);
  pod::PodOptions o = options(map, candump);
  o.linger_s = 0.3;  // heartbeats after the camera stops
  pod::PodRuntime pod;
  ASSERT_TRUE(pod.init(o).ok);
  constexpr int kTruncateAt = 15;
  std::atomic<bool> truncated{false};
  std::thread cutter([&] {
    while (pod.frames_done() < kTruncateAt) std::this_thread::sleep_for(std::chrono::microseconds(200));
    fs::resize_file(map, h.node_table_offset / 2);  // every mapped page now lies past the end
    truncated = true;
  });
  testing::internal::CaptureStderr();
  const pod::PodReport r = pod.run();
  const std::string err = testing::internal::GetCapturedStderr();
  cutter.join();
  ASSERT_TRUE(truncated.load());
  const int total = pod.frames_done();
  EXPECT_GT(total, kTruncateAt + 50) << "the pod went on reading frames";
  EXPECT_GE(r.frames, kTruncateAt - 1) << "localised frames before the cut";
  EXPECT_LT(r.frames, total);
  EXPECT_EQ(r.final_state, can::PodState::fault);
  EXPECT_TRUE(r.faults & can::kFaultMapError);
  // run_pod's rc 3 (map unusable) is map_error() non-empty.
  EXPECT_NE(std::strstr(pod.map_error(), "shrank under the pod"), nullptr) << pod.map_error();
  EXPECT_NE(err.find("dub4: map fault: "), std::string::npos) << err;
  const auto hb = heartbeats(candump);
  ASSERT_GE(hb.size(), 3u);
  int fault_beats = 0;
  for (const Heartbeat& b : hb) fault_beats += b.s.state == can::PodState::fault && (b.s.faults & can::kFaultMapError);
  EXPECT_GE(fault_beats, 2) << "status goes on, saying FAULT with the map error";
  EXPECT_EQ(hb.back().s.state, can::PodState::fault);
}

// The map update protocol itself: a new bundle written beside the old one and renamed over it while
// the pod runs. The pod keeps the inode it opened (no fault, localisation goes on to the end of the
// drive) and says once that the new map is there for its next start.
TEST(PodMapFaults, ABundleReplacedByRenameUnderTheRunningPodIsTakenAtTheNextStart) {
  const auto& w = test::PodWorld::get();
  ASSERT_TRUE(w.ok);
  const std::string map = w.dir + "/renamed-live.dub4map";
  fs::copy_file(w.bundle, map, fs::copy_options::overwrite_existing);
  pod::PodOptions o = options(map, w.dir + "/renamed-live.candump");
  pod::PodRuntime pod;
  ASSERT_TRUE(pod.init(o).ok);
  std::atomic<bool> renamed{false};
  std::thread updater([&] {
    while (pod.frames_done() < 10) std::this_thread::sleep_for(std::chrono::microseconds(200));
    fs::copy_file(w.bundle, map + ".partial", fs::copy_options::overwrite_existing);  // (dub4-map export: fsync too)
    fs::rename(map + ".partial", map);
    renamed = true;
  });
  testing::internal::CaptureStderr();
  const pod::PodReport r = pod.run();
  const std::string err = testing::internal::GetCapturedStderr();
  updater.join();
  ASSERT_TRUE(renamed.load());
  EXPECT_EQ(pod.map_error(), std::string()) << "a rename is not a fault";
  EXPECT_FALSE(r.faults & can::kFaultMapError);
  EXPECT_EQ(r.final_state, can::PodState::tracking);
  EXPECT_GE(r.localised, r.frames * 9 / 10) << "the pod localises on the map it opened to the end of the drive";
  EXPECT_NE(err.find(map + " now names another bundle (a new map renamed over it): this run keeps the one it opened"),
            std::string::npos)
      << err;
}
