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

NodeMatcher::NodeMatcher(const MonoCamera& camera, int width, int height, int max_live, int max_landmarks,
                         int max_patches)
    : cam_(camera),
      width_(width),
      height_(height),
      grid_w_((width + 31) / 32),
      grid_h_((height + 31) / 32),
      max_patches_(std::max(0, max_patches)),
      cell_start_(std::size_t(kPointCueCount * grid_w_ * grid_h_ + 1)),
      cell_fill_(std::size_t(kPointCueCount * grid_w_ * grid_h_)),
      cell_items_(std::size_t(max_live)),
      best_for_live_(std::size_t(max_live)),
      best_dist_for_live_(std::size_t(max_live)),
      lm_best_(std::size_t(max_landmarks)),
      lm_dist_(std::size_t(max_landmarks)),
      assoc_(std::size_t(max_landmarks + max_patches_)),
      mask_(std::size_t(max_landmarks + max_patches_)),
      estimator_(max_landmarks + max_patches_) {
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

namespace {
// Check (iii) over the cues: each cue's inliers count against its own minimum.
bool enough_inliers(const int (&by_type)[kFeatureTypeCount], int inliers, const NodeMatchConfig& cfg) {
  const int patch = by_type[int(FeatureType::Patch)];
  if (patch == 0) return inliers >= cfg.min_inliers;
  const double share = double(inliers - patch) / std::max(1, cfg.min_inliers) +
                       double(patch) / std::max(1, cfg.min_patch_inliers);
  return share >= 1.0;
}
}  // namespace

int NodeMatcher::detect_patches(const PatchInput& in, const Eigen::Isometry3d& prior, const NodeMatchConfig& cfg) {
  if (in.acf.empty() || !in.bank || in.count <= 0) return 0;
  const PatchMatchConfig& pc = cfg.patch;
  const Eigen::Matrix3d R_cv = cam_.T_camera_vehicle.linear();
  const Eigen::Isometry3d T_cam_node = cam_.T_camera_vehicle * prior;
  int added = 0;
  for (int k = 0; k < in.count && added < max_patches_; ++k) {
    const PatchLandmark& lm = in.bank[k];
    const Eigen::Vector4d Xp = lm.X.cast<double>();
    Eigen::Vector4d X;  // in the node's frame
    X.head<3>() = in.T_node_place.linear() * Xp.head<3>() + in.T_node_place.translation() * Xp.w();
    X.w() = Xp.w();
    const Eigen::Vector3d p = T_cam_node.linear() * X.head<3>() + T_cam_node.translation() * X.w();
    if (X.w() != 0 && p.norm() > cfg.max_range_m * std::fabs(X.w())) continue;
    Eigen::Vector2d uv;
    if (!project_to_image(cam_, p, uv)) continue;
    // The window: the prior's uncertainty through the projection (perturbation of the live frame:
    // d p_live = dt + dr x p_live).
    int radius = pc.min_window_cells;
    if (in.prior_covariance) {
      const Eigen::Vector3d p_live = prior.linear() * X.head<3>() + prior.translation() * X.w();
      Eigen::Matrix<double, 3, 6> Jl;
      Jl.leftCols<3>() = Eigen::Matrix3d::Identity() * X.w();
      Jl.rightCols<3>() << 0, p_live.z(), -p_live.y(), -p_live.z(), 0, p_live.x(), p_live.y(), -p_live.x(), 0;
      const double iz = 1.0 / p.z();
      Eigen::Matrix<double, 2, 3> Jp;
      Jp << cam_.fx * iz, 0, -cam_.fx * p.x() * iz * iz, 0, cam_.fy * iz, -cam_.fy * p.y() * iz * iz;
      const Eigen::Matrix<double, 2, 6> J = Jp * R_cv * Jl;
      const Eigen::Matrix2d S = J * (*in.prior_covariance) * J.transpose();
      const double a = S(0, 0), b = S(0, 1), c = S(1, 1);
      const double big = 0.5 * (a + c) + std::sqrt(std::max(0.0, 0.25 * (a - c) * (a - c) + b * b));
      const double sigma_px = std::sqrt(std::max(0.0, big));
      if (std::isfinite(sigma_px))
        radius = std::clamp(int(std::ceil(pc.window_sigmas * sigma_px / kAcfCell)), pc.min_window_cells,
                            pc.max_window_cells);
      else
        radius = pc.max_window_cells;
    }
    const PatchDetector& d = lm.detector;
    const int pcx = patch_cell_for_centre(uv.x(), d.cells_w), pcy = patch_cell_for_centre(uv.y(), d.cells_h);
    if (pcx + radius < 0 || pcy + radius < 0 || pcx - radius + d.cells_w > in.acf.cells_w ||
        pcy - radius + d.cells_h > in.acf.cells_h)
      continue;
    const PatchHit hit = detect_patch(in.acf, d, pcx - radius, pcy - radius, pcx + radius, pcy + radius);
    if (!hit.found || hit.score < pc.threshold || hit.score - hit.lowest < pc.min_peak) continue;
    Association a;
    a.uv = Eigen::Vector2d(hit.u, hit.v);
    a.X = X;
    a.type = FeatureType::Patch;
    assoc_.push_back(a);
    ++added;
  }
  return added;
}

int NodeMatcher::build_associations(const LiveFeature* live, int n, const MapLandmark* lms, int m) {
  for (int i = 0; i < n; ++i) best_for_live_[std::size_t(i)] = -1, best_dist_for_live_[std::size_t(i)] = 1 << 30;
  for (int k = 0; k < m; ++k) {  // ties go to the lower landmark index: deterministic
    const int i = lm_best_[std::size_t(k)];
    if (i >= 0 && lm_dist_[std::size_t(k)] < best_dist_for_live_[std::size_t(i)])
      best_for_live_[std::size_t(i)] = k, best_dist_for_live_[std::size_t(i)] = lm_dist_[std::size_t(k)];
  }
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
                             const Eigen::Isometry3d* prior, const NodeMatchConfig& cfg, std::uint64_t seed,
                             const PatchInput* patches) {
  NodeMatch out;
  n_live = std::min(n_live, int(cell_items_.size()));
  n_lm = std::min(n_lm, int(lm_best_.size()));
  assoc_.clear();
  const int n_patch = prior && patches ? detect_patches(*patches, *prior, cfg) : 0;
  if (prior) {
    index_live(live, n_live);
    match_windowed(live, lms, n_lm, *prior, cfg);
  } else {
    match_global(live, n_live, lms, n_lm, cfg);
  }
  const int n = build_associations(live, n_live, lms, n_lm);
  out.associations = n;
  RansacConfig ransac = cfg.ransac;
  if (n_patch > 0) ransac.min_inliers = std::min(ransac.min_inliers, cfg.min_patch_inliers);
  if (n < std::max(ransac.min_inliers, cfg.solver.min_associations)) return out;
  bool ok = false;
  for (int t = 0; t < kFeatureTypeCount; ++t) ransac.tolerance_scale[t] = cfg.solver.tolerance_scale[t];
  if (n_patch >= cfg.patch.sample_first && n_patch < n) {  // patches first in assoc_
    ransac.sample_prefix = n_patch;
    ransac.prefix_iterations = ransac.max_iterations / 2;
  }
  const PoseSolution s = estimator_.estimate(assoc_.data(), n, cam_, ransac, cfg.solver, seed, mask_.data(), ok);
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
  else if (!enough_inliers(out.inliers_by_type, s.inliers, cfg)) out.status = MatchStatus::TooFewInliers;
  else if (s.inlier_rms_px > cfg.max_inlier_rms_px) out.status = MatchStatus::HighRms;
  else out.status = MatchStatus::Ok;
  return out;
}

}  // namespace dub4
