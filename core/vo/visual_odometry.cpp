#include "core/vo/visual_odometry.h"

#include <algorithm>
#include <climits>
#include <cmath>

#include "core/image/grayscale.h"
#include "core/vo/patch_sad.h"
#include "core/vo/stereo_depth.h"

namespace dub4 {

const char* vo_status_name(VoStatus s) {
  switch (s) {
    case VoStatus::Ok: return "ok";
    case VoStatus::FirstFrame: return "first-frame";
    case VoStatus::TooFewMatches: return "too-few-matches";
    case VoStatus::RansacFailed: return "ransac-failed";
    case VoStatus::SolverFailed: return "solver-failed";
    case VoStatus::BadInput: return "bad-input";
  }
  return "?";
}

VisualOdometry::Frame::Frame(int capacity, int width, int height)
    : smooth(std::size_t(width) * std::size_t(height)),
      keypoints(std::size_t(capacity)), descriptors(std::size_t(capacity)), has_descriptor(std::size_t(capacity)),
      landmark(std::size_t(capacity)), disparity(std::size_t(capacity)) {}

VisualOdometry::VisualOdometry(const StereoCalib& calib, const VoConfig& cfg)
    : calib_(calib), cfg_(cfg), pattern_(make_brief_pattern()), raw_(std::size_t(cfg.max_raw_corners)),
      matches_(std::size_t(cfg.max_features)), frames_{Frame(cfg.max_features, calib.width, calib.height), Frame(cfg.max_features, calib.width, calib.height)},
      assoc_(std::size_t(cfg.max_features)), stereo_assoc_(std::size_t(2 * cfg.max_features)),
      tracked_(std::size_t(cfg.max_features)), refiner_(cfg.max_features), inlier_mask_(std::size_t(cfg.max_features)),
      assoc_live_(std::size_t(cfg.max_features)), assoc_prev_(std::size_t(cfg.max_features)), best_prev_for_live_(std::size_t(cfg.max_features)),
      best_dist_for_live_(std::size_t(cfg.max_features)),
      grid_w_((calib.width + 15) / 16), grid_h_((calib.height + 15) / 16),
      cell_start_(std::size_t(grid_w_ * grid_h_ + 1)), cell_fill_(std::size_t(grid_w_ * grid_h_)),
      cell_items_(std::size_t(cfg.max_features)) {
  const std::size_t px = std::size_t(calib.width) * calib.height;
  gray_l_.resize(px);
  gray_r_.resize(px);
  blur_scratch_.resize(blur_scratch_size(calib.width));
  fast_scratch_.resize(px);
  smooth_right_.resize(px);
  cam_ = left_camera(calib);
  rig_[0] = cam_;
  rig_[1] = cam_;
  rig_[1].T_camera_vehicle = Eigen::Translation3d(-calib.baseline, 0, 0) * cam_.T_camera_vehicle;
  stereo_geom_ = {calib.fx, calib.fy, calib.cx, calib.cy, calib.baseline};
}

VoFrameView VisualOdometry::last_frame() const {
  const Frame& f = frames_[last_];
  VoFrameView v;
  v.count = f.keypoints.size();
  v.keypoints = f.keypoints.data();
  v.descriptors = f.descriptors.data();
  v.has_descriptor = f.has_descriptor.data();
  v.landmarks = f.landmark.data();
  v.gray_left = last_gray_l_;
  v.gray_right = last_gray_r_;
  if (!last_gray_l_.empty()) {
    v.smooth_left = make_view<const std::uint8_t>(f.smooth.data(), calib_.width, calib_.height);
    if (cfg_.lk_alignment) v.smooth_right = make_view<const std::uint8_t>(smooth_right_.data(), calib_.width, calib_.height);
  }
  return v;
}

void VisualOdometry::reset() {
  have_prev_ = false;
  velocity_ = Eigen::Isometry3d::Identity();
  T_prev_key_ = Eigen::Isometry3d::Identity();
  key_inliers_ = 0;
}

void VisualOdometry::skip(const Eigen::Isometry3d& T_k_km1) {
  if (!have_prev_) return;
  T_prev_key_ = T_k_km1 * T_prev_key_;  // the missing frame, as the guess places it, seen from the keyframe
  velocity_ = T_k_km1;                  // the next frame's prior: one more such step
  since_node_ += T_k_km1.translation().norm();
}

ConstImageU8 VisualOdometry::to_gray(ConstImageU8 img, std::vector<std::uint8_t>& buf) const {
  if (img.channels == 1) return img;
  ImageU8 g = make_view(buf.data(), img.width, img.height, 1);
  rgb_to_gray(img, g);
  return as_const(g);
}

void VisualOdometry::extract(ConstImageU8 left, ConstImageU8 right, Frame& f) {
  raw_.clear();
  detect_fast(left, cfg_.fast, make_view(fast_scratch_.data(), left.width, left.height, 1), raw_);
  bucket_keypoints(raw_, left.width, left.height, cfg_.buckets, f.keypoints);
  ImageU8 smooth = make_view(f.smooth.data(), left.width, left.height, 1);
  blur(left, smooth, cfg_.brief_blur, blur_scratch_);
  f.descriptors.resize(f.keypoints.size());
  f.has_descriptor.resize(f.keypoints.size());
  f.landmark.resize(f.keypoints.size());
  f.disparity.resize(f.keypoints.size());
  for (std::size_t i = 0; i < f.keypoints.size(); ++i)
    f.has_descriptor[i] = compute_brief(as_const(smooth), f.keypoints[i], pattern_, f.descriptors[i]) ? 1 : 0;
  ImageU8 smooth_r = make_view(smooth_right_.data(), right.width, right.height, 1);
  if (cfg_.lk_alignment) blur(right, smooth_r, cfg_.brief_blur, blur_scratch_);
  const StereoDepthConfig depth{cfg_.stereo, cfg_.lk_alignment, cfg_.align};
  stereo_landmarks(left, right, as_const(smooth), as_const(smooth_r), f.keypoints, depth, stereo_geom_,
                   calib_.T_vehicle_camera, matches_, f.landmark.data(), f.disparity.data());
}

void VisualOdometry::index_live(const Frame& live) {
  // Counting sort of live keypoints into 16 px cells: a window query then touches nearby cells only.
  const int cells = grid_w_ * grid_h_;
  cell_start_.resize(std::size_t(cells + 1));
  cell_fill_.resize(std::size_t(cells));
  for (int c = 0; c <= cells; ++c) cell_start_[std::size_t(c)] = 0;
  const auto cell_of = [&](const Keypoint& k) {
    const int cx = std::clamp(int(k.x) / cell_px_, 0, grid_w_ - 1), cy = std::clamp(int(k.y) / cell_px_, 0, grid_h_ - 1);
    return cy * grid_w_ + cx;
  };
  for (const Keypoint& k : live.keypoints) ++cell_start_[std::size_t(cell_of(k) + 1)];
  for (int c = 0; c < cells; ++c) {
    cell_start_[std::size_t(c + 1)] += cell_start_[std::size_t(c)];
    cell_fill_[std::size_t(c)] = cell_start_[std::size_t(c)];
  }
  cell_items_.resize(live.keypoints.size());
  for (std::size_t i = 0; i < live.keypoints.size(); ++i)
    cell_items_[std::size_t(cell_fill_[std::size_t(cell_of(live.keypoints[i]))]++)] = int(i);
}

int VisualOdometry::associate(const Frame& prev, const Frame& live, const Eigen::Isometry3d& prior, float window) {
  // Previous landmarks predicted into the live image; the best descriptor match inside the window
  // that passes the ratio test; then mutual-best: a live feature keeps only its closest claimant.
  const std::size_t nl = live.keypoints.size();
  for (std::size_t i = 0; i < nl; ++i) {
    best_prev_for_live_[i] = -1;
    best_dist_for_live_[i] = INT_MAX;
  }
  const Eigen::Isometry3d T = cam_.T_camera_vehicle * prior;
  const int r_cells = int(std::ceil(window / float(cell_px_)));
  for (std::size_t j = 0; j < prev.keypoints.size(); ++j) {
    if (prev.landmark[j].w() == 0 || !prev.has_descriptor[j]) continue;
    const Eigen::Vector3d pc = T * prev.landmark[j].head<3>();
    if (pc.z() < 0.5) continue;
    const double u = cam_.fx * pc.x() / pc.z() + cam_.cx, v = cam_.fy * pc.y() / pc.z() + cam_.cy;
    if (u < -window || v < -window || u > calib_.width + window || v > calib_.height + window) continue;
    const int cx = int(u) / cell_px_, cy = int(v) / cell_px_;
    int best = INT_MAX, second = INT_MAX, best_i = -1;
    for (int gy = std::max(0, cy - r_cells); gy <= std::min(grid_h_ - 1, cy + r_cells); ++gy)
      for (int gx = std::max(0, cx - r_cells); gx <= std::min(grid_w_ - 1, cx + r_cells); ++gx) {
        const int c = gy * grid_w_ + gx;
        for (int s = cell_start_[std::size_t(c)]; s < cell_start_[std::size_t(c + 1)]; ++s) {
          const int i = cell_items_[std::size_t(s)];
          const Keypoint& k = live.keypoints[std::size_t(i)];
          if (std::fabs(k.x - u) > window || std::fabs(k.y - v) > window || !live.has_descriptor[std::size_t(i)])
            continue;
          const int d = hamming(prev.descriptors[j], live.descriptors[std::size_t(i)]);
          if (d < best) {
            second = best;
            best = d;
            best_i = i;
          } else if (d < second) {
            second = d;
          }
        }
      }
    if (best_i < 0 || best > cfg_.max_hamming) continue;
    if (second != INT_MAX && float(best) >= cfg_.ratio * float(second)) continue;
    if (best < best_dist_for_live_[std::size_t(best_i)]) {
      best_dist_for_live_[std::size_t(best_i)] = best;
      best_prev_for_live_[std::size_t(best_i)] = int(j);
    }
  }
  assoc_.clear();
  assoc_live_.clear();
  assoc_prev_.clear();
  for (std::size_t i = 0; i < nl; ++i) {
    const int j = best_prev_for_live_[i];
    if (j < 0) continue;
    Association a;
    a.uv = Eigen::Vector2d(live.keypoints[i].x, live.keypoints[i].y);
    a.X = prev.landmark[std::size_t(j)];
    a.type = FeatureType::BriefGray;
    assoc_.push_back(a);
    assoc_live_.push_back(int(i));
    assoc_prev_.push_back(j);
  }
  return int(assoc_.size());
}

namespace {

float parabola_vertex(float l, float c, float r) {
  const float denom = l + r - 2.0f * c;
  return denom > 0 ? std::clamp(0.5f * (l - r) / denom, -0.5f, 0.5f) : 0.0f;
}

}  // namespace

void VisualOdometry::refine_subpixel(const Frame& prev, const Frame& live) {
  const int W = calib_.width, H = calib_.height;
  for (std::size_t k = 0; k < assoc_.size(); ++k) {
    const Keypoint& kp = prev.keypoints[std::size_t(assoc_prev_[k])];
    const Keypoint& kl = live.keypoints[std::size_t(assoc_live_[k])];
    const int xp = int(std::lround(kp.x)), yp = int(std::lround(kp.y));
    int xl = int(std::lround(kl.x)), yl = int(std::lround(kl.y));
    const auto inside = [&](int x, int y) { return x - 9 >= 0 && x + 9 <= W && y - 4 >= 0 && y + 4 < H; };
    if (!inside(xp, yp) || !inside(xl, yl)) continue;
    unsigned c[3][3];
    // Up to two steps towards the SAD minimum, then a parabola through it in each axis.
    for (int step = 0; step < 3; ++step) {
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx)
          c[dy + 1][dx + 1] = inside(xl + dx, yl + dy)
                                  ? sad_15x7(prev.smooth.data(), W, xp, yp, live.smooth.data(), W, xl + dx, yl + dy)
                                  : UINT_MAX;
      int bx = 0, by = 0;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx)
          if (c[dy + 1][dx + 1] < c[by + 1][bx + 1]) bx = dx, by = dy;
      if (bx == 0 && by == 0) break;
      if (step == 2 || !inside(xl + bx, yl + by)) {
        bx = by = 0;  // no clear minimum: keep the detected corner
        break;
      }
      xl += bx;
      yl += by;
    }
    if (c[1][1] == UINT_MAX) continue;
    float ux = float(xl), uy = float(yl);
    const ConstImageU8 ps = make_view<const std::uint8_t>(prev.smooth.data(), W, H, 1);
    const ConstImageU8 ls = make_view<const std::uint8_t>(live.smooth.data(), W, H, 1);
    if (!cfg_.lk_alignment || !align_patch_2d(ps, xp, yp, ls, ux, uy, cfg_.align)) {
      ux = float(xl) + parabola_vertex(float(c[1][0]), float(c[1][1]), float(c[1][2]));
      uy = float(yl) + parabola_vertex(float(c[0][1]), float(c[1][1]), float(c[2][1]));
    }
    assoc_[k].uv = Eigen::Vector2d(ux, uy);
  }
}

VoResult VisualOdometry::process(ConstImageU8 left, ConstImageU8 right, std::uint64_t frame_index) {
  VoResult res;
  if (left.width != calib_.width || left.height != calib_.height || right.width != left.width ||
      right.height != left.height || left.channels != right.channels || left.empty()) {
    res.status = VoStatus::BadInput;
    return res;
  }
  const ConstImageU8 gl = to_gray(left, gray_l_), gr = to_gray(right, gray_r_);
  last_gray_l_ = gl;
  last_gray_r_ = gr;
  Frame& live = frames_[live_];
  const Frame& prev = frames_[1 - live_];  // the keyframe
  last_ = live_;
  extract(gl, gr, live);
  res.features = int(live.keypoints.size());
  res.stereo_matches = int(matches_.size());
  if (!have_prev_) {
    have_prev_ = true;
    live_ = 1 - live_;
    res.status = VoStatus::FirstFrame;
    res.new_node = true;
    since_node_ = 0;
    return res;
  }
  index_live(live);
  const Eigen::Isometry3d prior = velocity_ * T_prev_key_;  // predicted T_live_key
  int n = associate(prev, live, prior, cfg_.window_px);
  RansacResult rr;
  bool ok = false;
  for (int attempt = 0; attempt < 2 && !ok; ++attempt) {
    if (attempt == 1) n = associate(prev, live, T_prev_key_, cfg_.wide_window_px);
    res.associations = n;
    if (n < cfg_.min_inliers) continue;
    if (cfg_.subpixel) refine_subpixel(prev, live);
    rr = ransac_pose(assoc_.data(), n, cam_, cfg_.ransac, frame_index * 0x9E3779B97F4A7C15ull + std::uint64_t(attempt),
                     inlier_mask_.data());
    ok = rr.ok && rr.inliers >= cfg_.min_inliers;
  }
  if (!ok) {
    res.status = n < cfg_.min_inliers ? VoStatus::TooFewMatches : VoStatus::RansacFailed;
  } else {
    // Refine on the RANSAC inliers only; the solver's Huber loss handles what remains. Where the live
    // feature has a stereo match, its right-image observation joins the solve: two views of each
    // point tie the motion to this frame's own stereo, halving the effect of old depth errors.
    stereo_assoc_.clear();
    for (int i = 0; i < n; ++i) {
      if (!inlier_mask_[std::size_t(i)]) continue;
      stereo_assoc_.push_back(assoc_[std::size_t(i)]);
      const float d = live.disparity[std::size_t(assoc_live_[std::size_t(i)])];
      if (cfg_.stereo_refinement && d > 0) {
        Association r = assoc_[std::size_t(i)];
        r.uv.x() -= d;
        r.camera = 1;
        stereo_assoc_.push_back(r);
      }
    }
    PoseSolution sol =
        solve_pose(stereo_assoc_.data(), int(stereo_assoc_.size()), rig_, 2, rr.T_live_ref, cfg_.solver, nullptr);
    if (cfg_.two_view_ba && (sol.status == SolveStatus::Converged || sol.status == SolveStatus::MaxIterations)) {
      tracked_.clear();
      for (int i = 0; i < n; ++i) {
        if (!inlier_mask_[std::size_t(i)]) continue;
        const std::size_t j = std::size_t(assoc_prev_[std::size_t(i)]), l = std::size_t(assoc_live_[std::size_t(i)]);
        TrackedPoint tp;
        tp.X = prev.landmark[j].head<3>();
        tp.prev_left = Eigen::Vector2d(prev.keypoints[j].x, prev.keypoints[j].y);
        tp.prev_right = tp.prev_left - Eigen::Vector2d(prev.disparity[j], 0);
        tp.live_left = assoc_[std::size_t(i)].uv;
        tp.has_live_right = live.disparity[l] > 0;
        tp.live_right = tp.live_left - Eigen::Vector2d(live.disparity[l], 0);
        tracked_.push_back(tp);
      }
      const TwoViewResult tv = refiner_.refine(tracked_, rig_, sol.T_live_ref, cfg_.two_view);
      if (tv.ok && tv.inliers >= cfg_.min_inliers) {
        sol.T_live_ref = tv.T_live_prev;
        sol.covariance = tv.covariance;
        sol.inliers = tv.inliers;
        sol.inlier_rms_px = tv.inlier_rms_px;
      }
    }
    if (sol.status == SolveStatus::Converged || sol.status == SolveStatus::MaxIterations) {
      res.status = VoStatus::Ok;
      res.T_k_km1 = sol.T_live_ref * T_prev_key_.inverse();
      res.covariance = sol.covariance;
      res.inliers = sol.inliers;
      res.inlier_rms_px = sol.inlier_rms_px;
      velocity_ = res.T_k_km1;
    } else {
      res.status = VoStatus::SolverFailed;
    }
    if (res.status == VoStatus::Ok) {
      if (key_inliers_ == 0) key_inliers_ = sol.inliers;
      T_prev_key_ = sol.T_live_ref;
    }
  }
  // The live frame becomes the keyframe once the old one is far, turned away or poorly matched.
  bool new_key = res.status != VoStatus::Ok;
  if (!new_key) {
    const double angle = Eigen::AngleAxisd(T_prev_key_.linear()).angle() * 180.0 / M_PI;
    new_key = T_prev_key_.translation().norm() > cfg_.keyframe_distance_m || angle > cfg_.keyframe_angle_deg ||
              res.inliers < cfg_.keyframe_min_inlier_ratio * key_inliers_;
  }
  if (res.status != VoStatus::Ok) velocity_ = Eigen::Isometry3d::Identity();
  if (new_key) {
    live_ = 1 - live_;
    T_prev_key_ = Eigen::Isometry3d::Identity();
    key_inliers_ = 0;
  }
  since_node_ += res.T_k_km1.translation().norm();
  if (since_node_ >= cfg_.node_spacing_m) {
    res.new_node = true;
    // Carry the remainder, so nodes average one per node_spacing_m whatever the frame spacing.
    since_node_ = std::fmod(since_node_ - cfg_.node_spacing_m, cfg_.node_spacing_m);
  }
  res.distance_since_node = since_node_;
  return res;
}

}  // namespace dub4
