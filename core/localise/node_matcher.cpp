#include "core/localise/node_matcher.h"

#include <algorithm>
#include <cmath>

#include "core/geometry/pose_solver.h"

namespace dub4 {

const char* match_status_name(MatchStatus s) {
  switch (s) {
    case MatchStatus::Ok: return "ok";
    case MatchStatus::TooFewAssociations: return "too few associations";
    case MatchStatus::RansacFailed: return "ransac failed";
    case MatchStatus::NotConverged: return "not converged";
    case MatchStatus::HighRms: return "high inlier rms";
    case MatchStatus::TooFewInliers: return "too few inliers";
  }
  return "unknown";
}

NodeMatcher::NodeMatcher(const MonoCamera& camera, int width, int height, int max_live, int max_landmarks)
    : cam_(camera),
      width_(width),
      height_(height),
      grid_w_((width + 31) / 32),
      grid_h_((height + 31) / 32),
      cell_start_(std::size_t(kPointCueCount * grid_w_ * grid_h_ + 1)),
      cell_fill_(std::size_t(kPointCueCount * grid_w_ * grid_h_)),
      cell_items_(std::size_t(max_live)),
      best_for_live_(std::size_t(max_live)),
      best_dist_for_live_(std::size_t(max_live)),
      lm_best_(std::size_t(max_landmarks)),
      lm_dist_(std::size_t(max_landmarks)),
      assoc_(std::size_t(max_landmarks)),
      mask_(std::size_t(max_landmarks)),
      estimator_(max_landmarks) {
  cell_start_.resize(cell_start_.capacity());
  cell_fill_.resize(cell_fill_.capacity());
  cell_items_.resize(cell_items_.capacity());
  best_for_live_.resize(best_for_live_.capacity());
  best_dist_for_live_.resize(best_dist_for_live_.capacity());
  lm_best_.resize(lm_best_.capacity());
  lm_dist_.resize(lm_dist_.capacity());
  mask_.resize(mask_.capacity());
}

void NodeMatcher::index_live(const LiveFeature* live, int n) {
  const auto cell_of = [&](const LiveFeature& f) {
    const int cx = std::clamp(int(f.uv.x()) / cell_, 0, grid_w_ - 1), cy = std::clamp(int(f.uv.y()) / cell_, 0, grid_h_ - 1);
    const int t = std::min(int(f.type), kPointCueCount - 1);  // only point cues reach the matcher
    return std::size_t((t * grid_h_ + cy) * grid_w_ + cx);
  };
  for (auto& c : cell_start_) c = 0;
  for (int i = 0; i < n; ++i) ++cell_start_[cell_of(live[i]) + 1];
  for (std::size_t c = 1; c < cell_start_.size(); ++c) cell_start_[c] += cell_start_[c - 1];
  for (std::size_t c = 0; c < cell_fill_.size(); ++c) cell_fill_[c] = cell_start_[c];
  for (int i = 0; i < n; ++i) cell_items_[std::size_t(cell_fill_[cell_of(live[i])]++)] = i;
}

void NodeMatcher::match_windowed(const LiveFeature* live, const MapLandmark* lms, int m, const Eigen::Isometry3d& prior,
                                 const NodeMatchConfig& cfg) {
  const Eigen::Isometry3d T_cam_node = cam_.T_camera_vehicle * prior;
  const float w = cfg.window_px, w2 = w * w;
  const int reach = int(std::ceil(w / float(cell_)));
  const int cells = grid_w_ * grid_h_;
  for (int k = 0; k < m; ++k) {
    lm_best_[std::size_t(k)] = -1;
    const int t = int(lms[k].type);
    if (t >= kPointCueCount) continue;
    const int base = t * cells;
    if (cell_start_[std::size_t(base)] == cell_start_[std::size_t(base + cells)]) continue;  // no live feature of this cue
    const Eigen::Vector4d X = lms[k].X.cast<double>();
    const Eigen::Vector3d p = T_cam_node.linear() * X.head<3>() + T_cam_node.translation() * X.w();
    if (X.w() != 0 && p.norm() > cfg.max_range_m * std::fabs(X.w())) continue;
    Eigen::Vector2d uv;
    if (!project_to_image(cam_, p, uv)) continue;
    if (uv.x() < -w || uv.y() < -w || uv.x() > width_ + w || uv.y() > height_ + w) continue;
    const int cx = int(uv.x()) / cell_, cy = int(uv.y()) / cell_;
    int best = 1 << 30, second = 1 << 30, best_i = -1;
    for (int gy = std::max(0, cy - reach); gy <= std::min(grid_h_ - 1, cy + reach); ++gy)
      for (int gx = std::max(0, cx - reach); gx <= std::min(grid_w_ - 1, cx + reach); ++gx) {
        const std::size_t c = std::size_t(base + gy * grid_w_ + gx);
        for (int j = cell_start_[c]; j < cell_start_[c + 1]; ++j) {
          const int i = cell_items_[std::size_t(j)];
          const float du = live[i].uv.x() - float(uv.x()), dv = live[i].uv.y() - float(uv.y());
          if (du * du + dv * dv > w2) continue;
          const int d = descriptor_distance(lms[k].type, live[i].descriptor, lms[k].descriptor);
          if (d < best) second = best, best = d, best_i = i;
          else if (d < second) second = d;
        }
      }
    const CueMatchConfig& mc = cfg.cue[t];
    if (best_i >= 0 && best <= mc.max_distance && float(best) < mc.ratio * float(second))
      lm_best_[std::size_t(k)] = best_i, lm_dist_[std::size_t(k)] = best;
  }
}

void NodeMatcher::match_global(const LiveFeature* live, int n, const MapLandmark* lms, int m, const NodeMatchConfig& cfg) {
  for (int k = 0; k < m; ++k) {
    lm_best_[std::size_t(k)] = -1;
    const int t = int(lms[k].type);
    if (t >= kPointCueCount) continue;
    int best = 1 << 30, second = 1 << 30, best_i = -1;
    for (int i = 0; i < n; ++i) {
      if (live[i].type != lms[k].type) continue;
      const int d = descriptor_distance(lms[k].type, live[i].descriptor, lms[k].descriptor);
      if (d < best) second = best, best = d, best_i = i;
      else if (d < second) second = d;
    }
    const CueMatchConfig& mc = cfg.cue[t];
    if (best_i >= 0 && best <= mc.max_distance && float(best) < mc.ratio * float(second))
      lm_best_[std::size_t(k)] = best_i, lm_dist_[std::size_t(k)] = best;
  }
}

int NodeMatcher::build_associations(const LiveFeature* live, int n, const MapLandmark* lms, int m) {
  for (int i = 0; i < n; ++i) best_for_live_[std::size_t(i)] = -1, best_dist_for_live_[std::size_t(i)] = 1 << 30;
  for (int k = 0; k < m; ++k) {  // ties go to the lower landmark index: deterministic
    const int i = lm_best_[std::size_t(k)];
    if (i >= 0 && lm_dist_[std::size_t(k)] < best_dist_for_live_[std::size_t(i)])
      best_for_live_[std::size_t(i)] = k, best_dist_for_live_[std::size_t(i)] = lm_dist_[std::size_t(k)];
  }
  assoc_.clear();
  for (int k = 0; k < m; ++k) {
    const int i = lm_best_[std::size_t(k)];
    if (i < 0 || best_for_live_[std::size_t(i)] != k) continue;
    Association a;
    a.uv = live[i].uv.cast<double>();
    a.X = lms[k].X.cast<double>();
    a.type = lms[k].type;
    assoc_.push_back(a);
  }
  return int(assoc_.size());
}

NodeMatch NodeMatcher::match(const LiveFeature* live, int n_live, const MapLandmark* lms, int n_lm,
                             const Eigen::Isometry3d* prior, const NodeMatchConfig& cfg, std::uint64_t seed) {
  NodeMatch out;
  n_live = std::min(n_live, int(cell_items_.size()));
  n_lm = std::min(n_lm, int(assoc_.capacity()));
  if (prior) {
    index_live(live, n_live);
    match_windowed(live, lms, n_lm, *prior, cfg);
  } else {
    match_global(live, n_live, lms, n_lm, cfg);
  }
  const int n = build_associations(live, n_live, lms, n_lm);
  out.associations = n;
  if (n < std::max(cfg.ransac.min_inliers, cfg.solver.min_associations)) return out;
  bool ok = false;
  const PoseSolution s = estimator_.estimate(assoc_.data(), n, cam_, cfg.ransac, cfg.solver, seed, mask_.data(), ok);
  out.T_live_node = s.T_live_ref;
  out.covariance = s.covariance;
  out.inliers = s.inliers;
  for (int i = 0; ok && i < n; ++i)
    if (mask_[std::size_t(i)]) ++out.inliers_by_type[int(assoc_[std::size_t(i)].type)];
  out.inlier_rms_px = s.inlier_rms_px;
  if (!ok) out.status = MatchStatus::RansacFailed;
  // Check (i) of §3.2.1: the solve must converge; one stopped at its iteration limit has not.
  else if (s.status != SolveStatus::Converged &&
           (s.status != SolveStatus::MaxIterations || cfg.iteration_limit_fails))
    out.status = MatchStatus::NotConverged;
  else if (s.inliers < cfg.min_inliers) out.status = MatchStatus::TooFewInliers;
  else if (s.inlier_rms_px > cfg.max_inlier_rms_px) out.status = MatchStatus::HighRms;
  else out.status = MatchStatus::Ok;
  return out;
}

}  // namespace dub4
