#include "core/localise/point_cues.h"

#include <algorithm>
#include <cmath>

#include "core/features/brief.h"
#include "core/image/grayscale.h"

namespace dub4 {
namespace {

// Which channel holds the shortest, middle and longest wavelength (eq. 2.45's R1, R2, R3).
InvariantConfig invariant_config(const StereoCalib& c, float floor) {
  InvariantConfig ic;
  int order[3] = {0, 1, 2};
  std::sort(order, order + 3, [&c](int a, int b) { return c.channel_wavelength_nm[std::size_t(a)] < c.channel_wavelength_nm[std::size_t(b)]; });
  ic.channel_short = order[0];
  ic.channel_mid = order[1];
  ic.channel_long = order[2];
  ic.alpha = c.invariance_alpha;
  ic.floor = floor;
  return ic;
}

bool invariant_possible(const StereoCalib& calib, int channels) {
  return channels == 3 && calib.invariance_alpha > 0 && calib.invariance_alpha < 1;
}

bool cue_on(const PointCueConfig& cfg, int t, bool invariant_ok) {
  return cfg.enabled[t] && cfg.capacity[t] > 0 && (invariant_ok || !is_invariant(FeatureType(t)));
}

}  // namespace

// Every buffer's size, from the configuration and the camera: the constructor allocates exactly these,
// and buffer_bytes() adds them up for the memory budget.
struct PointCues::Sizes {
  bool on[kPointCueCount] = {};
  bool gray = false, inv = false, smooth_gray = false, fast = false, surf = false;
  std::size_t px = 0, raw = 1, kps = 1, surf_kps = 1, live = 1, blur = 0;
  SurfConfig surf_cfg;

  Sizes(const StereoCalib& calib, const PointCueConfig& cfg, int channels) {
    const bool inv_ok = invariant_possible(calib, channels);
    int total = 0, kp = 0, skp = 0;
    for (int t = 0; t < kPointCueCount; ++t) {
      on[t] = cue_on(cfg, t, inv_ok);
      if (!on[t]) continue;
      total += cfg.capacity[t];
      if (t != int(FeatureType::BriefGray)) kp = std::max(kp, cfg.capacity[t]);
      if (is_surf(FeatureType(t))) skp = std::max(skp, cfg.capacity[t]);
    }
    px = std::size_t(std::max(calib.width, 0)) * std::size_t(std::max(calib.height, 0));
    gray = channels == 3;
    inv = on[int(FeatureType::BriefInvariant)] || on[int(FeatureType::SurfInvariant)];
    smooth_gray = on[int(FeatureType::SurfGray)];
    fast = on[int(FeatureType::BriefInvariant)];
    surf = skp > 0;
    raw = std::size_t(std::max(1, fast ? cfg.capacity[1] * 16 : 1));
    kps = std::size_t(std::max(1, kp));
    surf_kps = std::size_t(std::max(1, skp));
    live = std::size_t(std::max(1, total));
    blur = blur_scratch_size(calib.width);
    surf_cfg = cfg.surf;
    surf_cfg.max_keypoints = int(surf_kps);
  }
};

std::uint64_t PointCues::buffer_bytes(const StereoCalib& calib, const PointCueConfig& cfg, int channels) {
  const Sizes z(calib, cfg, channels);
  std::uint64_t b = z.raw * sizeof(Keypoint) +
                    z.kps * (sizeof(Keypoint) + sizeof(StereoMatch) + sizeof(Eigen::Vector4d)) +
                    z.surf_kps * (sizeof(SurfKeypoint) + sizeof(SurfDescriptor)) +
                    z.live * (sizeof(LiveFeature) + sizeof(Eigen::Vector4f)) + z.blur * sizeof(std::uint16_t);
  b += z.px * ((z.gray ? 2 : 0) + (z.inv ? 4 : 0) + (z.smooth_gray ? 2 : 0) + (z.fast ? 1 : 0));
  if (z.surf) b += sizeof(SurfExtractor) + SurfExtractor::buffer_bytes(calib.width, calib.height, z.surf_cfg);
  return b;
}

PointCues::PointCues(const StereoCalib& calib, const PointCueConfig& cfg, int channels)
    : PointCues(calib, cfg, channels, Sizes(calib, cfg, channels)) {}

PointCues::PointCues(const StereoCalib& calib, const PointCueConfig& cfg, int channels, const Sizes& z)
    : cfg_(cfg),
      calib_(calib),
      geom_{calib.fx, calib.fy, calib.cx, calib.cy, calib.baseline},
      invariant_ok_(invariant_possible(calib, channels)),
      inv_cfg_(invariant_config(calib, cfg.invariant_floor)),
      inv_tables_(make_invariant_tables(inv_cfg_, cfg.invariant_gain)),
      pattern_(make_brief_pattern()),
      w_(calib.width),
      h_(calib.height),
      raw_(z.raw),
      kps_(z.kps),
      surf_kps_(z.surf_kps),
      surf_desc_(z.surf_kps),
      matches_(z.kps),
      depth_(z.kps),
      live_(z.live),
      landmark_(z.live) {
  for (int t = 0; t < kPointCueCount; ++t) on_[t] = z.on[t];
  if (z.gray) gray_l_.resize(z.px), gray_r_.resize(z.px);
  if (z.inv) inv_l_.resize(z.px), inv_r_.resize(z.px), smooth_il_.resize(z.px), smooth_ir_.resize(z.px);
  if (z.smooth_gray) smooth_gl_.resize(z.px), smooth_gr_.resize(z.px);
  if (z.fast) fast_scratch_.resize(z.px);
  blur_scratch_.resize(z.blur);
  if (z.surf) surf_ = std::make_unique<SurfExtractor>(w_, h_, z.surf_cfg);
}

bool PointCues::active(FeatureType t) const { return int(t) < kPointCueCount && on_[int(t)]; }

void PointCues::add_landmarks(FeatureType t, ConstImageU8 left, ConstImageU8 right, ConstImageU8 smooth_l,
                              ConstImageU8 smooth_r, std::size_t first) {
  stereo_landmarks(left, right, smooth_l, smooth_r, kps_, cfg_.stereo, geom_, calib_.T_vehicle_camera, matches_,
                   depth_.data(), nullptr);
  for (std::size_t i = 0; i < kps_.size(); ++i) landmark_[first + i] = depth_[i].cast<float>();
  count_[int(t)] = int(kps_.size());
}

void PointCues::add_surf(FeatureType t, ConstImageU8 left, ConstImageU8 right, ConstImageU8 smooth_l,
                         ConstImageU8 smooth_r) {
  const int cap = std::min(cfg_.capacity[int(t)], int(std::min(surf_kps_.capacity(), live_.capacity() - live_.size())));
  const int n = surf_->extract(left, surf_kps_.data(), surf_desc_.data(), cap);
  const std::size_t first = live_.size();
  kps_.clear();
  for (int i = 0; i < n; ++i) {
    const SurfKeypoint& k = surf_kps_[std::size_t(i)];
    kps_.push_back(Keypoint{k.x, k.y, k.response});
    live_.push_back(LiveFeature{Eigen::Vector2f(k.x, k.y), t, FeatureDescriptor(surf_desc_[std::size_t(i)])});
  }
  landmark_.resize(live_.size());
  add_landmarks(t, left, right, smooth_l, smooth_r, first);
}

void PointCues::add_surf_gray(ConstImageU8 gl, ConstImageU8 gr) {
  if (on_[int(FeatureType::SurfGray)]) {
    // VO's smoothed pair of this frame when it has one (its smoothing is BRIEF's, as here).
    if (!vo_smooth_l_.empty() && !vo_smooth_r_.empty()) {
      add_surf(FeatureType::SurfGray, gl, gr, vo_smooth_l_, vo_smooth_r_);
      return;
    }
    const ImageU8 sl = make_view(smooth_gl_.data(), w_, h_), sr = make_view(smooth_gr_.data(), w_, h_);
    if (cfg_.stereo.lk_alignment) blur(gl, sl, cfg_.blur, blur_scratch_), blur(gr, sr, cfg_.blur, blur_scratch_);
    add_surf(FeatureType::SurfGray, gl, gr, as_const(sl), as_const(sr));
  }
}

void PointCues::extract(ConstImageU8 left, ConstImageU8 right, const VoFrameView& vo) {
  extract_cues(left, right, vo);
  const float r2 = cfg_.max_landmark_range_m * cfg_.max_landmark_range_m;
  for (Eigen::Vector4f& X : landmark_)
    if (X.w() != 0 && X.head<3>().squaredNorm() > r2 * X.w() * X.w()) X.setZero();
}

void PointCues::extract_cues(ConstImageU8 left, ConstImageU8 right, const VoFrameView& vo) {
  live_.clear();
  landmark_.clear();
  for (int& c : count_) c = 0;
  if (left.width != w_ || left.height != h_ || right.width != w_ || right.height != h_) return;
  // BRIEF-gray: VO's own features, with VO's stereo landmarks.
  if (on_[int(FeatureType::BriefGray)]) {
    int n = 0;
    for (std::size_t k = 0; k < vo.count && n < cfg_.capacity[0] && !live_.full(); ++k) {
      if (!vo.has_descriptor[k]) continue;
      live_.push_back(LiveFeature{Eigen::Vector2f(vo.keypoints[k].x, vo.keypoints[k].y), FeatureType::BriefGray,
                                  FeatureDescriptor(vo.descriptors[k])});
      landmark_.push_back(vo.landmarks[k].cast<float>());
      ++n;
    }
    count_[0] = n;
  }
  ConstImageU8 gl = left, gr = right;
  if (!vo.gray_left.empty() && vo.gray_left.width == w_ && vo.gray_right.width == w_) {  // VO's, this frame
    gl = vo.gray_left, gr = vo.gray_right;
  } else if (left.channels == 3 && !gray_l_.empty()) {
    const ImageU8 a = make_view(gray_l_.data(), w_, h_), b = make_view(gray_r_.data(), w_, h_);
    rgb_to_gray(left, a);
    rgb_to_gray(right, b);
    gl = as_const(a), gr = as_const(b);
  } else if (left.channels != 1) {
    return;
  }
  vo_smooth_l_ = vo.smooth_left;
  vo_smooth_r_ = vo.smooth_right;
  // In cue order: brief-inv, surf-gray, surf-inv.
  const bool inv = (on_[int(FeatureType::BriefInvariant)] || on_[int(FeatureType::SurfInvariant)]) && left.channels == 3;
  if (!inv) {
    add_surf_gray(gl, gr);
    return;
  }
  const ImageU8 il = make_view(inv_l_.data(), w_, h_), ir = make_view(inv_r_.data(), w_, h_);
  illumination_invariant_u8(left, il, inv_cfg_, inv_tables_);
  illumination_invariant_u8(right, ir, inv_cfg_, inv_tables_);
  const ImageU8 sl = make_view(smooth_il_.data(), w_, h_), sr = make_view(smooth_ir_.data(), w_, h_);
  blur(as_const(il), sl, cfg_.blur, blur_scratch_);
  blur(as_const(ir), sr, cfg_.blur, blur_scratch_);
  if (on_[int(FeatureType::BriefInvariant)]) {
    raw_.clear();
    detect_fast(as_const(il), cfg_.fast, make_view(fast_scratch_.data(), w_, h_), raw_);
    kps_.clear();
    bucket_keypoints(raw_, w_, h_, cfg_.buckets, kps_);
    const std::size_t first = live_.size();
    // Keep the bucketed keypoints BRIEF can describe (not too near the border), up to the cue's capacity.
    std::size_t kept = 0;
    for (std::size_t i = 0; i < kps_.size() && int(kept) < cfg_.capacity[1] && !live_.full(); ++i) {
      Descriptor256 d;
      if (!compute_brief(as_const(sl), kps_[i], pattern_, d)) continue;
      kps_[kept++] = kps_[i];
      live_.push_back(LiveFeature{Eigen::Vector2f(kps_[i].x, kps_[i].y), FeatureType::BriefInvariant, FeatureDescriptor(d)});
    }
    kps_.resize(kept);
    landmark_.resize(live_.size());
    add_landmarks(FeatureType::BriefInvariant, as_const(il), as_const(ir), as_const(sl), as_const(sr), first);
  }
  add_surf_gray(gl, gr);
  if (on_[int(FeatureType::SurfInvariant)]) add_surf(FeatureType::SurfInvariant, as_const(il), as_const(ir), as_const(sl), as_const(sr));
}

}  // namespace dub4
