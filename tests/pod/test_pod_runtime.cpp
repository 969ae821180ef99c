// The pod runtime end to end on a rendered traverse: it localises and publishes, allocates nothing
// per frame over 2000 frames, keeps the heartbeat going with a sensor-timeout flag when the camera
// stops, goes to FAULT with the map-error flag on a corrupt map, and counts CAN write errors without
// stopping. Its journal takes new experiences and the drive's path through them (§5.3). When VO fails
// it coasts with growing, published sigmas; with its memory locked the map stays pageable; its
// records are fixed in size whatever the run's length.
//
// The pod runs under the virtual clock here (modelled costs against the 1/16 s budget), so what it
// localises does not depend on how busy the machine is. One test runs it on the wall clock, as on a
// vehicle, and its assertion allows for the machine's load.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <utility>

#include <sys/mman.h>

#include <algorithm>
#include <cstdlib>
#include <thread>

#include "alloc_counter.h"
#include "firmware/can/dub4_messages.h"
#include "firmware/config/pod_config.h"
#include "firmware/pod/pod_runtime.h"
#include "firmware/pod/run_pod.h"
#include "hal/can/candump_reader.h"
#include "mapstore/journal_merge.h"
#include "pod_fixture.h"

using namespace dub4;

namespace {

pod::PodOptions options(const std::string& can) {
  const auto& w = test::PodWorld::get();
  pod::PodOptions o;
  o.map_path = w.bundle;
  o.camera = "log:" + w.live_log;
  o.can = can;
  o.rate_hz = 0;
  o.mlock = false;
  o.virtual_clock = true;  // deterministic: what localises does not depend on the machine's load
  return o;
}

int live_frames() {
  hal::StereoLogReader log;
  EXPECT_TRUE(hal::StereoLogReader::open(test::PodWorld::get().live_log, log).ok);
  return log.frame_count();
}

struct Status {
  double t;
  can::StatusMessage s;
};

std::vector<Status> read_status(const std::string& path, double& last_pose_t) {
  std::vector<Status> out;
  hal::CandumpReader r;
  EXPECT_TRUE(r.open(path));
  hal::CanFrame f;
  last_pose_t = 0;
  while (r.receive(f, std::chrono::microseconds(0)) == hal::CanError::ok) {
    const double t = double(f.timestamp_us) * 1e-6;
    can::StatusMessage s;
    std::uint8_t counter = 0;
    if (can::decode_status(f, s, counter) == can::DecodeResult::ok) out.push_back({t, s});
    else if (f.id == 0x310) last_pose_t = t;
  }
  return out;
}

void remove_journal(const std::string& path) {
  for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(path + suffix);
}

}  // namespace

TEST(PodRuntime, LocalisesAndPublishesEveryFrame) {
  const auto& w = test::PodWorld::get();
  ASSERT_TRUE(w.ok);
  const std::string log = w.dir + "/run.candump";
  pod::PodRuntime pod;
  ASSERT_TRUE(pod.init(options("candump:" + log)).ok);
  const pod::PodReport r = pod.run();
  EXPECT_EQ(r.frames, live_frames());
  EXPECT_GT(r.frames, 100);
  EXPECT_GE(r.localised, r.frames * 9 / 10);
  EXPECT_EQ(r.can_errors, 0u);
  EXPECT_GE(r.can_frames, std::uint64_t(r.frames - 5) * 6);  // 4 pose + velocity + accuracy per frame
  EXPECT_EQ(r.final_state, can::PodState::tracking);
}

// The pod as on a vehicle: the wall clock, frames at 16 Hz. How many frames localise depends on what
// the machine gives the pod: on a busy machine the localisation rounds of a frame are cut at its
// deadline (VO and the frame itself never are). So the assertion is the one that holds under any
// load: every frame is processed, and each frame either localises or had its rounds cut by the
// deadline; failures the deadline does not explain stay as rare as on the virtual clock.
TEST(PodRuntime, OnTheWallClockEveryFrameLocalisesOrHadItsRoundsCutByTheDeadline) {
  const auto& w = test::PodWorld::get();
  ASSERT_TRUE(w.ok);
  pod::PodOptions o = options("none");
  o.virtual_clock = false;
  o.rate_hz = 16;
  pod::PodRuntime pod;
  ASSERT_TRUE(pod.init(o).ok);
  const pod::PodReport r = pod.run();
  double load[1] = {0};
  const bool have_load = ::getloadavg(load, 1) == 1;
  EXPECT_EQ(r.frames, live_frames()) << "a frame was dropped";
  EXPECT_GE(r.localised + r.unlocalised_cut, r.frames * 9 / 10)
      << r.localised << " localised, " << r.unlocalised_cut << " not localised with rounds cut by the deadline, of "
      << r.frames << " (load average " << (have_load ? load[0] : -1) << ")";
  EXPECT_EQ(r.unlocalised_cut <= r.deadline_misses, true);
  std::printf("wall clock: %d of %d frames localised, %d cut by the deadline without localising, %d deadline misses, "
              "load average %.2f\n",
              r.localised, r.frames, r.unlocalised_cut, r.deadline_misses, have_load ? load[0] : -1.0);
}

TEST(PodRuntime, NoHeapPerFrameOver2000Frames) {
  const auto& w = test::PodWorld::get();
  ASSERT_TRUE(w.ok);
  pod::PodOptions o = options("candump:" + w.dir + "/alloc.candump");
  hal::StereoLogReader log;
  ASSERT_TRUE(hal::StereoLogReader::open(w.live_log, log).ok);
  o.loops = (2000 + log.frame_count() - 1) / log.frame_count();
  o.pose_log = w.dir + "/alloc-poses.txt";  // its writer thread formats and writes during the run
  o.pose_records = 256;                     // fewer than the run's frames: the ring wraps
  pod::PodRuntime pod;
  ASSERT_TRUE(pod.init(o).ok);
  pod::PodReport r;
  {
    test::AllocationScope scope;  // counts every thread: the status thread's heartbeats too
    Eigen::internal::set_is_malloc_allowed(false);
    r = pod.run();
    Eigen::internal::set_is_malloc_allowed(true);
    EXPECT_EQ(scope.count(), 0);
  }
  EXPECT_GE(r.frames, 2000);
  EXPECT_GT(r.localised, r.frames / 2);
  EXPECT_EQ(r.poses_dropped, 0u);
  EXPECT_EQ(r.pose_log_errors, 0u);
  std::ifstream in(o.pose_log);
  int lines = 0;
  for (std::string line; std::getline(in, line);) lines += line[0] != '#';
  EXPECT_EQ(lines, r.frames) << "the pose log has every frame; memory held " << o.pose_records;
  EXPECT_EQ(pod.poses().size(), 256u);
  EXPECT_EQ(pod.poses().back().frame, std::uint32_t(r.frames - 1));
}

TEST(PodRuntime, HeartbeatFlagsASensorTimeoutWithinThreePeriodsWhenTheCameraStops) {
  const auto& w = test::PodWorld::get();
  ASSERT_TRUE(w.ok);
  const std::string log = w.dir + "/timeout.candump";
  pod::PodOptions o = options("candump:" + log);
  o.rate_hz = 16;
  o.linger_s = 0.8;
  pod::PodRuntime pod;
  ASSERT_TRUE(pod.init(o).ok);
  pod.run();
  double last_pose = 0;
  const auto status = read_status(log, last_pose);
  ASSERT_GT(last_pose, 0);
  // When the pod read each frame: its pose's time on the bus less the frame's latency. On a busy
  // machine the pod itself can take longer than the timeout between two reads; the flag is then
  // right, so a flag while frames arrive is wrong only when no such gap explains it.
  std::vector<double> reads;
  {
    std::vector<double> pose_t;
    hal::CandumpReader rd;
    ASSERT_TRUE(rd.open(log));
    hal::CanFrame f;
    while (rd.receive(f, std::chrono::microseconds(0)) == hal::CanError::ok)
      if (f.id == 0x310) pose_t.push_back(double(f.timestamp_us) * 1e-6);
    std::size_t i = 0;
    for (const pod::PoseRecord& p : pod.poses())
      if (p.state >= std::uint8_t(can::PodState::tracking) && i < pose_t.size()) reads.push_back(pose_t[i++] - p.latency_ms * 1e-3);
    ASSERT_EQ(i, pose_t.size());
  }
  ASSERT_GT(reads.size(), 50u);
  constexpr double kTimeout = 3 / 16.0, kSlack = 0.01;  // slack: the bus's timestamps are taken after the check
  const auto explained = [&](double t) {
    for (std::size_t k = 0; k + 1 < reads.size(); ++k)
      if (reads[k + 1] - reads[k] > kTimeout - kSlack && t >= reads[k] + kTimeout - kSlack && t <= reads[k + 1] + 0.05) return true;
    return false;
  };
  double first_flag = -1;
  int after = 0, late_flags = 0;
  for (const Status& s : status) {
    if (s.t <= last_pose) {
      if (s.t < reads.front() || !(s.s.faults & can::kFaultSensorTimeout)) continue;
      EXPECT_TRUE(explained(s.t)) << "flagged at " << s.t << " while frames arrived, with no gap of 3 periods";
      ++late_flags;
      continue;
    }
    ++after;
    if (first_flag < 0 && (s.s.faults & can::kFaultSensorTimeout)) first_flag = s.t;
  }
  if (late_flags) std::printf("%d heartbeats flagged while the pod itself fell 3 periods behind (a loaded machine)\n", late_flags);
  EXPECT_GE(after, 6) << "the heartbeat stopped with the camera";
  ASSERT_GT(first_flag, 0);
  // Three periods (187.5 ms) after the last read, plus one heartbeat interval (100 ms) to notice, plus
  // the status thread's wake-up on a busy machine.
  EXPECT_LT(first_flag - reads.back(), kTimeout + 0.1 + 0.05);
}

TEST(PodRuntime, CorruptMapGivesFaultWithTheMapErrorFlag) {
  const auto& w = test::PodWorld::get();
  ASSERT_TRUE(w.ok);
  const std::string bad = w.dir + "/corrupt.dub4map", log = w.dir + "/fault.candump";
  {
    std::ifstream in(w.bundle, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    bytes[bytes.size() - 50] = char(bytes[bytes.size() - 50] ^ 0x10);
    std::ofstream(bad, std::ios::binary) << bytes;
  }
  pod::PodOptions o = options("candump:" + log);
  o.map_path = bad;
  o.linger_s = 0.3;
  pod::PodRuntime pod;
  ASSERT_TRUE(pod.init(o).ok) << "a bad map is a fault to report, not a reason to stay silent";
  EXPECT_NE(std::string(pod.map_error()).find("checksum"), std::string::npos) << pod.map_error();
  const pod::PodReport r = pod.run();
  EXPECT_EQ(r.final_state, can::PodState::fault);
  EXPECT_TRUE(r.faults & can::kFaultMapError);
  double last_pose = 0;
  const auto status = read_status(log, last_pose);
  EXPECT_EQ(last_pose, 0) << "no pose without a map";
  ASSERT_GE(status.size(), 2u);
  for (const Status& s : status) {
    EXPECT_EQ(s.s.state, can::PodState::fault);
    EXPECT_TRUE(s.s.faults & can::kFaultMapError);
  }
}

TEST(PodRuntime, CanWriteErrorsAreCountedAndTheLoopKeepsRunning) {
  const auto& w = test::PodWorld::get();
  ASSERT_TRUE(w.ok);
  pod::PodRuntime pod;
  ASSERT_TRUE(pod.init(options("candump:/dev/full")).ok);
  const pod::PodReport r = pod.run();
  EXPECT_GT(r.can_errors, 0u);
  EXPECT_EQ(r.frames, live_frames());
  EXPECT_GE(r.localised, r.frames * 9 / 10);
  EXPECT_TRUE(r.faults & can::kFaultCanError);
}

TEST(PodRuntime, RecordsNewExperiencesInTheJournalAndTheHostMapTakesThem) {
  const auto& w = test::PodWorld::get();
  ASSERT_TRUE(w.ok);
  const std::string journal = w.dir + "/drive.journal", host = w.dir + "/merge-host.db";
  remove_journal(journal);  // the world directory outlives test processes: start from no journal
  pod::PodOptions o = options("none");
  o.camera = "log:" + w.night_log;  // the day map does not know the night: the pod must learn it
  o.pipeline.patches.enabled = false;  // (its patches localise part of the night: points only here)
  o.journal = journal;
  pod::PodRuntime pod;
  ASSERT_TRUE(pod.init(o).ok);
  const pod::PodReport r = pod.run();
  EXPECT_GE(r.experiences_written, 1u);
  EXPECT_EQ(r.experiences_dropped, 0u);
  EXPECT_FALSE(r.faults & can::kFaultJournalError);
  std::filesystem::copy_file(w.db, host, std::filesystem::copy_options::overwrite_existing);
  mapstore::MapDb db;
  ASSERT_TRUE(db.open(host, false).ok);
  std::vector<mapstore::ExperienceInfo> before, after;
  ASSERT_TRUE(db.experiences(before).ok);
  const mapstore::MergeReport m = mapstore::merge_journal(db, journal);
  ASSERT_TRUE(m.ok()) << m.message;
  ASSERT_TRUE(db.experiences(after).ok);
  EXPECT_EQ(after.size(), before.size() + r.experiences_written);
  EXPECT_TRUE(db.verify().ok);

  // Path memory: the drive's new path runs through each new experience's nodes in order, so a later
  // night drive's path prior can lead into them.
  EXPECT_EQ(m.path_edges_skipped, 0);
  std::vector<mapstore::PathEdgeInfo> all, path;
  std::vector<mapstore::NodeInfo> nodes;
  ASSERT_TRUE(db.path_edges(all).ok);
  ASSERT_TRUE(db.nodes(nodes).ok);
  for (const auto& e : all)
    if (e.path == m.path) path.push_back(e);
  ASSERT_GT(m.path, 0);
  ASSERT_EQ(path.size(), std::size_t(m.path_edges));
  for (std::size_t x = before.size(); x < after.size(); ++x) {
    std::vector<std::int64_t> ids;  // the experience's nodes by sequence (the merge adds them in order)
    for (const auto& n : nodes)
      if (n.experience == after[x].id) ids.push_back(n.id);
    ASSERT_FALSE(ids.empty());
    // p: the path's edge out of the first node (the path enters it, or starts there).
    std::size_t p = 0;
    while (p < path.size() && path[p].dst != ids[0]) ++p;
    if (p < path.size()) ++p;
    else ASSERT_EQ(path[p = 0].src, ids[0]) << "the path neither enters nor starts at experience " << after[x].id;
    for (std::size_t k = 1; k < ids.size(); ++k, ++p) {
      ASSERT_LT(p, path.size()) << "experience " << after[x].id << " node " << k;
      EXPECT_EQ(path[p].src, ids[k - 1]) << "experience " << after[x].id << " node " << k;
      EXPECT_EQ(path[p].dst, ids[k]) << "experience " << after[x].id << " node " << k;
    }
  }
}

// The recorder's path through new experience, frame by frame: ... -> last localised map node -> the
// stretch's kept nodes -> resume node. Nodes dropped for capacity are never named, an abandoned
// stretch leaves no trace (map node to map node, as before), a stretch the drive ends in ends the
// path; the host map then holds exactly that path. Allocation-free with the journal's writer parked.
TEST(PodRuntime, JournalRecorderRecordsThePathThroughNewNodes) {
  const auto& w = test::PodWorld::get();
  ASSERT_TRUE(w.ok);
  mapstore::MapBundle bundle({});
  ASSERT_TRUE(bundle.open(w.bundle.c_str(), 0).ok());
  ASSERT_GE(bundle.header().node_count, 9u);
  const std::string journal_path = w.dir + "/recorder.journal", host = w.dir + "/recorder-host.db";
  for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(journal_path + suffix);
  journal::JournalCapacity cap;
  cap.max_nodes_per_experience = 3;  // each 5-node stretch loses nodes: A one in the middle and its last, B its last two
  cap.max_landmarks_per_node = 4;
  cap.max_landmarks_per_experience = 64;
  journal::PodJournal j(cap);
  ASSERT_TRUE(j.open(journal_path, bundle.header().map_revision, bundle.header().calib_hash, "pod-r").ok);
  pod::JournalRecorder rec(j, bundle, 3.0, 8);  // a frame of 8 landmarks is too many for the journal

  std::vector<LiveFeature> live(8);
  std::vector<Eigen::Vector4f> X(8, Eigen::Vector4f(1, 2, 10, 1));
  CueFrameView features{4, live.data(), X.data()};
  Eigen::Isometry3d motion = Eigen::Isometry3d::Identity();
  motion.translation().x() = -1;
  const Eigen::Matrix<double, 6, 6> cov = Eigen::Matrix<double, 6, 6>::Identity() * 1e-3;
  double t = 0;
  std::uint32_t at = 0;
  const auto frame = [&](bool localised, std::uint32_t node) {  // one frame 1 m on, a VO node each
    pipeline::FrameOutput fo;
    fo.motion = motion;
    fo.motion_cov = cov;
    fo.vo.new_node = true;
    fo.node_before = at;
    LocaliserOutput& out = fo.loc.out;
    out.state = localised ? LocaliserState::Tracking : LocaliserState::Lost;
    out.localised = localised;
    out.node = localised ? node : at;
    rec.frame(t += 1, fo, features);
    at = out.node;
  };
  j.set_writer_paused(true);
  {
    test::AllocationScope scope;
    Eigen::internal::set_is_malloc_allowed(false);
    for (std::uint32_t n : {0u, 1u, 2u}) frame(true, n);  // t 1-3
    for (int k = 0; k < 5; ++k) {  // t 4-8: stretch A, 4 m; t 5 dropped (landmarks), t 8 (nodes)
      features.count = k == 1 ? 8 : 4;
      frame(false, 0);
    }
    frame(true, 5);  // t 9: resumed
    frame(true, 6);
    for (int k = 0; k < 2; ++k) frame(false, 0);  // t 11-12: 1 m, abandoned
    frame(true, 8);                               // t 13
    for (int k = 0; k < 5; ++k) frame(false, 0);  // t 14-18: stretch B, the drive ends in it
    rec.finish();
    Eigen::internal::set_is_malloc_allowed(true);
    EXPECT_EQ(scope.count(), 0) << "heap allocations in the recorder's frame path";
  }
  j.set_writer_paused(false);
  ASSERT_TRUE(j.flush());
  const auto c = j.counters();
  EXPECT_EQ(c.experiences_written, 2u);
  EXPECT_EQ(c.nodes_dropped, 4u);
  EXPECT_EQ(c.path_edges_written, 11u);
  j.close();

  std::filesystem::copy_file(w.db, host, std::filesystem::copy_options::overwrite_existing);
  for (const char* suffix : {"-wal", "-shm"}) std::filesystem::remove(host + suffix);
  mapstore::MapDb db;
  ASSERT_TRUE(db.open(host, false).ok);
  std::vector<mapstore::NodeInfo> before;
  ASSERT_TRUE(db.nodes(before).ok);
  const mapstore::MergeReport m = mapstore::merge_journal(db, journal_path);
  ASSERT_TRUE(m.ok()) << m.message;
  EXPECT_EQ(m.experiences, 2);
  EXPECT_EQ(m.path_edges_skipped, 0);
  std::vector<mapstore::NodeInfo> nodes;
  std::vector<mapstore::PathEdgeInfo> all, path;
  ASSERT_TRUE(db.nodes(nodes).ok);
  ASSERT_TRUE(db.path_edges(all).ok);
  for (const auto& e : all)
    if (e.path == m.path) path.push_back(e);
  ASSERT_EQ(nodes.size(), before.size() + 6);
  for (std::uint32_t i = 0; i < 9; ++i) ASSERT_EQ(bundle.entry(i).sequence, std::uint32_t(before[i].sequence));
  const auto map = [&](std::size_t i) { return before[i].id; };  // bundle node i is the map's i-th node
  const auto a = [&](std::size_t k) { return nodes[before.size() + k].id; };
  const auto b = [&](std::size_t k) { return nodes[before.size() + 3 + k].id; };
  const std::vector<std::pair<std::int64_t, std::int64_t>> expected = {
      {map(0), map(1)}, {map(1), map(2)}, {map(2), a(0)}, {a(0), a(1)}, {a(1), a(2)}, {a(2), map(5)},
      {map(5), map(6)}, {map(6), map(8)}, {map(8), b(0)}, {b(0), b(1)}, {b(1), b(2)}};
  const std::vector<double> times = {2, 3, 4, 6, 7, 9, 10, 13, 14, 15, 16};
  ASSERT_EQ(path.size(), expected.size());
  for (std::size_t i = 0; i < path.size(); ++i) {
    EXPECT_EQ(path[i].src, expected[i].first) << i;
    EXPECT_EQ(path[i].dst, expected[i].second) << i;
    EXPECT_EQ(path[i].timestamp, times[i]) << i;
  }
  EXPECT_TRUE(db.verify().ok);
}

TEST(PodRuntime, AFullJournalDropsExperiencesWithAWarningAndLocalisationGoesOn) {
  const auto& w = test::PodWorld::get();
  ASSERT_TRUE(w.ok);
  pod::PodOptions o = options("candump:" + w.dir + "/full.candump");
  o.camera = "log:" + w.night_log;
  o.pipeline.patches.enabled = false;  // points only: the day map does not know the night
  o.journal = w.dir + "/full.journal";
  remove_journal(o.journal);
  o.journal_capacity.max_file_bytes = 48 * 1024;  // room for the schema, not for a night's experience
  pod::PodRuntime pod;
  ASSERT_TRUE(pod.init(o).ok);
  const pod::PodReport r = pod.run();
  hal::StereoLogReader log;
  ASSERT_TRUE(hal::StereoLogReader::open(w.night_log, log).ok);
  EXPECT_EQ(r.frames, log.frame_count()) << "every frame still processed";
  EXPECT_GE(r.experiences_dropped, 1u);
  EXPECT_EQ(r.experiences_written, 0u);
  EXPECT_TRUE(r.faults & can::kFaultJournalError);
  EXPECT_GT(r.can_frames, 0u);
}

namespace {

// The live log with frames [first, first + count) black: VO finds nothing there and fails.
std::string blanked_live_log(int first, int count) {
  const auto& w = test::PodWorld::get();
  const std::string out = w.dir + "/blanked-" + std::to_string(first) + "-" + std::to_string(count);
  if (std::filesystem::exists(out)) return out;
  const host::PngDecoder png;
  hal::StereoLogReader in;
  if (!hal::StereoLogReader::open(w.live_log, in, &png).ok) return "";
  hal::LogCalib lc;
  if (!hal::read_log_calib(w.live_log + "/calib.yml", lc).ok || lc.raw) return "";  // frames are copied as they are
  const StereoCalib& c = in.calib();
  std::vector<std::uint8_t> l(std::size_t(c.width) * c.height * in.channels()), r(l.size());
  const ImageU8 lv = make_view(l.data(), c.width, c.height, in.channels()), rv = make_view(r.data(), c.width, c.height, in.channels());
  hal::StereoLogWriter wr;
  if (!wr.open(out, c, in.meta()).ok) return "";
  for (int k = 0; k < in.frame_count(); ++k) {
    if (!in.read_frame(k, lv, rv).ok) return "";
    if (k >= first && k < first + count) std::fill(l.begin(), l.end(), 0), std::fill(r.begin(), r.end(), 0);
    const Eigen::Isometry3d* gt = in.has_ground_truth() ? &in.ground_truth(k) : nullptr;
    if (!wr.write_frame(in.time(k), as_const(lv), as_const(rv), gt).ok) return "";
  }
  return wr.commit().ok ? out : "";
}

}  // namespace

// VO fails for 0.75 s (12 black frames): the pod coasts on the constant-velocity model, and what it
// publishes says so honestly. The open-loop distance keeps growing, the sigmas on CAN grow frame by
// frame (AccuracyValid stays set: they describe the pose being sent), and after the stretch the pod
// localises again and the sigmas fall back.
TEST(PodRuntime, WhenVoFailsThePodCoastsAndPublishesGrowingSigmas) {
  const auto& w = test::PodWorld::get();
  ASSERT_TRUE(w.ok);
  constexpr int kFirst = 45, kCount = 12;
  const std::string dir = blanked_live_log(kFirst, kCount);
  ASSERT_FALSE(dir.empty()) << "could not write the blanked log";
  const std::string log = w.dir + "/coast.candump";
  pod::PodOptions o = options("candump:" + log);
  o.camera = "log:" + dir;
  o.rate_hz = 16;  // real time, so the 10 Hz heartbeat reports during the stretch (virtual clock still)
  pod::PodRuntime pod;
  ASSERT_TRUE(pod.init(o).ok);
  const pod::PodReport r = pod.run();
  EXPECT_GE(r.constant_velocity, kCount - 1);
  const std::vector<pod::PoseRecord> poses = pod.poses();
  ASSERT_EQ(int(poses.size()), r.frames);
  ASSERT_TRUE(poses[kFirst - 1].localised) << "the pod must be tracking before the stretch";

  // The accuracy published with each pose, in order: pose k of the bus is the k-th record sent.
  std::vector<can::AccuracyMessage> acc;
  {
    hal::CandumpReader rd;
    ASSERT_TRUE(rd.open(log));
    hal::CanFrame f;
    while (rd.receive(f, std::chrono::microseconds(0)) == hal::CanError::ok) {
      can::AccuracyMessage a;
      std::uint8_t counter = 0;
      if (can::decode_accuracy(f, a, counter) == can::DecodeResult::ok) acc.push_back(a);
    }
  }
  std::vector<int> sent;  // record index of each published pose
  for (int k = 0; k < int(poses.size()); ++k)
    if (poses[k].state >= std::uint8_t(can::PodState::tracking) && poses[k].state != std::uint8_t(can::PodState::fault))
      sent.push_back(k);
  ASSERT_EQ(acc.size(), sent.size());
  std::vector<can::AccuracyMessage> at(poses.size());
  for (std::size_t i = 0; i < sent.size(); ++i) at[std::size_t(sent[i])] = acc[i];

  for (int k = kFirst; k < kFirst + kCount; ++k) {
    SCOPED_TRACE(testing::Message() << "frame " << k);
    const pod::PoseRecord& p = poses[std::size_t(k)];
    EXPECT_FALSE(p.localised);
    EXPECT_EQ(p.state, std::uint8_t(can::PodState::coasting));
    EXPECT_GT(p.open_loop_m, poses[std::size_t(k - 1)].open_loop_m + 0.05f) << "the open-loop distance stopped growing";
    ASSERT_FALSE(std::isnan(at[std::size_t(k)].sigma_x_m)) << "no sigmas published while coasting";
    EXPECT_GE(at[std::size_t(k)].sigma_x_m, at[std::size_t(k - 1)].sigma_x_m);
    EXPECT_GE(at[std::size_t(k)].sigma_y_m, at[std::size_t(k - 1)].sigma_y_m);
    EXPECT_GE(at[std::size_t(k)].sigma_yaw_rad, at[std::size_t(k - 1)].sigma_yaw_rad);
  }
  const can::AccuracyMessage &before = at[kFirst - 1], &end = at[kFirst + kCount - 1];
  EXPECT_GT(end.sigma_x_m, before.sigma_x_m + 0.2);
  EXPECT_GT(end.sigma_y_m, before.sigma_y_m + 0.2);
  EXPECT_GT(end.sigma_yaw_rad, before.sigma_yaw_rad);
  EXPECT_GT(poses[kFirst + kCount - 1].open_loop_m, 3.0f);
  int relocalised = -1;
  for (int k = kFirst + kCount; k < int(poses.size()) && relocalised < 0; ++k)
    if (poses[std::size_t(k)].localised) relocalised = k;
  ASSERT_GT(relocalised, 0) << "never localised again after the stretch";
  EXPECT_LT(at[std::size_t(relocalised)].sigma_x_m, end.sigma_x_m);

  // The heartbeat while coasting: the pose may be used, its accuracy too, and the open-loop distance
  // it carries grows.
  double last_pose = 0;
  const auto status = read_status(log, last_pose);
  int coasting = 0;
  double open_loop = -1;
  for (const Status& s : status) {
    if (s.s.state != can::PodState::coasting) continue;
    ++coasting;
    EXPECT_TRUE(s.s.pose_valid);
    EXPECT_TRUE(s.s.accuracy_valid);
    EXPECT_GE(s.s.open_loop_distance_m, open_loop - 0.05);  // 0.1 m steps on the bus
    open_loop = s.s.open_loop_distance_m;
  }
  EXPECT_GE(coasting, 4) << "0.75 s of coasting should span several heartbeats";
  EXPECT_GT(open_loop, 2.0);
}

// With its memory locked (MCL_CURRENT | MCL_FUTURE before anything is allocated) the pod keeps the
// mapped bundle pageable: every MADV_DONTNEED of its graph pages succeeds.
TEST(PodRuntime, WithMemoryLockedTheMapStaysPageable) {
  const auto& w = test::PodWorld::get();
  ASSERT_TRUE(w.ok);
  pod::PodOptions o = options("none");
  o.mlock = true;
  o.loops = 3;  // > 256 prefetches: a periodic release after open's
  pod::PodReport r;
  {
    pod::PodRuntime pod;
    ASSERT_TRUE(pod.init(o).ok);
    r = pod.run();
  }  // the destructor unlocks: the rest of this test process is not pinned
  if (!r.memory_locked) GTEST_SKIP() << "mlockall is not permitted here (RLIMIT_MEMLOCK, no CAP_IPC_LOCK)";
  EXPECT_GE(r.map_page_releases, 2u);
  EXPECT_EQ(r.map_page_release_failures, 0u);
  EXPECT_EQ(r.map_unlock_failures, 0u);
  EXPECT_GE(r.localised, r.frames * 9 / 10);
}

// ...and the counter sees the failure it guards against: a locked mapping refuses MADV_DONTNEED.
TEST(PodRuntime, AMapReleaseOnLockedPagesIsCounted) {
  const auto& w = test::PodWorld::get();
  ASSERT_TRUE(w.ok);
  mapstore::MapBundle bundle({});
  ASSERT_TRUE(bundle.open(w.bundle.c_str(), 0).ok());
  EXPECT_EQ(bundle.paging().releases, 1u);  // after open's checks
  EXPECT_EQ(bundle.paging().release_failures, 0u);
  if (::mlock(bundle.mapping(), bundle.mapping_bytes()) != 0) GTEST_SKIP() << "mlock is not permitted here";
  for (int k = 0; k < 256; ++k) (void)bundle.prefetch(0, Eigen::Isometry3d::Identity(), 10);
  EXPECT_EQ(bundle.paging().releases, 2u);
  EXPECT_EQ(bundle.paging().release_failures, 1u);
  EXPECT_EQ(bundle.paging().last_errno, EINVAL);
  ASSERT_EQ(::munlock(bundle.mapping(), bundle.mapping_bytes()), 0);
  for (int k = 0; k < 256; ++k) (void)bundle.prefetch(0, Eigen::Isometry3d::Identity(), 10);
  EXPECT_EQ(bundle.paging().releases, 3u);
  EXPECT_EQ(bundle.paging().release_failures, 1u);
}

// The run's records are fixed in size: the ring keeps the last N; with a pose log every record reaches
// the file (or is counted as dropped), in order.
TEST(PodRecords, TheRingKeepsTheLastRecordsAndTheLogGetsEveryOne) {
  pod::PoseRing ring(8);
  for (std::uint32_t k = 0; k < 20; ++k) ring.push({k, k, 2, true, 0, 0, double(k), 0, 0, 0, 0, 0});
  const auto last = ring.last();
  ASSERT_EQ(last.size(), 8u);
  for (std::uint32_t i = 0; i < 8; ++i) EXPECT_EQ(last[i].frame, 12 + i);

  // Batches that fit the queue, each written out before the next: the file gets every record.
  const std::string path = test::PodWorld::get().dir + "/ring-poses.txt";
  pod::PoseRing logged(64);
  ASSERT_TRUE(logged.open_log(path).ok);
  std::uint32_t k = 0;
  for (int batch = 0; batch < 20; ++batch) {
    for (int i = 0; i < 50; ++i, ++k) logged.push({k, 7, 2, k % 2 == 0, 0, 0, 0.001 * k, -1, 2, 0.1, 0.2, 0.3});
    for (int wait = 0; wait < 10000 && logged.queued() > 0; ++wait) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    ASSERT_EQ(logged.queued(), 0u) << "the writer did not drain the queue within 10 s";
  }
  EXPECT_EQ(logged.dropped(), 0u);
  // Then far more than the queue holds at once: what the writer could not take is dropped and
  // counted, never overwritten, so the file stays in order.
  for (int i = 0; i < 5000; ++i, ++k) logged.push({k, 7, 2, true, 0, 0, 0, 0, 0, 0, 0, 0});
  logged.finish();
  EXPECT_EQ(logged.write_errors(), 0u);
  std::ifstream in(path);
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  EXPECT_EQ(line[0], '#');
  std::uint64_t lines = 0;
  long previous = -1;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    long frame = 0;
    fields >> frame;
    EXPECT_GT(frame, previous) << "out of order: " << line;
    if (lines < 1000) {
      EXPECT_EQ(frame, long(lines)) << "the first 1000 are all there";
    }
    previous = frame;
    ++lines;
  }
  EXPECT_EQ(lines, logged.pushed());
  EXPECT_EQ(lines + logged.dropped(), std::uint64_t(k));
}

TEST(PodRecords, LatencyHistogramIsExactToItsBinWidth) {
  pod::LatencyHistogram h(100, 50);  // 0.1 ms bins up to 50 ms
  std::vector<double> samples;
  std::uint64_t x = 12345;
  for (int i = 0; i < 10001; ++i) {
    x = x * 6364136223846793005ull + 1442695040888963407ull;
    const double ms = double(x >> 40) / double(1ull << 24) * 30.0 + (i % 97 == 0 ? 40 : 0);
    samples.push_back(ms);
    h.add(ms);
  }
  h.add(75.25);  // beyond the range: the last bin, and the exact maximum
  samples.push_back(75.25);
  std::sort(samples.begin(), samples.end());
  const auto exact = [&](double q) { return samples[std::min(samples.size() - 1, std::size_t(q * double(samples.size())))]; };
  EXPECT_EQ(h.count(), samples.size());
  for (double q : {0.0, 0.5, 0.9, 0.99}) {
    EXPECT_GE(h.quantile_ms(q), exact(q)) << q;
    EXPECT_LE(h.quantile_ms(q), exact(q) + h.bin_ms()) << q;
  }
  EXPECT_EQ(h.max_ms(), 75.25);
  EXPECT_EQ(h.quantile_ms(1.0), 75.25);
  EXPECT_EQ(pod::LatencyHistogram(100, 50).quantile_ms(0.5), 0.0);
}

// What init allocates for the records is what the configuration's memory budget says.
TEST(PodRecords, TheBudgetCountsTheRecords) {
  config::PodConfig c;
  c.pod.pose_records = 1000;
  c.pod.latency_bin_us = 20;
  c.pod.latency_range_ms = 300;
  EXPECT_EQ(config::pod_memory_budget(c).records, pod::PodRuntime::record_bytes(1000, 20, 300));
  const pod::PodOptions o = pod::options_from_config(c);
  EXPECT_EQ(o.pose_records, 1000u);
  EXPECT_EQ(o.latency_bin_us, 20u);
  EXPECT_EQ(o.latency_range_ms, 300u);
}

// The pipeline's coasting parameters and the clock come from the one configuration.
TEST(PodRecords, ClockAndCoastingAreConfigured) {
  const pod::PodOptions d = pod::default_options();
  const pipeline::PipelineConfig p;
  EXPECT_FALSE(d.virtual_clock);
  EXPECT_EQ(d.pipeline.coast_sigma_fraction, p.coast_sigma_fraction);
  EXPECT_EQ(d.pipeline.coast_sigma_m, p.coast_sigma_m);
  EXPECT_EQ(d.pipeline.coast_sigma_deg, p.coast_sigma_deg);
  config::PodConfig c;
  std::string error;
  ASSERT_TRUE(config::apply_override("pod.clock=virtual", c, error)) << error;
  ASSERT_TRUE(config::apply_override("pipeline.coast_sigma_m=0.5", c, error)) << error;
  EXPECT_FALSE(config::apply_override("pod.clock=sundial", c, error));
  EXPECT_NE(error.find("wall|virtual"), std::string::npos) << error;
  const pod::PodOptions o = pod::options_from_config(c);
  EXPECT_TRUE(o.virtual_clock);
  EXPECT_EQ(o.pipeline.coast_sigma_m, 0.5);
  {  // dub4 run --clock virtual
    char a0[] = "--map", a1[] = "m.dub4map", a2[] = "--camera", a3[] = "log:x", a4[] = "--clock", a5[] = "virtual";
    char* argv[] = {a0, a1, a2, a3, a4, a5};
    pod::PodOptions parsed;
    bool json = false;
    ASSERT_TRUE(pod::parse_run_options(6, argv, parsed, json, error)) << error;
    EXPECT_TRUE(parsed.virtual_clock);
  }
}
