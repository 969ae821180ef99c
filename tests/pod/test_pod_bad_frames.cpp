// Issue 14, "the pod stops at a bad frame and exits 0": a camera frame that cannot be read (truncated,
// empty, garbage, the wrong size) is skipped, counted (PodReport, the JSON summary, DUB4_StatusExt) and
// coasted over on the constant-velocity model, and localisation goes on after it. Only
// pipeline.max_consecutive_bad_frames of them in a row stop the run, with rc 4 and a message. None of
// this allocates on the frame path.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#define DUB4_ALLOC_COUNTER_SCOPE_ONLY  // test_pod_runtime.cpp holds the hooks
#include "alloc_counter.h"
#include "firmware/can/dub4_messages.h"
#include "firmware/pod/pod_runtime.h"
#include "firmware/pod/rate_limited_log.h"
#include "firmware/pod/run_pod.h"
#include "hal/can/candump_reader.h"
#include "hal/log/pnm_io.h"
#include "pod_fixture.h"

using namespace dub4;
namespace fs = std::filesystem;

namespace {

enum class Bad { truncated, empty, garbage, wrong_size };
const char* name(Bad b) {
  switch (b) {
    case Bad::truncated: return "truncated";
    case Bad::empty: return "empty";
    case Bad::garbage: return "garbage";
    case Bad::wrong_size: return "wrong_size";
  }
  return "?";
}

int live_frames() {
  hal::StereoLogReader log;
  EXPECT_TRUE(hal::StereoLogReader::open(test::PodWorld::get().live_log, log).ok);
  return log.frame_count();
}

// The left file of frame k in a log directory (whatever its extension).
std::string left_file(const std::string& dir, int k) {
  char stem[16];
  std::snprintf(stem, sizeof stem, "%06d.", k);
  for (const auto& e : fs::directory_iterator(dir + "/left"))
    if (e.path().filename().string().rfind(stem, 0) == 0) return e.path().string();
  return "";
}

void spoil(const std::string& path, Bad how) {
  const auto size = fs::file_size(path);
  switch (how) {
    case Bad::truncated: fs::resize_file(path, size / 2); break;
    case Bad::empty: fs::resize_file(path, 0); break;
    case Bad::garbage: {
      std::mt19937 rng(7);
      std::string bytes(size, '\0');
      for (char& c : bytes) c = char(rng());
      std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
      break;
    }
    case Bad::wrong_size: {  // a good image, of another camera's size
      fs::remove(path);
      std::vector<std::uint8_t> px(32 * 24 * 3, 128);
      const std::string ppm = path.substr(0, path.rfind('.')) + ".ppm";
      ASSERT_TRUE(hal::write_pnm(ppm, as_const(make_view(px.data(), 32, 24, 3))).ok);
      break;
    }
  }
}

// A copy of the live log with the left image of frames [first, first + count) spoiled `how` (each
// frame of a run in turn another way when `mixed`).
std::string spoiled_log(const std::string& tag, int first, int count, Bad how, bool mixed = false) {
  const auto& w = test::PodWorld::get();
  const std::string out = w.dir + "/bad-" + tag;
  fs::remove_all(out);
  fs::copy(w.live_log, out, fs::copy_options::recursive);
  for (int k = first; k < first + count; ++k) spoil(left_file(out, k), mixed ? Bad((k - first) % 4) : how);
  return out;
}

pod::PodOptions options(const std::string& camera, const std::string& candump) {
  const auto& w = test::PodWorld::get();
  pod::PodOptions o;
  o.map_path = w.bundle;
  o.camera = "log:" + camera;
  o.can = candump.empty() ? "none" : "candump:" + candump;
  o.rate_hz = 0;
  o.mlock = false;
  o.virtual_clock = true;
  return o;
}

// The last DUB4_StatusExt on the bus, and whether any heartbeat flagged a bad frame.
bool last_status_ext(const std::string& candump, can::StatusMessage& last, int& flagged) {
  hal::CandumpReader r;
  if (!r.open(candump)) return false;
  hal::CanFrame f;
  bool any = false;
  flagged = 0;
  while (r.receive(f, std::chrono::microseconds(0)) == hal::CanError::ok) {
    std::uint8_t counter = 0;
    can::StatusMessage s;
    if (can::decode_status_ext(f, s, counter) != can::DecodeResult::ok) continue;
    last = s;
    any = true;
    flagged += s.bad_frame;
  }
  return any;
}

}  // namespace

// One bad frame of each kind in the middle of the drive, each well after the last: each is skipped,
// counted on CAN and in the summary, coasted over (the pose is still published), and the pod
// localises again at the very next frame.
TEST(PodBadFrames, EachKindIsSkippedCountedAndCoastedOverAndLocalisationContinues) {
  const auto& w = test::PodWorld::get();
  ASSERT_TRUE(w.ok);
  const Bad kinds[] = {Bad::truncated, Bad::empty, Bad::garbage, Bad::wrong_size};
  const int at[] = {30, 45, 60, 75};
  const std::string dir = w.dir + "/bad-each-kind";
  fs::remove_all(dir);
  fs::copy(w.live_log, dir, fs::copy_options::recursive);
  for (int i = 0; i < 4; ++i) spoil(left_file(dir, at[i]), kinds[i]);
  const std::string candump = dir + ".candump";
  pod::PodRuntime pod;
  ASSERT_TRUE(pod.init(options(dir, candump)).ok);
  pod::RunSummary s;
  s.report = pod.run();
  const pod::PodReport& r = s.report;
  EXPECT_EQ(r.frames, live_frames()) << "the run stopped at a bad frame";
  EXPECT_EQ(r.bad_frames, 4);
  EXPECT_EQ(r.bad_frames_max_run, 1);
  EXPECT_FALSE(r.stopped_on_bad_frames);
  EXPECT_GE(r.localised, r.frames * 9 / 10);
  EXPECT_EQ(r.final_state, can::PodState::tracking);
  const std::vector<pod::PoseRecord> poses = pod.poses();
  ASSERT_EQ(int(poses.size()), r.frames);
  for (int i = 0; i < 4; ++i) {
    SCOPED_TRACE(name(kinds[i]));
    const std::size_t k = std::size_t(at[i]);
    ASSERT_TRUE(poses[k - 1].localised) << "tracking before the bad frame";
    EXPECT_FALSE(poses[k].localised);
    EXPECT_EQ(poses[k].state, std::uint8_t(can::PodState::coasting)) << "the pose coasts over the bad frame";
    EXPECT_GT(poses[k].open_loop_m, 0.05f) << "the constant-velocity model moved the pose";
    EXPECT_TRUE(poses[k + 1].localised) << "VO across the gap, and the next frame localises";
  }
  const std::string json = pod::run_summary_json(s);
  EXPECT_NE(json.find("\"bad_frames\": 4, \"bad_frames_max_run\": 1, \"stopped_on_bad_frames\": false"), std::string::npos)
      << json;
  can::StatusMessage ext;
  int flagged = 0;
  ASSERT_TRUE(last_status_ext(candump, ext, flagged)) << "no DUB4_StatusExt on the bus";
  EXPECT_EQ(ext.bad_frames, 4);
  EXPECT_EQ(ext.consecutive_bad_frames, 0);
}

// N bad frames in a row (of every kind) with pipeline.max_consecutive_bad_frames N: the run stops
// there with rc 4, the summary counts them; N - 1 in a row are coasted over and the run goes on.
TEST(PodBadFrames, MaxConsecutiveBadFramesInARowStopTheRunWithRc4) {
  const auto& w = test::PodWorld::get();
  ASSERT_TRUE(w.ok);
  constexpr int kFirst = 30, kMax = 6;
  {
    const std::string dir = spoiled_log("run-stop", kFirst, kMax, Bad::garbage, true);
    pod::PodOptions o = options(dir, dir + ".candump");
    o.max_consecutive_bad_frames = kMax;
    pod::RunSummary s;
    EXPECT_EQ(pod::run_pod(o, s), 4);
    EXPECT_TRUE(s.report.stopped_on_bad_frames);
    EXPECT_EQ(s.report.bad_frames, kMax);
    EXPECT_EQ(s.report.bad_frames_max_run, kMax);
    EXPECT_EQ(s.report.frames, kFirst + kMax - 1) << "the good frames and the bad ones coasted over before the stop";
    const std::string json = pod::run_summary_json(s);
    EXPECT_NE(json.find("\"bad_frames\": 6, \"bad_frames_max_run\": 6, \"stopped_on_bad_frames\": true"), std::string::npos)
        << json;
    can::StatusMessage ext;
    int flagged = 0;
    ASSERT_TRUE(last_status_ext(dir + ".candump", ext, flagged));
    EXPECT_EQ(ext.bad_frames, kMax);
    EXPECT_EQ(ext.consecutive_bad_frames, kMax);
    EXPECT_TRUE(ext.bad_frame);
  }
  {
    const std::string dir = spoiled_log("run-go-on", kFirst, kMax - 1, Bad::garbage, true);
    pod::PodOptions o = options(dir, "");
    o.max_consecutive_bad_frames = kMax;
    pod::RunSummary s;
    EXPECT_EQ(pod::run_pod(o, s), 0);
    EXPECT_FALSE(s.report.stopped_on_bad_frames);
    EXPECT_EQ(s.report.bad_frames, kMax - 1);
    EXPECT_EQ(s.report.frames, live_frames());
    EXPECT_GE(s.report.localised, s.report.frames * 8 / 10) << "localisation did not come back after the bad frames";
  }
}

// Bad frames of every kind, through the whole run under the allocation counter: skipping, counting,
// logging and coasting allocate nothing.
TEST(PodBadFrames, SkippingAndCoastingAllocateNothing) {
  const auto& w = test::PodWorld::get();
  ASSERT_TRUE(w.ok);
  const std::string dir = spoiled_log("no-alloc", 20, 4, Bad::garbage, true);
  for (int k : {50, 51, 70}) spoil(left_file(dir, k), Bad::truncated);
  pod::PodRuntime pod;
  ASSERT_TRUE(pod.init(options(dir, dir + ".candump")).ok);
  pod::PodReport r;
  {
    test::AllocationScope scope;
    Eigen::internal::set_is_malloc_allowed(false);
    r = pod.run();
    Eigen::internal::set_is_malloc_allowed(true);
    EXPECT_EQ(scope.count(), 0);
  }
  EXPECT_EQ(r.bad_frames, 7);
  EXPECT_EQ(r.frames, live_frames());
}

// The frame path's log: one line per interval per kind, the rest counted and said in the next line.
TEST(RateLimitedLog, OneLinePerIntervalWithTheSuppressedCount) {
  char path[] = "/tmp/dub4_rate_log_XXXXXX";
  const int fd = ::mkstemp(path);
  ASSERT_GE(fd, 0);
  {
    pod::RateLimitedLog log("camera", 1000, fd);
    EXPECT_TRUE(log.log(0, "frame %d", 1));
    EXPECT_FALSE(log.log(10, "frame %d", 2));
    EXPECT_FALSE(log.log(999, "frame %d", 3));
    EXPECT_TRUE(log.log(1000, "frame %d", 4));
    EXPECT_FALSE(log.log(1500, "frame %d", 5));
    log.flush();
    log.flush();  // nothing pending: no line
    EXPECT_EQ(log.written(), 2u);
    EXPECT_EQ(log.suppressed(), 3u);
    EXPECT_TRUE(log.log(5000, "%s", std::string(2000, 'x').c_str()));  // cut to the buffer, still one line
  }
  ::close(fd);
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  ::unlink(path);
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_EQ(lines[0], "dub4: camera: frame 1");
  EXPECT_EQ(lines[1], "dub4: camera: frame 4 (2 more suppressed)");
  EXPECT_EQ(lines[2], "dub4: camera: 1 more suppressed");
  EXPECT_EQ(lines[3].size(), 510u);
}

// What a coasted frame hands on: no features (so an experience node the journal lays there keeps no
// landmarks, never the previous frame's), VO's status BadInput, the constant-velocity motion; the
// next good frame has its features again.
TEST(PodBadFrames, ACoastedFrameHasNoFeaturesAndTheNextOneHasItsOwn) {
  const auto& w = test::PodWorld::get();
  ASSERT_TRUE(w.ok);
  hal::StereoLogReader log;
  ASSERT_TRUE(hal::StereoLogReader::open(w.live_log, log).ok);
  const StereoCalib& c = log.calib();
  std::vector<std::uint8_t> l(std::size_t(c.width) * c.height * log.channels()), r(l.size());
  const ImageU8 lv = make_view(l.data(), c.width, c.height, log.channels()), rv = make_view(r.data(), c.width, c.height, log.channels());
  pipeline::PipelineConfig pc = pod::default_options().pipeline;
  pc.camera_channels = log.channels();
  pipeline::FramePipeline pipe(c, pc);
  ASSERT_TRUE(pipe.open_map(w.bundle.c_str()).ok());
  ASSERT_TRUE(pipe.start(0));
  const runtime::FrameClock clock = runtime::FrameClock::virtual_clock(16, 2);
  for (int k = 0; k < 3; ++k) {
    ASSERT_TRUE(log.read_frame(k, lv, rv).ok);
    pipe.process(as_const(lv), as_const(rv), std::uint64_t(k), clock, runtime::Clock::now());
  }
  EXPECT_GT(pipe.features().count, 100);
  const pipeline::FrameOutput& f = pipe.coast(3, clock);
  EXPECT_EQ(f.vo.status, VoStatus::BadInput);
  EXPECT_TRUE(f.constant_velocity);
  EXPECT_FALSE(f.vo.new_node);
  EXPECT_EQ(pipe.features().count, 0);
  ASSERT_TRUE(log.read_frame(4, lv, rv).ok);
  const pipeline::FrameOutput& g = pipe.process(as_const(lv), as_const(rv), 4, clock, runtime::Clock::now());
  EXPECT_EQ(g.vo.status, VoStatus::Ok) << "VO across the gap";
  EXPECT_GT(pipe.features().count, 100);
}
