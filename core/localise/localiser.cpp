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
      tried_(cfg.max_attempts),
      query_desc_(cfg.place.enabled ? std::size_t(cfg.max_live) : 0),
      query_words_(cfg.place.enabled ? std::size_t(cfg.max_live) : 0),
      found_(cfg.place.enabled ? std::size_t(cfg.max_attempts) : 0),
      places_(cfg.place.enabled ? std::size_t(cfg.max_attempts) : 0) {
  if (cfg.place.enabled)
    fabmap_ = std::make_unique<FabMapQuery>(cfg.max_nodes, cfg.place.max_vocabulary_words, cfg.place.max_query_words);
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

void Localiser::set_place_recognition(const VocabularyView& vocabulary, const PlaceIndexView& index) {
  const bool fits = fabmap_ && vocabulary.word_count <= cfg_.place.max_vocabulary_words &&
                    index.word_count == vocabulary.word_count && index.place_count <= cfg_.max_nodes;
  // prepare(): the per-index work is done here, at init, so that no query costs more than the others.
  const bool ok = fits && fabmap_->prepare(index, cfg_.place.fabmap);
  vocabulary_ = ok ? vocabulary : VocabularyView{};
  index_ = ok ? index : PlaceIndexView{};
}

int Localiser::recognise(const LiveFeature* live, int n_live) {
  queried_ = false;
  places_.clear();
  n_query_words_ = 0;
  p_new_ = 0;
  const bool wanted = (state_ == LocaliserState::Uninitialised || state_ == LocaliserState::Lost);
  if (!wanted || !has_place_recognition() || !source_ || cfg_.place.top_k <= 0) return 0;
  query_desc_.clear();
  for (int i = 0; i < n_live; ++i)
    if (is_surf(live[i].type) && !query_desc_.push_back(live[i].descriptor.surf)) break;
  query_words_.resize(query_desc_.size());
  const int n_words = quantise_words(vocabulary_, query_desc_.data(), int(query_desc_.size()), query_words_.data());
  query_words_.resize(std::size_t(std::max(0, n_words)));
  n_query_words_ = int(query_words_.size());
  queried_ = true;
  if (query_words_.empty()) return 0;
  const int k = std::min<int>(cfg_.place.top_k, int(found_.capacity()));
  found_.resize(std::size_t(k));
  const int got = fabmap_->query(index_, cfg_.place.fabmap, query_words_.data(), int(query_words_.size()), found_.data(), k,
                                 &p_new_);
  found_.resize(std::size_t(std::max(0, got)));
  for (const PlaceCandidate& c : found_)
    if (c.probability >= cfg_.place.min_probability && c.place < graph_.node_count) places_.push_back(c.place);
  return int(places_.size());
}

void Localiser::lose() {
  if (state_ == LocaliserState::Uninitialised) return;
  state_ = LocaliserState::Lost;
  has_prior_ = false;
  fixed_since_seed_ = false;  // check (iv) has no reference any more
}

void Localiser::unseed() {
  has_prior_ = false;
  state_ = LocaliserState::Uninitialised;
  node_ = 0;
  T_node_robot_.setIdentity();
  cov_.setZero();
  open_loop_m_ = 0;
  fixed_since_seed_ = false;
  last_matched_ = PathRanker::kNotLocalised;
}

void Localiser::seed(std::uint32_t node, const Eigen::Isometry3d& T_node_robot, const Eigen::Matrix<double, 6, 6>& covariance) {
  node_ = node;
  T_node_robot_ = T_node_robot;
  cov_ = covariance;
  open_loop_m_ = 0;
  fixed_since_seed_ = false;
  has_prior_ = true;
  state_ = LocaliserState::Coasting;  // a seed is a prior, not a localisation
}

int Localiser::begin_frame(const Eigen::Isometry3d& T_k_km1, const Eigen::Matrix<double, 6, 6>& motion_cov,
                           const LiveFeature* live, int n_live, std::uint64_t frame) {
  live_ = live;
  n_live_ = n_live;
  frame_ = frame;
  n_ranked_ = 0;
  if (!queried_) places_.clear();  // recognise() was not called for this frame
  queried_ = false;
  if (!source_) return 0;
  if (!has_prior_) {  // no pose at all (uninitialised, or lost by lose()): only recognised places
    if (state_ != LocaliserState::Uninitialised) open_loop_m_ += T_k_km1.translation().norm();
    region_.clear();
    add_candidates(0);
    return n_ranked_;
  }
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
  if (!ranked && !rank_by_distance(region_, order_)) order_.clear();
  add_candidates(order_.size());
  return n_ranked_;
}

// Ranks: the search's n_searched candidates (order_ into region_), interleaved with the recognised
// places not among them, a recognised place first; at most max_attempts.
void Localiser::add_candidates(std::size_t n_searched) {
  std::size_t next_searched = 0, next_place = 0;
  auto in_region = [&](std::uint32_t node) {
    for (std::size_t k = 0; k < n_searched; ++k)
      if (region_[order_[k]].node == node) return true;
    return false;
  };
  n_ranked_ = 0;
  bool place_turn = true;
  while (std::uint32_t(n_ranked_) < cfg_.max_attempts && (next_searched < n_searched || next_place < places_.size())) {
    AttemptSlot slot;
    const bool take_place = next_place < places_.size() && (place_turn || next_searched >= n_searched);
    place_turn = !place_turn;
    if (take_place) {
      const std::uint32_t node = places_[next_place++];
      if (in_region(node)) continue;
      slot.node = node;
      slot.recognised = true;
      prior_[std::size_t(n_ranked_)].setIdentity();
    } else {
      const NodePose& c = region_[order_[next_searched++]];
      slot.node = c.node;
      prior_[std::size_t(n_ranked_)] = c.T_robot_node;
    }
    ranked_[std::size_t(n_ranked_)] = slot.node;
    slots_[std::size_t(n_ranked_)] = slot;
    ++n_ranked_;
  }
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
  if (s.recognised) {  // no prior: the whole frame, points only (patch detectors search near a prediction)
    s.match = matchers_[std::size_t(worker)]->match(live_, n_live_, lms, int(count), nullptr, cfg_.match, seed, nullptr);
    s.agrees = s.match.ok() && s.match.inliers >= cfg_.place.min_inliers;
    return;
  }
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
  out.query_words = n_query_words_;
  out.p_new_place = p_new_;
  for (int r = 0; r < n_ranked_; ++r) out.places += slots_[std::size_t(r)].recognised ? 1 : 0;
  const bool uninitialised = state_ == LocaliserState::Uninitialised;
  if (!has_prior_ && n_ranked_ == 0) {
    out.open_loop_m = open_loop_m_;
    return out;
  }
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
    if (!s.recognised) tried_.push_back({s.node, success});  // W: the search's observations only
    if (!success) continue;
    ++out.successes;
    if (best < 0 || s.match.inliers > slots_[std::size_t(best)].match.inliers) best = r;
  }
  if (!uninitialised) recent_.push_iteration(tried_.data(), tried_.size());
  if (best < 0) {
    if (!has_prior_) {  // uninitialised, or lost with no prior: the state stays
      if (attempts_run > 0) out.best_failure = slots_[0].match.status;
      out.open_loop_m = open_loop_m_;
      return out;
    }
    if (attempts_run > 0) out.best_failure = slots_[0].match.status;
    state_ = open_loop_m_ > cfg_.lost_after_m ? LocaliserState::Lost : LocaliserState::Coasting;
    out.state = state_;
    out.open_loop_m = open_loop_m_;
    out.covariance = cov_;
    return out;
  }
  const AttemptSlot& s = slots_[std::size_t(best)];
  out.relocalised = s.recognised;
  node_ = last_matched_ = s.node;
  fixed_since_seed_ = true;
  has_prior_ = true;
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
