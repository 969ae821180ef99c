#pragma once
// The per-frame localisation pipeline (thesis fig. 7.x): stereo frame -> VO -> the live features ->
// prefetch of the map around the robot -> ranked attempts on the worker pool -> the pose relative to
// a map node. Everything is allocated by the constructor and open_map(); process() allocates nothing.
// The pod runtime and dub4-eval both run this, so what is evaluated is what the pod does.
#include <Eigen/Geometry>
#include <atomic>
#include <memory>
#include <semaphore>
#include <thread>
#include <vector>

#include "core/camera/stereo_calib.h"
#include "core/localise/localiser.h"
#include "core/localise/point_cues.h"
#include "core/patch/acf.h"
#include "core/vo/visual_odometry.h"
#include "firmware/runtime/frame_clock.h"
#include "firmware/runtime/localisation_runner.h"
#include "mapstore/map_bundle.h"

namespace dub4::pipeline {

// The patch cue (thesis ch. 6): the live left image's ACF channels, for the detectors of the places in
// the map. Computed only when the map has patches; matched as LocaliserConfig::match.patch says.
struct PatchCueConfig {
  bool enabled = true;
  AcfConfig acf;
};

struct PipelineConfig {
  VoConfig vo;
  PointCueConfig cues;     // which point cues the localiser matches (BRIEF-gray is VO's own)
  PatchCueConfig patches;
  int camera_channels = 3;  // 1: a monochrome camera, the invariant cues are off
  // Extract the invariant cues (and the ACF channels) on a thread of their own while VO runs (same
  // output, less latency).
  bool cue_thread = true;
  LocaliserConfig localiser;
  mapstore::BundleCapacity bundle;  // as the pod configuration (firmware/config/pod.yml) defaults it
  runtime::PoolConfig pool;
  double prefetch_margin_m = 5;  // beyond the search radius: the robot moves before the next prefetch
  // When VO fails the robot is assumed to keep the last good VO motion (constant velocity), with this
  // much added uncertainty per frame (1 sigma): its share of the last motion, plus a floor.
  double coast_sigma_fraction = 0.2;  // of the last motion's translation and rotation
  double coast_sigma_m = 0.02, coast_sigma_deg = 0.2;
  // After this long with VO failing (the camera covered, blinded or broken) the constant-velocity pose
  // is a guess: the localiser is LOST with no prior and only place recognition can find the robot
  // again (Localiser::lose()). 0: never.
  double lost_after_blind_s = 1.0;
};

struct FrameOutput {
  VoResult vo;
  runtime::FrameLocalisation loc;
  Eigen::Isometry3d motion = Eigen::Isometry3d::Identity();  // T_k_km1 fed to the localiser
  Eigen::Matrix<double, 6, 6> motion_cov = Eigen::Matrix<double, 6, 6>::Zero();  // its covariance
  bool constant_velocity = false;                              // VO failed: motion is the last good one
  std::uint32_t node_before = 0;                               // localiser's node before this frame
  Eigen::Isometry3d T_before = Eigen::Isometry3d::Identity();  // its prior pose at this frame
  Eigen::Matrix<double, 6, 6> cov_before = Eigen::Matrix<double, 6, 6>::Zero();  // that prior's covariance
  bool map_fault = false;                                      // a node record was bad, I/O failed or the map was lost
};

class FramePipeline {
 public:
  // localiser capacities are raised to fit the pool (max_workers >= N_p, max_attempts >= N_p * N_r).
  FramePipeline(const StereoCalib& calib, const PipelineConfig& cfg);
  ~FramePipeline();

  // Opens the bundle (checked against this camera's calibration) and loads its path memory.
  mapstore::BundleStatus open_map(const char* path);
  void seed(std::uint32_t node, const Eigen::Isometry3d& T_node_robot) { loc_->seed(node, T_node_robot); }
  // Where localisation starts (after open_map): on `node`, or, for node < 0, wherever place recognition
  // finds the robot (node 0 when the map has no vocabulary). False when the node is outside the map.
  bool start(std::int64_t node);
  // The camera jumped (a replayed log restarts): forget VO's previous frame and start again.
  void restart(std::int64_t node) {
    vo_.reset();
    have_motion_ = false;
    blind_frames_ = 0;
    start(node);
  }

  // t_in: when the frame came in (the wall clock's reference; ignored by the virtual clock).
  const FrameOutput& process(ConstImageU8 left, ConstImageU8 right, std::uint64_t frame_index,
                             const runtime::FrameClock& clock, runtime::Clock::time_point t_in);
  // A frame the camera delivered but that could not be read (truncated, empty, garbage, wrong size):
  // no VO, no cues, no attempts. The pose coasts over it on the constant-velocity model as when VO
  // fails (it counts towards lost_after_blind_s), and VO is told of the gap (VisualOdometry::skip), so
  // the next frame's VO motion is relative to where the guess put this one. vo.status is BadInput.
  const FrameOutput& coast(std::uint64_t frame_index, const runtime::FrameClock& clock);
  // This frame's features of every cue, with their stereo landmarks (what a map node would keep); none
  // after coast() (no image: an experience's node laid there keeps no landmarks, never the last frame's).
  CueFrameView features() const { return have_features_ ? cues_.view() : CueFrameView{}; }
  const PointCues& cues() const { return cues_; }
  // The patch cue runs: enabled, and the map has patches.
  bool patches_active() const { return patches_on_; }
  mapstore::MapBundle& bundle() { return bundle_; }
  Localiser& localiser() { return *loc_; }
  const mapstore::BundleStatus& last_map_problem() const { return map_problem_; }
  // The bundle file shrank under the pod (MapBundle::damaged): from that frame on, nothing reads the
  // map; frames still run VO, and FrameOutput::loc is left empty (the caller reports FAULT).
  bool map_unusable() const { return bundle_.damaged(); }

 private:
  class BundleLandmarks;
  static LocaliserConfig fitted(LocaliserConfig c, const runtime::PoolConfig& pool, std::uint32_t max_nodes);

  void cue_thread_main();
  void map_lost();      // this frame's output when the bundle turned out damaged
  void carry_motion();  // out_.motion from out_.vo: VO's, or the constant-velocity model's
  void lose_when_blind(const runtime::FrameClock& clock);
  void compute_acf(ConstImageU8 left);  // this frame's ACF view when the patch cue runs, else empty

  PipelineConfig cfg_;
  StereoCalib calib_;
  VisualOdometry vo_;
  PointCues cues_;
  // The invariant half of the cues runs here during VO when cue_thread is set: the frame thread hands
  // over the pair (go_), VO and the gray half run, then it waits for done_. Started at construction.
  std::thread cue_thread_;
  std::binary_semaphore go_{0}, done_{0};
  std::atomic<bool> quit_{false};
  ConstImageU8 job_left_, job_right_;
  bool invariant_on_thread_ = false;
  std::unique_ptr<AcfExtractor> acf_;  // when the patch cue is enabled
  std::vector<std::uint8_t> acf_buf_;
  AcfView acf_view_;
  bool patches_on_ = false;
  mapstore::MapBundle bundle_;
  std::unique_ptr<BundleLandmarks> source_;
  std::unique_ptr<Localiser> loc_;
  std::unique_ptr<runtime::LocalisationRunner> runner_;
  std::vector<PathEdge> path_scratch_;
  FrameOutput out_;
  mapstore::BundleStatus map_problem_;
  bool have_motion_ = false;  // last_motion_ holds VO's last good motion
  bool have_features_ = false;  // the last frame was processed (not coasted): cues_ holds its features
  int blind_frames_ = 0;      // consecutive frames VO failed
  Eigen::Isometry3d last_motion_ = Eigen::Isometry3d::Identity();
};

}  // namespace dub4::pipeline
