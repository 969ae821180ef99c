#include "firmware/pod/pod_runtime.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <new>
#include <stdexcept>

#include "hal/can/can_bus_factory.h"

namespace dub4::pod {
namespace {

using Clock = std::chrono::steady_clock;
std::int64_t now_ns() { return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count(); }

can::PodState pod_state(LocaliserState s, bool ever_localised) {
  switch (s) {
    case LocaliserState::Uninitialised: return can::PodState::init;
    case LocaliserState::Tracking: return can::PodState::tracking;
    case LocaliserState::Coasting: return ever_localised ? can::PodState::coasting : can::PodState::searching;
    case LocaliserState::Lost: return ever_localised ? can::PodState::lost : can::PodState::searching;
  }
  return can::PodState::fault;
}

}  // namespace

void PodRuntime::stop_status_thread() {
  {
    std::lock_guard<std::mutex> lock(status_mutex_);
    status_stop_.store(true);
  }
  status_wake_.notify_all();
  if (status_thread_.joinable()) status_thread_.join();
}

PodRuntime::~PodRuntime() {
  stop_status_thread();
  if (poses_) poses_->finish();
  // Destroy what holds threads and mappings while the lock is on, then give the process its memory back.
  recorder_.reset();
  journal_.reset();
  pipe_.reset();
  if (memory_locked_ && ::munlockall() != 0)
    std::fprintf(stderr, "dub4: warning: munlockall failed (%s)\n", std::strerror(errno));
}

std::uint64_t PodRuntime::record_bytes(std::uint32_t pose_records, std::uint32_t latency_bin_us, std::uint32_t latency_range_ms) {
  return PoseRing::bytes(pose_records) + LatencyHistogram::bytes(latency_bin_us, latency_range_ms);
}

long PodRuntime::rss_kib() {
  // /proc/self/statm via raw syscalls into a stack buffer: no stdio, no heap on the frame path.
  const int fd = ::open("/proc/self/statm", O_RDONLY | O_CLOEXEC);
  if (fd < 0) return -1;
  char buf[128];
  const ssize_t n = ::read(fd, buf, sizeof buf - 1);
  ::close(fd);
  if (n <= 0) return -1;
  buf[n] = 0;
  long size = 0, resident = 0;
  if (std::sscanf(buf, "%ld %ld", &size, &resident) != 2) return -1;
  return resident * (::sysconf(_SC_PAGESIZE) / 1024);
}

hal::Status PodRuntime::init(const PodOptions& o) {
  try {
    return init_unguarded(o);
  } catch (const std::bad_alloc&) {
    return hal::Status::error("out of memory at init allocating %s (%llu bytes by the capacities' budget; "
                              "pod.memory_ceiling_mb bounds it, the system had less)",
                              init_stage_, (unsigned long long)init_stage_bytes_);
  } catch (const std::length_error& e) {
    return hal::Status::error("cannot allocate at init: %s (%s, %llu bytes by the budget)", e.what(), init_stage_,
                              (unsigned long long)init_stage_bytes_);
  }
}

hal::Status PodRuntime::init_unguarded(const PodOptions& o) {
  opt_ = o;
  period_s_ = 1.0 / (o.rate_hz > 0 ? o.rate_hz : 16.0);
  // Before anything is allocated or any thread starts: what exists now and every later mapping (heap,
  // buffers, thread stacks) is locked as it is made. The map bundle munlocks its own mapping right
  // after mmap, so its graph pages stay pageable and its periodic MADV_DONTNEED can drop them.
  if (o.mlock && !memory_locked_) {
    if (::mlockall(MCL_CURRENT | MCL_FUTURE) == 0) memory_locked_ = true;
    else std::fprintf(stderr, "dub4: warning: mlockall failed (%s): memory may be paged out under pressure\n", std::strerror(errno));
  }
  if (o.camera.rfind("log:", 0) != 0) return hal::Status::error("camera '%s': expected log:DIR", o.camera.c_str());
  if (auto st = hal::RectifyingSource::open(o.camera.substr(4), camera_); !st) return st;
  const StereoCalib& c = camera_.calib();
  init_stage("the camera frame buffers", 2 * std::uint64_t(c.width) * std::uint64_t(c.height) * std::uint64_t(camera_.channels()));
  left_.assign(std::size_t(c.width) * c.height * camera_.channels(), 0);
  right_.assign(left_.size(), 0);
  if (auto st = hal::open_can_bus(o.can, bus_); !st) return st;
  publisher_ = std::make_unique<CanPublisher>(bus_.get());
  pipeline::PipelineConfig pc = o.pipeline;
  pc.camera_channels = camera_.channels();
  init_stage("the frame pipeline (map cache, localiser, VO, cues)", o.budget_pipeline_bytes);
  pipe_ = std::make_unique<pipeline::FramePipeline>(c, pc);
  const mapstore::BundleStatus ms = pipe_->open_map(o.map_path.c_str());
  if (!ms) {
    std::snprintf(map_error_, sizeof map_error_, "%s", ms.message);
    std::fprintf(stderr, "dub4: map fault: %s\n", ms.message);
    faults_.store(ms.error == mapstore::BundleError::CalibrationMismatch ? can::kFaultMapError | can::kFaultCalibrationError
                                                                        : can::kFaultMapError);
    state_.store(std::uint8_t(can::PodState::fault));
  } else {
    map_revision_ = std::uint16_t(std::min<std::uint64_t>(pipe_->bundle().header().map_revision, 0xFFFE));
    pipe_->bundle().set_record_fault_sink(&PodRuntime::record_fault, this);
    if (!pipe_->start(o.start_node))
      return hal::Status::error("start node %lld is outside the map (%u nodes)", (long long)o.start_node,
                                pipe_->bundle().header().node_count);
    state_.store(std::uint8_t(can::PodState::searching));
    if (!o.journal.empty()) {
      journal::JournalCapacity jc = o.journal_capacity;
      jc.max_landmarks_per_node = std::max(jc.max_landmarks_per_node, pipe_->cues().capacity());
      init_stage("the journal's experience slots and path rings", o.budget_journal_bytes);
      journal_ = std::make_unique<journal::PodJournal>(jc);
      if (auto st = journal_->open(o.journal, pipe_->bundle().header().map_revision, c, "pod"); !st) {
        // No journal: the pod still localises; it just cannot learn on this drive.
        std::fprintf(stderr, "dub4: warning: journal: %s (no new experiences this drive)\n", st.message);
        faults_.fetch_or(can::kFaultJournalError);
        journal_.reset();
      } else {
        recorder_ = std::make_unique<JournalRecorder>(*journal_, pipe_->bundle(), o.min_experience_m, pipe_->cues().capacity());
      }
    }
  }
  // The run's records: fixed capacities from the configuration, whatever the run's length.
  init_stage("the run's records (pose ring, latency histogram)", o.budget_records_bytes);
  poses_ = std::make_unique<PoseRing>(o.pose_records);
  latency_ = std::make_unique<LatencyHistogram>(o.latency_bin_us, o.latency_range_ms);
  loop_rss_.assign(std::size_t(std::max(1, o.loops)), 0);
  if (!o.pose_log.empty())
    if (auto st = poses_->open_log(o.pose_log); !st) return st;
  status_thread_ = std::thread([this] { status_loop(); });
  return hal::Status::success();
}

void PodRuntime::record_fault(void* self, std::uint32_t, const mapstore::BundleStatus& fault) {
  auto* pod = static_cast<PodRuntime*>(self);
  const int n = pod->map_record_faults_.fetch_add(1) + 1;
  pod->faults_.fetch_or(can::kFaultMapError);
  // The message names the node and the check ("node 17: record checksum mismatch").
  pod->map_log_.log(now_ns(), "%s: %s; the node is left out (%d bad records so far)", bundle_error_name(fault.error),
                    fault.message, n);
}

void PodRuntime::lose_map() {
  std::snprintf(map_error_, sizeof map_error_, "%s", pipe_->bundle().damage().message);
  std::fprintf(stderr, "dub4: map fault: %s; localisation stops, the pod keeps publishing status (FAULT)\n", map_error_);
  faults_.fetch_or(can::kFaultMapError);
  state_.store(std::uint8_t(can::PodState::fault));
  inliers_.store(-1);
  vo_measured_.store(false);
}

can::StatusMessage PodRuntime::status_now() const {
  can::StatusMessage s;
  s.state = can::PodState(state_.load());
  s.faults = faults_.load();
  const std::int64_t now = now_ns(), last_frame = last_frame_ns_.load(), last_pose = last_pose_ns_.load();
  if (last_frame != 0 && double(now - last_frame) * 1e-9 > opt_.sensor_timeout_periods * period_s_)
    s.faults |= can::kFaultSensorTimeout;
  if (!publisher_->healthy()) s.faults |= can::kFaultCanError;
  // Sticky for the drive: once an experience is lost the map will not learn all of this drive.
  if (journal_ && (!journal_->healthy() || journal_->counters().experiences_dropped > 0)) s.faults |= can::kFaultJournalError;
  // A pose is sent in TRACKING, COASTING and LOST; it may be used in the first two. Its sigmas always
  // describe it (while coasting or lost they are the covariance grown by every motion since the last
  // fix), so they are valid whenever a pose is sent. Velocity is VO's measurement: not while VO fails
  // and the pod coasts on the constant-velocity model.
  s.pose_valid = s.state == can::PodState::tracking || s.state == can::PodState::coasting;
  s.accuracy_valid = s.pose_valid || s.state == can::PodState::lost;
  s.velocity_valid = last_frame != 0 && vo_measured_.load() && s.accuracy_valid;
  s.inlier_count = inliers_.load();
  s.open_loop_distance_m = open_loop_m_.load();
  s.pose_age_s = last_pose ? double(now - last_pose) * 1e-9 : NAN;
  s.deadline_misses = deadline_misses_.load();
  s.bad_frames = bad_frames_.load();
  s.consecutive_bad_frames = consecutive_bad_frames_.load();
  s.bad_frame = s.consecutive_bad_frames > 0;
  s.map_record_faults = map_record_faults_.load();
  return s;
}

void PodRuntime::status_loop() {
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / opt_.status_rate_hz));
  auto next = Clock::now();
  while (!status_stop_.load()) {
    can::StatusMessage s = status_now();
    s.bad_frame = bad_frame_since_status_.exchange(false) || s.bad_frame;  // none is missed between heartbeats
    publisher_->publish_status(s);
    next += period;
    std::unique_lock<std::mutex> lock(status_mutex_);
    status_wake_.wait_until(lock, next, [this] { return status_stop_.load(); });
  }
}

PodReport PodRuntime::run() {
  PodReport rep;
  const StereoCalib& c = camera_.calib();
  const int ch = camera_.channels();
  const ImageU8 lv = make_view(left_.data(), c.width, c.height, ch), rv = make_view(right_.data(), c.width, c.height, ch);
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(period_s_));
  const double budget_hz = opt_.rate_hz > 0 ? opt_.rate_hz : 16.0;
  const runtime::FrameClock clock = opt_.virtual_clock ? runtime::FrameClock::virtual_clock(budget_hz, opt_.publish_margin_ms)
                                                       : runtime::FrameClock::wall(budget_hz, opt_.publish_margin_ms);
  const auto t0 = Clock::now();
  bool ever_localised = false;
  int bad_run = 0;  // unreadable frames in a row
  bool map_replaced = false;  // map.path names a new bundle (said once)
  const int n_frames = camera_.frame_count() * std::max(1, opt_.loops);
  for (int k = 0; k < n_frames; ++k) {
    if (opt_.rate_hz > 0) std::this_thread::sleep_until(t0 + k * period);
    const auto t_in = Clock::now();
    const int i = k % camera_.frame_count();
    // A frame that cannot be read is skipped: counted, logged (rate-limited), coasted over. Only a run
    // of max_consecutive_bad_frames ends the run; the camera delivered it, so no sensor timeout.
    const hal::Status read = camera_.read_frame(i, lv, rv);
    last_frame_ns_.store(now_ns());
    if (!read) {
      ++rep.bad_frames;
      ++bad_run;
      rep.bad_frames_max_run = std::max(rep.bad_frames_max_run, bad_run);
      bad_frames_.store(rep.bad_frames);
      consecutive_bad_frames_.store(bad_run);
      bad_frame_since_status_.store(true);
      if (opt_.max_consecutive_bad_frames > 0 && bad_run >= opt_.max_consecutive_bad_frames) {
        std::fprintf(stderr, "dub4: camera: %d unreadable frames in a row (pipeline.max_consecutive_bad_frames %d), "
                     "the last: %s; stopping\n", bad_run, opt_.max_consecutive_bad_frames, read.message);
        rep.stopped_on_bad_frames = true;
        break;
      }
      camera_log_.log(now_ns(), "frame %d skipped, coasting over it (%d in a row, %d in all): %s", i, bad_run,
                      rep.bad_frames, read.message);
    } else if (bad_run > 0) {
      bad_run = 0;
      consecutive_bad_frames_.store(0);
    }
    if (k > 0 && i == 0) pipe_->restart(opt_.start_node);  // the replayed log starts over
    frames_done_.store(k + 1);
    // The map update protocol (docs/HARDENING.md): a new bundle renamed over map.path leaves this
    // pod on the one it opened, until its next start. Said once; one stat(2) every 16 frames.
    if (!map_replaced && k % 16 == 15 && pipe_->bundle().is_open() && !pipe_->map_unusable() &&
        pipe_->bundle().replaced_on_disk(opt_.map_path.c_str())) {
      map_replaced = true;
      map_log_.log(now_ns(), "%s now names another bundle (a new map renamed over it): this run keeps the one it "
                   "opened (revision %u); the new one is used from the next start", opt_.map_path.c_str(), unsigned(map_revision_));
    }
    const bool faulted = can::PodState(state_.load()) == can::PodState::fault;
    if (faulted) continue;  // no map: nothing to localise against; status keeps saying why
    const pipeline::FrameOutput& f = read ? pipe_->process(as_const(lv), as_const(rv), std::uint64_t(k), clock, t_in)
                                          : pipe_->coast(std::uint64_t(k), clock);
    if (pipe_->map_unusable()) {  // the bundle shrank under the pod (MapBundle::guarded)
      lose_map();
      continue;
    }
    const LocaliserOutput& out = f.loc.out;
    ever_localised = ever_localised || out.localised;
    const can::PodState ps = pod_state(out.state, ever_localised);
    state_.store(std::uint8_t(ps));
    if (f.map_fault) faults_.fetch_or(can::kFaultMapError);
    // The recorder names map nodes from the mapped node table: guarded as the pipeline's reads are.
    if (recorder_ && !pipe_->bundle().guarded([&] { recorder_->frame(camera_.log().time(i), f, pipe_->features()); })) {
      lose_map();
      continue;
    }
    inliers_.store(out.localised ? out.inliers : -1);
    open_loop_m_.store(out.open_loop_m);
    vo_measured_.store(f.vo.status == VoStatus::Ok);
    can::PoseMessage pose = message_pose(out.T_node_robot);
    if (ps != can::PodState::init && ps != can::PodState::searching) {
      const Eigen::Isometry3d T_prev_this = f.motion.inverse();
      const Eigen::Vector3d v = T_prev_this.translation() / period_s_;
      const double yaw_rate = std::atan2(T_prev_this.linear()(1, 0), T_prev_this.linear()(0, 0)) / period_s_;
      pose.node_id = out.node;
      pose.map_revision = map_revision_;
      // The covariance is valid every frame: the match's when localised, grown by every motion since
      // when coasting or lost, so the vehicle sees the uncertainty grow.
      publisher_->publish_pose(pose, message_accuracy(out.T_node_robot, out.covariance), v, yaw_rate);
      last_pose_ns_.store(now_ns());
    }
    const auto t_out = Clock::now();
    const double latency_ms = std::chrono::duration<double, std::milli>(t_out - t_in).count();
    latency_->add(latency_ms);
    poses_->push({std::uint32_t(k), out.node, std::uint8_t(ps), out.localised, float(out.open_loop_m), float(latency_ms),
                  pose.x_m, pose.y_m, pose.z_m, pose.roll_rad, pose.pitch_rad, pose.yaw_rad});
    const bool late = !clock.is_virtual() && t_out > t_in + period;  // virtual: only skipped rounds count
    rep.frames_late += late;
    rep.rounds_skipped += f.loc.rounds.rounds_skipped_for_deadline;
    if (late || f.loc.rounds.deadline_missed()) deadline_misses_.fetch_add(1);
    rep.unlocalised_cut += !out.localised && f.loc.rounds.deadline_missed();
    rep.constant_velocity += f.constant_velocity;
    rep.localised += out.localised;
    ++rep.frames;
    if (rep.frames == 100) rep.rss_kib_frame100 = rss_kib();
    if ((k + 1) % camera_.frame_count() == 0) loop_rss_[std::size_t(k / camera_.frame_count())] = rss_kib();
  }
  rep.rss_kib_end = rss_kib();
  camera_log_.flush();
  map_log_.flush();
  rep.map_record_faults = std::uint64_t(map_record_faults_.load());
  // The camera has stopped: the heartbeat goes on (and soon flags the timeout) for linger_s.
  if (opt_.linger_s > 0) std::this_thread::sleep_for(std::chrono::duration<double>(opt_.linger_s));
  stop_status_thread();
  publisher_->publish_status(status_now());
  rep.deadline_misses = deadline_misses_.load();
  rep.latency_ms_median = latency_->quantile_ms(0.5);
  rep.latency_ms_p99 = latency_->quantile_ms(0.99);
  rep.latency_ms_max = latency_->max_ms();
  rep.latency_bin_ms = latency_->bin_ms();
  poses_->finish();
  rep.poses_dropped = poses_->dropped();
  rep.pose_log_errors = poses_->write_errors();
  rep.memory_locked = memory_locked_;
  if (pipe_->bundle().is_open()) {
    const mapstore::PagingCounters& pc = pipe_->bundle().paging();
    rep.map_page_releases = pc.releases;
    rep.map_page_release_failures = pc.release_failures;
    rep.map_unlock_failures = pc.unlock_failures;
  }
  if (recorder_) recorder_->finish();
  if (journal_) {
    journal_->flush();
    const auto jc = journal_->counters();
    rep.experiences_written = jc.experiences_written;
    rep.experiences_dropped = jc.experiences_dropped;
    rep.path_edges_written = jc.path_edges_written;
  }
  rep.can_frames = publisher_->frames_written();
  rep.can_errors = publisher_->write_errors();
  rep.final_state = can::PodState(state_.load());
  rep.faults = status_now().faults;
  return rep;
}

}  // namespace dub4::pod
