#include "core/localise/point_cues.h"

#include <algorithm>
#include <cmath>

#include "core/features/brief.h"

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

SurfConfig surf_cue_config(const PointCueConfig& cfg, FeatureType t) {
  SurfConfig c = cfg.surf;
  c.max_keypoints = std::max(1, cfg.capacity[int(t)]);
  return c;
}

// Every buffer's size, from the configuration and the camera: the constructor allocates exactly these,
// and buffer_bytes() adds them up for the memory budget.
struct PointCues::Sizes {
  bool on[kPointCueCount] = {};
  bool inv = false, fast = false;
  bool surf_gray = false, surf_inv = false;
  std::size_t px = 0, raw = 1, blur = 0, total = 1;
  std::size_t cue[kPointCueCount] = {1, 1, 1, 1};
  std::size_t gray_kps = 1, inv_kps = 1;  // each half's keypoint scratch
  SurfConfig surf_gray_cfg, surf_inv_cfg;

  Sizes(const StereoCalib& calib, const PointCueConfig& cfg, int channels) {
    const bool inv_ok = invariant_possible(calib, channels);
    int total_n = 0;
    for (int t = 0; t < kPointCueCount; ++t) {
      on[t] = cue_on(cfg, t, inv_ok);
      if (!on[t]) continue;
      total_n += cfg.capacity[t];
      cue[t] = std::size_t(std::max(1, cfg.capacity[t]));
    }
    const auto cap = [&](FeatureType t) { return on[int(t)] ? cfg.capacity[int(t)] : 0; };
    px = std::size_t(std::max(calib.width, 0)) * std::size_t(std::max(calib.height, 0));
    inv = on[int(FeatureType::BriefInvariant)] || on[int(FeatureType::SurfInvariant)];
    fast = on[int(FeatureType::BriefInvariant)];
    surf_gray = on[int(FeatureType::SurfGray)];
    surf_inv = on[int(FeatureType::SurfInvariant)];
    raw = std::size_t(std::max(1, fast ? cfg.capacity[1] * 16 : 1));
    gray_kps = std::size_t(std::max(1, cap(FeatureType::SurfGray)));
    inv_kps = std::size_t(std::max({1, cap(FeatureType::BriefInvariant), cap(FeatureType::SurfInvariant)}));
    total = std::size_t(std::max(1, total_n));
    blur = blur_scratch_size(calib.width);
    surf_gray_cfg = surf_cue_config(cfg, FeatureType::SurfGray);  // capacity of a cue that is off: never built
    surf_inv_cfg = surf_cue_config(cfg, FeatureType::SurfInvariant);
  }
};

struct PointCues::Half {
  BoundedVector<Keypoint> raw, kps;
  BoundedVector<SurfKeypoint> surf_kps;
  BoundedVector<SurfDescriptor> surf_desc;
  BoundedVector<StereoMatch> matches;
  BoundedVector<Eigen::Vector4d> depth;
  std::vector<std::uint8_t> fast_scratch;
  std::vector<std::uint16_t> blur_scratch;
  std::unique_ptr<SurfExtractor> surf;

  Half(std::size_t raw_n, std::size_t kps_n, bool with_surf, int w, int h, const SurfConfig& sc, std::size_t fast_px,
       std::size_t blur_n)
      : raw(raw_n), kps(kps_n), surf_kps(with_surf ? std::size_t(sc.max_keypoints) : 1),
        surf_desc(surf_kps.capacity()), matches(kps_n), depth(kps_n), fast_scratch(fast_px), blur_scratch(blur_n) {
    if (with_surf) surf = std::make_unique<SurfExtractor>(w, h, sc);
  }
  static std::uint64_t bytes(std::size_t raw_n, std::size_t kps_n, bool with_surf, int w, int h, const SurfConfig& sc,
                             std::size_t fast_px, std::size_t blur_n) {
    const std::size_t s = with_surf ? std::size_t(sc.max_keypoints) : 1;
    std::uint64_t b = raw_n * sizeof(Keypoint) + kps_n * (sizeof(Keypoint) + sizeof(StereoMatch) + sizeof(Eigen::Vector4d)) +
                      s * (sizeof(SurfKeypoint) + sizeof(SurfDescriptor)) + fast_px + blur_n * sizeof(std::uint16_t) +
                      sizeof(Half);
    if (with_surf) b += sizeof(SurfExtractor) + SurfExtractor::buffer_bytes(w, h, sc);
    return b;
  }
};

std::uint64_t PointCues::buffer_bytes(const StereoCalib& calib, const PointCueConfig& cfg, int channels) {
  const Sizes z(calib, cfg, channels);
  std::uint64_t b = z.total * (sizeof(LiveFeature) + sizeof(Eigen::Vector4f));
  for (int t = 0; t < kPointCueCount; ++t) b += z.cue[t] * (sizeof(LiveFeature) + sizeof(Eigen::Vector4f));
  b += z.px * (z.inv ? 4 : 0);
  b += Half::bytes(1, z.gray_kps, z.surf_gray, calib.width, calib.height, z.surf_gray_cfg, 0, z.blur);
  b += Half::bytes(z.raw, z.inv_kps, z.surf_inv, calib.width, calib.height, z.surf_inv_cfg, z.fast ? z.px : 0, z.blur);
  return b;
}

PointCues::PointCues(const StereoCalib& calib, const PointCueConfig& cfg, int channels)
    : PointCues(calib, cfg, channels, Sizes(calib, cfg, channels)) {}

PointCues::~PointCues() = default;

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
      gray_half_(std::make_unique<Half>(1, z.gray_kps, z.surf_gray, calib.width, calib.height, z.surf_gray_cfg, 0, z.blur)),
      inv_half_(std::make_unique<Half>(z.raw, z.inv_kps, z.surf_inv, calib.width, calib.height, z.surf_inv_cfg,
                                       z.fast ? z.px : 0, z.blur)),
      cue_live_{BoundedVector<LiveFeature>(z.cue[0]), BoundedVector<LiveFeature>(z.cue[1]),
                BoundedVector<LiveFeature>(z.cue[2]), BoundedVector<LiveFeature>(z.cue[3])},
      cue_landmark_{BoundedVector<Eigen::Vector4f>(z.cue[0]), BoundedVector<Eigen::Vector4f>(z.cue[1]),
                    BoundedVector<Eigen::Vector4f>(z.cue[2]), BoundedVector<Eigen::Vector4f>(z.cue[3])},
      live_(z.total),
      landmark_(z.total) {
  static_assert(kPointCueCount == 4, "one buffer per point cue");
  for (int t = 0; t < kPointCueCount; ++t) on_[t] = z.on[t];
  if (z.inv) inv_l_.resize(z.px), inv_r_.resize(z.px), smooth_il_.resize(z.px), smooth_ir_.resize(z.px);
}

bool PointCues::active(FeatureType t) const { return int(t) < kPointCueCount && on_[int(t)]; }

// h.kps are cue t's keypoints, already in cue_live_[t]: their stereo landmarks into cue_landmark_[t].
void PointCues::add_landmarks(Half& h, FeatureType t, ConstImageU8 left, ConstImageU8 right, ConstImageU8 smooth_l,
                              ConstImageU8 smooth_r) {
  StereoDepthConfig sc = cfg_.stereo;
  sc.lk_alignment = sc.lk_alignment && !smooth_l.empty() && !smooth_r.empty();  // no smoothed pair: SAD only
  stereo_landmarks(left, right, smooth_l, smooth_r, h.kps, sc, geom_, calib_.T_vehicle_camera, h.matches,
                   h.depth.data(), nullptr);
  BoundedVector<Eigen::Vector4f>& out = cue_landmark_[int(t)];
  out.clear();
  for (std::size_t i = 0; i < h.kps.size(); ++i) out.push_back(h.depth[i].cast<float>());
}

void PointCues::add_surf(Half& h, FeatureType t, ConstImageU8 left, ConstImageU8 right, ConstImageU8 smooth_l,
                         ConstImageU8 smooth_r) {
  BoundedVector<LiveFeature>& live = cue_live_[int(t)];
  const int cap = int(std::min(h.surf_kps.capacity(), live.capacity()));
  const int n = std::max(0, h.surf->extract(left, h.surf_kps.data(), h.surf_desc.data(), cap));
  h.kps.clear();
  for (int i = 0; i < n && !h.kps.full(); ++i) {
    const SurfKeypoint& k = h.surf_kps[std::size_t(i)];
    h.kps.push_back(Keypoint{k.x, k.y, k.response});
    live.push_back(LiveFeature{Eigen::Vector2f(k.x, k.y), t, FeatureDescriptor(h.surf_desc[std::size_t(i)])});
  }
  add_landmarks(h, t, left, right, smooth_l, smooth_r);
}

void PointCues::extract_gray(ConstImageU8 left, ConstImageU8 right, const VoFrameView& vo) {
  for (FeatureType t : {FeatureType::BriefGray, FeatureType::SurfGray}) cue_live_[int(t)].clear(), cue_landmark_[int(t)].clear();
  if (left.width != w_ || left.height != h_ || right.width != w_ || right.height != h_) return;
  // BRIEF-gray: VO's own features, with VO's stereo landmarks.
  if (on_[int(FeatureType::BriefGray)]) {
    BoundedVector<LiveFeature>& live = cue_live_[0];
    for (std::size_t k = 0; k < vo.count && !live.full(); ++k) {
      if (!vo.has_descriptor[k]) continue;
      live.push_back(LiveFeature{Eigen::Vector2f(vo.keypoints[k].x, vo.keypoints[k].y), FeatureType::BriefGray,
                                 FeatureDescriptor(vo.descriptors[k])});
      cue_landmark_[0].push_back(vo.landmarks[k].cast<float>());
    }
  }
  // SURF-gray on VO's grayscale pair of this frame, its disparities refined on VO's smoothed pair
  // (smooth_right is empty without VO's lk_alignment: stereo_landmarks then does not read it).
  if (!on_[int(FeatureType::SurfGray)] || vo.gray_left.width != w_ || vo.gray_right.width != w_) return;
  add_surf(*gray_half_, FeatureType::SurfGray, vo.gray_left, vo.gray_right, vo.smooth_left, vo.smooth_right);
}

void PointCues::extract_invariant(ConstImageU8 left, ConstImageU8 right) {
  for (FeatureType t : {FeatureType::BriefInvariant, FeatureType::SurfInvariant})
    cue_live_[int(t)].clear(), cue_landmark_[int(t)].clear();
  if (left.width != w_ || left.height != h_ || right.width != w_ || right.height != h_ || left.channels != 3 ||
      right.channels != 3)
    return;
  if (!on_[int(FeatureType::BriefInvariant)] && !on_[int(FeatureType::SurfInvariant)]) return;
  Half& h = *inv_half_;
  const ImageU8 il = make_view(inv_l_.data(), w_, h_), ir = make_view(inv_r_.data(), w_, h_);
  illumination_invariant_u8(left, il, inv_cfg_, inv_tables_);
  illumination_invariant_u8(right, ir, inv_cfg_, inv_tables_);
  const ImageU8 sl = make_view(smooth_il_.data(), w_, h_), sr = make_view(smooth_ir_.data(), w_, h_);
  blur(as_const(il), sl, cfg_.blur, h.blur_scratch);
  blur(as_const(ir), sr, cfg_.blur, h.blur_scratch);
  if (on_[int(FeatureType::BriefInvariant)]) {
    BoundedVector<LiveFeature>& live = cue_live_[int(FeatureType::BriefInvariant)];
    h.raw.clear();
    detect_fast(as_const(il), cfg_.fast, make_view(h.fast_scratch.data(), w_, h_), h.raw);
    h.kps.clear();
    bucket_keypoints(h.raw, w_, h_, cfg_.buckets, h.kps);
    // Keep the bucketed keypoints BRIEF can describe (not too near the border), up to the cue's capacity.
    std::size_t kept = 0;
    for (std::size_t i = 0; i < h.kps.size() && !live.full(); ++i) {
      Descriptor256 d;
      if (!compute_brief(as_const(sl), h.kps[i], pattern_, d)) continue;
      h.kps[kept++] = h.kps[i];
      live.push_back(LiveFeature{Eigen::Vector2f(h.kps[i].x, h.kps[i].y), FeatureType::BriefInvariant, FeatureDescriptor(d)});
    }
    h.kps.resize(kept);
    add_landmarks(h, FeatureType::BriefInvariant, as_const(il), as_const(ir), as_const(sl), as_const(sr));
  }
  if (on_[int(FeatureType::SurfInvariant)])
    add_surf(h, FeatureType::SurfInvariant, as_const(il), as_const(ir), as_const(sl), as_const(sr));
}

void PointCues::combine() {
  live_.clear();
  landmark_.clear();
  for (int& c : count_) c = 0;
  const float r2 = cfg_.max_landmark_range_m * cfg_.max_landmark_range_m;
  for (int t = 0; t < kPointCueCount; ++t) {
    if (!on_[t]) continue;
    const BoundedVector<LiveFeature>& live = cue_live_[t];
    const BoundedVector<Eigen::Vector4f>& lm = cue_landmark_[t];
    for (std::size_t i = 0; i < live.size() && i < lm.size() && !live_.full(); ++i) {
      Eigen::Vector4f X = lm[i];
      if (X.w() != 0 && X.head<3>().squaredNorm() > r2 * X.w() * X.w()) X.setZero();  // too far: no depth
      live_.push_back(live[i]);
      landmark_.push_back(X);
      ++count_[t];
    }
  }
}

}  // namespace dub4
