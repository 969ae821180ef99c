#pragma once
// The frame's point cues (thesis §7.2, fig. 7.3): BRIEF and SURF, each on the grayscale image and on
// the illumination-invariant image (§2.5), every feature with its stereo landmark. BRIEF-gray is VO's
// own features (VO tracks on it); the other three are extracted here from the same stereo pair. What
// the localiser matches, what a map node stores and what the pod journal records all come from this
// one place. Everything is allocated by the constructor; extract() allocates nothing.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/camera/stereo_calib.h"
#include "core/common/fixed_vector.h"
#include "core/features/fast.h"
#include "core/features/grid_bucketing.h"
#include "core/features/surf.h"
#include "core/image/blur.h"
#include "core/image/illumination_invariant.h"
#include "core/localise/node_matcher.h"
#include "core/vo/stereo_depth.h"
#include "core/vo/visual_odometry.h"

namespace dub4 {

struct PointCueConfig {
  // Which cues are extracted (index: FeatureType 0..3) and how many features each keeps per frame,
  // which is also the most a map node stores of it. brief-gray is VO's (VoConfig::max_features caps it).
  bool enabled[kPointCueCount] = {true, true, true, true};
  int capacity[kPointCueCount] = {1500, 600, 300, 300};
  // BRIEF on the invariant image: FAST, bucketing, smoothing as VO does on the grayscale one.
  FastConfig fast{20, 16, true, true, 5, 50, 0.2f};  // adaptive, as VO's: the invariant image has low contrast
  BucketConfig buckets{12, 8, 6};
  BlurConfig blur;
  // SURF (both images).
  SurfConfig surf;
  StereoDepthConfig stereo;
  // 8-bit invariant image: 128 + gain * F (illumination_invariant_u8); alpha comes from the calibration.
  float invariant_gain = 64;
  float invariant_floor = 0.5f;
  // Stereo points further than this from the vehicle count as without depth (a node does not keep
  // them): at a few pixels of disparity their depth is too poor to localise with, and the matcher
  // does not try landmarks beyond NodeMatchConfig::max_range_m of the live camera anyway.
  float max_landmark_range_m = 60;
};

// The SURF extractor configuration of SURF cue t (SurfGray or SurfInvariant): cfg.surf with
// max_keypoints = the cue's capacity (at least 1). What PointCues extracts with, and what host tools
// that describe images as the pod's SURF cue does (dub4-place) use.
SurfConfig surf_cue_config(const PointCueConfig& cfg, FeatureType t);

// The cues' features of one frame: live[i] (image position, cue, descriptor) and landmark[i], its
// stereo point in the frame's vehicle coordinates (w = 0: no stereo depth). Grouped by cue, in cue order.
struct CueFrameView {
  int count = 0;
  const LiveFeature* live = nullptr;
  const Eigen::Vector4f* landmark = nullptr;
};

class PointCues {
 public:
  // channels: the camera's (1 = monochrome: the invariant cues are off, see invariant_available()).
  PointCues(const StereoCalib& calib, const PointCueConfig& cfg, int channels);
  ~PointCues();
  PointCues(const PointCues&) = delete;
  PointCues& operator=(const PointCues&) = delete;
  // What the constructor allocates for this configuration and camera (the pod's memory budget).
  static std::uint64_t buffer_bytes(const StereoCalib& calib, const PointCueConfig& cfg, int channels);

  // The cues this extractor produces: enabled in the config and possible with this camera.
  bool active(FeatureType t) const;
  // False on a monochrome camera (or one without an invariance alpha): the invariant cues are off.
  bool invariant_available() const { return invariant_ok_; }
  // Largest feature count of one frame, over all active cues.
  int capacity() const { return int(live_.capacity()); }

  // left/right: the stereo pair VO was given for this frame; vo: VO's view of it (VoFrameView).
  void extract(ConstImageU8 left, ConstImageU8 right, const VoFrameView& vo) {
    extract_invariant(left, right);
    extract_gray(left, right, vo);
    combine();
  }
  // The same in two halves with separate buffers, which a caller may run at the same time on two
  // threads (the pod runs the invariant half while VO runs), then combine() once both are done:
  // - extract_invariant: brief-inv and surf-inv; needs only the colour pair;
  // - extract_gray: brief-gray (VO's features) and surf-gray; needs VO's view of this frame.
  void extract_invariant(ConstImageU8 left, ConstImageU8 right);
  void extract_gray(ConstImageU8 left, ConstImageU8 right, const VoFrameView& vo);
  void combine();  // every cue's features in cue order into view(); the range rule

  CueFrameView view() const { return {int(live_.size()), live_.data(), landmark_.data()}; }
  int count(FeatureType t) const { return count_[int(t)]; }

 private:
  struct Sizes;
  struct Half;  // one half's scratch: keypoints, SURF, stereo matches, smoothing
  PointCues(const StereoCalib& calib, const PointCueConfig& cfg, int channels, const Sizes& sizes);
  void add_surf(Half& h, FeatureType t, ConstImageU8 left, ConstImageU8 right, ConstImageU8 smooth_l, ConstImageU8 smooth_r);
  void add_landmarks(Half& h, FeatureType t, ConstImageU8 left, ConstImageU8 right, ConstImageU8 smooth_l,
                     ConstImageU8 smooth_r);

  PointCueConfig cfg_;
  StereoCalib calib_;
  StereoGeometry geom_;
  bool on_[kPointCueCount] = {};
  bool invariant_ok_ = false;
  InvariantConfig inv_cfg_;
  InvariantTables inv_tables_;
  BriefPattern pattern_;
  int w_, h_;
  std::vector<std::uint8_t> inv_l_, inv_r_, smooth_il_, smooth_ir_;
  std::unique_ptr<Half> gray_half_, inv_half_;
  // Each cue's features of this frame (written by its half), then all of them in cue order.
  BoundedVector<LiveFeature> cue_live_[kPointCueCount];
  BoundedVector<Eigen::Vector4f> cue_landmark_[kPointCueCount];
  BoundedVector<LiveFeature> live_;
  BoundedVector<Eigen::Vector4f> landmark_;
  int count_[kFeatureTypeCount] = {};
};

// Calls emit(const MapLandmark&) for each feature a map node keeps (those with stereo depth), in
// frame order; stops early when emit returns false. One definition for the host's map builder and the
// pod's journal.
template <typename Emit>
void for_each_node_landmark(const CueFrameView& f, Emit&& emit) {
  for (int k = 0; k < f.count; ++k) {
    if (f.landmark[k].w() == 0) continue;
    MapLandmark l;
    l.X = f.landmark[k];
    l.type = f.live[k].type;
    l.descriptor = f.live[k].descriptor;
    if (!emit(l)) return;
  }
}

}  // namespace dub4
