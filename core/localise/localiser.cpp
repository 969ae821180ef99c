#include "core/localise/localiser.h"

#include <cmath>

#include "core/geometry/euler.h"

namespace dub4 {

const char* ranking_policy_name(RankingPolicy p) { return p == RankingPolicy::Path ? "path" : "distance"; }

const char* localiser_state_name(LocaliserState s) {
  switch (s) {
    case LocaliserState::Uninitialised: return "uninitialised";
    case LocaliserState::Tracking: return "tracking";
    case LocaliserState::Coasting: return "coasting";
    case LocaliserState::Lost: return "lost";
  }
  return "unknown";
}

Localiser::Localiser(const MonoCamera& camera, int width, int height, const LocaliserConfig& cfg)
    : cfg_(cfg),
      search_(cfg.max_candidates * 4),
      region_(cfg.max_candidates),
      order_(cfg.max_candidates),
      ranked_(cfg.max_attempts),
      log_posterior_(cfg.max_candidates),
      prior_(cfg.max_attempts),
      slots_(cfg.max_attempts),
      memory_({cfg.max_paths, cfg.max_path_edges, cfg.max_nodes}),
      recent_(cfg.window_T, cfg.max_attempts, cfg.max_nodes),
      ranker_(memory_, {cfg.max_candidates, cfg.window_T * cfg.max_attempts, 8192}),
      W_(cfg.window_T * cfg.max_attempts),
      Z_(cfg.window_T * cfg.max_attempts),
      tried_(cfg.max_attempts) {
  ranked_.resize(cfg.max_attempts);
  prior_.resize(cfg.max_attempts);
  slots_.resize(cfg.max_attempts);
  matchers_.reserve(cfg.max_workers);
  for (std::uint32_t w = 0; w < cfg.max_workers; ++w) 
    matchers_.push_back(std::make_unique<NodeMatcher>(camera, width, height, cfg.max_live, cfg.max_landmarks, cfg.max_patches));
}

void Localiser::set_map(const GraphView& graph, const NodeLandmarkSource* landmarks) {
  graph_ = graph;
  source_ = landmarks;
}

void Localiser::seed(std::uint32_t node, const Eigen::Isometry3d& T_node_robot, const Eigen::Matrix<double, 6, 6>& covariance) {
  node_ = node;
  T_node_robot_ = T_node_robot;
  cov_ = covariance;
  open_loop_m_ = 0;
  fixed_since_seed_ = false;
  state_ = LocaliserState::Coasting;  // a seed is a prior, not a localisation
}

int Localiser::begin_frame(const Eigen::Isometry3d& T_k_km1, const Eigen::Matrix<double, 6, 6>& motion_cov,
                           const LiveFeature* live, int n_live, std::uint64_t frame) {
  live_ = live;
  n_live_ = n_live;
  frame_ = frame;
  n_ranked_ = 0;
  if (state_ == LocaliserState::Uninitialised || !source_) return 0;
  T_node_robot_ = T_node_robot_ * T_k_km1.inverse();
  // T_k_node = T_k_km1 * T_km1_node: the old uncertainty moves through the motion, the motion's adds.
  cov_ = propagate_pose_covariance(cov_, T_k_km1, motion_cov);
  open_loop_m_ += T_k_km1.translation().norm();
  // The region may be cut at capacity; the nearest hops are kept, which is what ranking wants anyway.
  search_.nodes_within(graph_, node_, T_node_robot_.inverse(), cfg_.search_radius_m, region_);
  // Re-anchor the prior on the nearest node: the search expands only nodes within r of the robot, so
  // a seed left behind while coasting would soon reach nothing but itself.
  std::size_t nearest = 0;
  for (std::size_t k = 1; k < region_.size(); ++k)
    if (region_[k].T_robot_node.translation().squaredNorm() < region_[nearest].T_robot_node.translation().squaredNorm())
      nearest = k;
  if (!region_.empty()) {
    node_ = region_[nearest].node;
    T_node_robot_ = region_[nearest].T_robot_node.inverse();
    // The covariance stays that of the robot's pose: re-anchoring changes the reference node only, through
    // graph edges, whose own uncertainty is the map's, not this estimate's.
  }
  bool ranked = false;
  if (cfg_.policy == RankingPolicy::Path) {
    recent_.summarise(W_, Z_);
    ranked = ranker_.rank(region_, last_matched_, W_, Z_, order_, log_posterior_);
  }
  if (!ranked && !rank_by_distance(region_, order_)) return 0;
  n_ranked_ = int(std::min<std::size_t>(order_.size(), cfg_.max_attempts));
  for (int r = 0; r < n_ranked_; ++r) {
    const NodePose& c = region_[order_[std::size_t(r)]];
    ranked_[std::size_t(r)] = c.node;
    prior_[std::size_t(r)] = c.T_robot_node;
    slots_[std::size_t(r)] = AttemptSlot{c.node, NodeMatch{}, false, false, false, 0};
  }
  return n_ranked_;
}

void Localiser::attempt(int rank, int worker) {
  if (rank < 0 || rank >= n_ranked_ || worker < 0 || std::size_t(worker) >= matchers_.size()) return;
  AttemptSlot& s = slots_[std::size_t(rank)];
  s.ran = true;
  const MapLandmark* lms = nullptr;
  std::uint32_t count = 0;
  if (!source_->landmarks(s.node, lms, count)) return;  // not loaded: no observation of this node
  s.available = true;
  s.landmarks = count;
  // The stream depends on the frame and the node only: the same whichever worker runs it.
  const std::uint64_t seed = frame_ * 0x9E3779B97F4A7C15ull ^ (std::uint64_t(s.node) + 1) * 0xBF58476D1CE4E5B9ull;
  PatchInput pin;
  const PatchInput* patches = nullptr;
  std::uint32_t n_patches = 0;
  if (!acf_.empty() && cfg_.max_patches > 0 && source_->patches(s.node, pin.bank, n_patches, pin.T_node_place)) {
    pin.acf = acf_;
    pin.count = int(std::min<std::uint32_t>(n_patches, std::uint32_t(cfg_.max_patches)));
    pin.prior_covariance = &cov_;
    patches = &pin;
    s.patches = std::uint32_t(pin.count);
  }
  s.match = matchers_[std::size_t(worker)]->match(live_, n_live_, lms, int(count), &prior_[std::size_t(rank)], cfg_.match,
                                                   seed, patches);
  if (!s.match.ok()) return;
  // Check (iv): the match must agree with VO's account of the motion since the last localisation.
  // Before the first one the prior is only the configured start: nothing to agree with.
  if (!fixed_since_seed_) {
    s.agrees = true;
    return;
  }
  const Eigen::Isometry3d d = prior_[std::size_t(rank)].inverse() * s.match.T_live_node;
  const double slack = cfg_.vo_agreement_per_m * open_loop_m_;
  s.agrees = d.translation().norm() <= cfg_.vo_agreement_m + slack &&
             Eigen::AngleAxisd(d.linear()).angle() * 180 / M_PI <= cfg_.vo_agreement_deg + 10 * slack;
}

LocaliserOutput Localiser::end_frame(int attempts_run) {
  LocaliserOutput out;
  out.state = state_;
  out.node = node_;
  out.T_node_robot = T_node_robot_;
  if (state_ == LocaliserState::Uninitialised) return out;
  attempts_run = std::min(attempts_run, n_ranked_);
  out.candidates = int(region_.size());
  int best = -1;
  tried_.clear();
  for (int r = 0; r < attempts_run; ++r) {  // rank order: the outcome does not depend on thread timing
    const AttemptSlot& s = slots_[std::size_t(r)];
    if (!s.ran) continue;
    ++out.attempts;
    if (!s.available) {  // not an observation: W holds what was really tried
      ++out.unavailable;
      continue;
    }
    const bool success = s.match.ok() && s.agrees;
    tried_.push_back({s.node, success});
    if (!success) continue;
    ++out.successes;
    if (best < 0 || s.match.inliers > slots_[std::size_t(best)].match.inliers) best = r;
  }
  recent_.push_iteration(tried_.data(), tried_.size());
  if (best < 0) {
    if (attempts_run > 0) out.best_failure = slots_[0].match.status;
    state_ = open_loop_m_ > cfg_.lost_after_m ? LocaliserState::Lost : LocaliserState::Coasting;
    out.state = state_;
    out.open_loop_m = open_loop_m_;
    out.covariance = cov_;
    return out;
  }
  const AttemptSlot& s = slots_[std::size_t(best)];
  node_ = last_matched_ = s.node;
  fixed_since_seed_ = true;
  T_node_robot_ = s.match.T_live_node.inverse();
  cov_ = s.match.covariance;
  open_loop_m_ = 0;
  state_ = LocaliserState::Tracking;
  if (memory_.open_path() != PathMemory::kNone) memory_.record_match(node_);
  out.state = state_;
  out.localised = true;
  out.node = node_;
  out.T_node_robot = T_node_robot_;
  out.covariance = s.match.covariance;
  out.inliers = s.match.inliers;
  for (int t = 0; t < kFeatureTypeCount; ++t) out.inliers_by_type[t] = s.match.inliers_by_type[t];
  out.inlier_rms_px = s.match.inlier_rms_px;
  return out;
}

}  // namespace dub4
