#pragma once
// Localisation in the experience graph (thesis §4.3.2, ch. 5), one frame at a time, allocation-free
// after construction and free of threads: the caller runs the attempts, possibly in parallel.
//   begin_frame(): carries the pose prior forward with VO, finds the candidate nodes Y by breadth-first
//                  search around the current node (radius r) and ranks them (Γ_distance or Γ_path).
//   attempt(rank, worker): matches the live features against candidate `rank` (NodeMatcher of that
//                  worker); writes only that rank's slot, so any thread order gives the same result.
//   end_frame(n):  combines slots 0..n-1 in rank order (most inliers wins, ties to the better rank),
//                  applies the failure checks of §3.2.1, records path memory and recent attempts.
// While no attempt succeeds the pose coasts on the motion it is given (VO's, or the caller's
// constant-velocity model when VO failed), the open-loop distance grows, and so does the covariance:
// each frame's motion covariance is added after transporting the old one through the motion (first
// order on SE(3)). A candidate whose landmarks are not available (not in the pod's cache) is not an
// observation: it is left out of the recent-attempt window W, so cache capacity cannot leak into Γ_path.
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <vector>

#include "core/common/fixed_vector.h"
#include "core/graph/graph_search.h"
#include "core/localise/node_matcher.h"
#include "core/localise/path_memory.h"
#include "core/localise/ranking.h"
#include "core/localise/recent_attempts.h"
#include "core/place/fabmap.h"
#include "core/place/vocabulary.h"

namespace dub4 {

// The map's landmarks per node, as the pod's cache or the host's map holds them. Must be safe to call
// from several workers at once while nothing modifies the map.
class NodeLandmarkSource {
 public:
  virtual ~NodeLandmarkSource() = default;
  // False when the node is not available (for example not in the pod's cache).
  virtual bool landmarks(std::uint32_t node, const MapLandmark*& out, std::uint32_t& count) const = 0;
  // The patch bank of the node's place (thesis ch. 6) and the place frame's pose in the node's frame;
  // false when the node has no place or its bank is not available.
  virtual bool patches(std::uint32_t /*node*/, const PatchLandmark*& /*bank*/, std::uint32_t& /*count*/,
                       Eigen::Isometry3d& /*T_node_place*/) const {
    return false;
  }
};

enum class RankingPolicy : std::uint8_t { Distance, Path };

// Place recognition (thesis §4.2, §7.2): with no start pose, or once LOST, the live frame's SURF
// words are looked up in FAB-MAP over every node of the map, and the top_k places are verified by
// pose estimation with no prior (descriptor matching over the whole frame, P3P-RANSAC, Gauss-Newton).
// While lost the search around the dead-reckoned pose goes on: the ranks alternate between the two,
// a recognised place first. A fix from a recognised place has no VO account to agree with (check iv),
// so it must pass check (iii) with min_inliers instead of match.min_inliers.
struct PlaceRecognitionConfig {
  bool enabled = true;
  int top_k = 4;                         // recognised places verified per frame (at most max_attempts)
  int min_inliers = 40;
  double min_probability = 0;            // a place's FAB-MAP posterior must reach this to be tried
  std::uint32_t max_vocabulary_words = 1 << 16;  // capacities of the query's buffers
  std::uint32_t max_query_words = 4096;
  FabMapConfig fabmap;
};
const char* ranking_policy_name(RankingPolicy p);

struct LocaliserConfig {
  // Capacities.
  std::uint32_t max_nodes = 1 << 17;     // graph indices below this (path memory, recent attempts)
  std::uint32_t max_candidates = 512;    // |Y|
  std::uint32_t max_attempts = 16;       // N_p * N_r per frame
  std::uint32_t max_workers = 4;         // matchers, one per worker thread
  int max_live = 2700, max_landmarks = 2700;  // every point cue: 1500 + 600 + 300 + 300 (PointCueConfig)
  int max_patches = 128;                 // detectors one attempt runs (a place's bank; 0: no patch cue)
  std::uint32_t max_path_edges = 1 << 18, max_paths = 1024;
  // Behaviour.
  double search_radius_m = 12;           // r of the breadth-first search
  RankingPolicy policy = RankingPolicy::Path;
  std::uint32_t window_T = 20;           // iterations remembered in W (§5.5.3)
  NodeMatchConfig match;
  PlaceRecognitionConfig place;
  // Check (iv): a localisation must agree with where VO says the robot went since the last one,
  // within base + per_metre * open-loop distance.
  double vo_agreement_m = 0.5, vo_agreement_deg = 3, vo_agreement_per_m = 0.05;
  double lost_after_m = 40;              // open loop this long: LOST (the search still continues)
};

enum class LocaliserState : std::uint8_t { Uninitialised, Tracking, Coasting, Lost };
const char* localiser_state_name(LocaliserState s);

struct AttemptSlot {
  std::uint32_t node = 0;
  NodeMatch match;
  bool ran = false, agrees = false;
  bool available = false;       // the node's landmarks could be read (false: not cached; no observation)
  std::uint32_t landmarks = 0;  // how many it has (what the attempt cost)
  std::uint32_t patches = 0;    // detectors run (ditto)
  bool recognised = false;      // a place recognition candidate: matched with no prior
};

struct LocaliserOutput {
  LocaliserState state = LocaliserState::Uninitialised;
  bool localised = false;                 // this frame matched the map
  std::uint32_t node = 0;                 // the node the pose is relative to
  Eigen::Isometry3d T_node_robot = Eigen::Isometry3d::Identity();
  // Of T_node_robot^-1 (= T_live_node), in the solver's Delta coordinates (translation, rotation; left
  // perturbation in the live frame): the match's when localised, grown by every motion since when not.
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  int inliers = 0, candidates = 0, attempts = 0, successes = 0;
  int inliers_by_type[kFeatureTypeCount] = {};  // of `inliers`, per cue (the winning match's)
  int unavailable = 0;                    // attempts whose node was not available (not in W)
  double open_loop_m = 0;                 // driven since the last localisation
  double inlier_rms_px = 0;
  MatchStatus best_failure = MatchStatus::TooFewAssociations;  // of the best-ranked attempt, when none succeeded
  bool relocalised = false;               // the fix came from a recognised place (no prior)
  int places = 0;                         // recognised places among this frame's candidates
  int query_words = 0;                    // words of the place-recognition query (0: no query)
  double p_new_place = 0;                 // its new-place posterior
};

class Localiser {
 public:
  Localiser(const MonoCamera& camera, int image_width, int image_height, const LocaliserConfig& cfg);

  void set_map(const GraphView& graph, const NodeLandmarkSource* landmarks);
  // The map's vocabulary and place index (place id = node index); without them (the default) there is
  // no place recognition: the localiser starts only from seed().
  void set_place_recognition(const VocabularyView& vocabulary, const PlaceIndexView& index);
  bool has_place_recognition() const { return !vocabulary_.empty() && index_.place_count > 0; }
  PathMemory& path_memory() { return memory_; }
  const LocaliserConfig& config() const { return cfg_; }
  // Where the robot starts: on `node`, at T_node_robot (the configured start, or place recognition),
  // with that prior's covariance.
  void seed(std::uint32_t node, const Eigen::Isometry3d& T_node_robot,
            const Eigen::Matrix<double, 6, 6>& covariance = Eigen::Matrix<double, 6, 6>::Zero());
  // No pose at all (the state before any seed): only place recognition can start localisation.
  void unseed();
  // The pose can no longer be trusted (the camera was blind for a while, so the motion it was carried
  // with was a guess): LOST, and until the next fix only recognised places are tried, with no prior.
  void lose();
  bool has_prior() const { return has_prior_; }

  // Before begin_frame, when place recognition is wanted (no seed yet, or LOST): quantises the live
  // SURF features and queries FAB-MAP. Returns how many places will be tried this frame (the caller
  // loads their landmarks: place_candidates()); 0 when no query is wanted or possible.
  int recognise(const LiveFeature* live, int n_live);
  const std::uint32_t* place_candidates() const { return places_.data(); }
  int place_candidate_count() const { return int(places_.size()); }
  // SURF descriptors recognise() quantised for this frame's query (0: no query): what it cost.
  int last_query_descriptors() const { return queried_ ? int(query_desc_.size()) : 0; }
  // T_k_km1: the motion since the previous frame (VO's, or a constant-velocity guess when VO failed),
  // motion_cov its covariance (Delta coordinates of T_k_km1); live: this frame's features.
  // Returns the number of ranked candidates available for attempts.
  int begin_frame(const Eigen::Isometry3d& T_k_km1, const Eigen::Matrix<double, 6, 6>& motion_cov, const LiveFeature* live,
                  int n_live, std::uint64_t frame_index);
  // This frame's live left ACF image for the patch cue (empty: no patches). Set before the attempts;
  // the caller keeps the buffer alive until end_frame.
  void set_live_acf(const AcfView& acf) { acf_ = acf; }
  void attempt(int rank, int worker);
  LocaliserOutput end_frame(int attempts_run);
  const AttemptSlot& slot(int rank) const { return slots_[std::size_t(rank)]; }
  const Eigen::Isometry3d& prior(int rank) const { return prior_[std::size_t(rank)]; }  // T_live_node guess of rank
  const LiveFeature* live() const { return live_; }
  LocaliserState state() const { return state_; }
  std::uint32_t current_node() const { return node_; }
  const Eigen::Isometry3d& T_node_robot() const { return T_node_robot_; }  // latest estimate or VO prior
  const Eigen::Matrix<double, 6, 6>& covariance() const { return cov_; }     // of T_node_robot (see LocaliserOutput)
  int live_count() const { return n_live_; }

 private:
  void add_candidates(std::size_t n_searched);

  LocaliserConfig cfg_;
  GraphView graph_{};
  const NodeLandmarkSource* source_ = nullptr;
  GraphSearch search_;
  BoundedVector<NodePose> region_;
  BoundedVector<std::uint32_t> order_, ranked_;
  BoundedVector<double> log_posterior_;
  BoundedVector<Eigen::Isometry3d> prior_;  // T_robot_node per rank (T_live_node for the matcher)
  BoundedVector<AttemptSlot> slots_;
  std::vector<std::unique_ptr<NodeMatcher>> matchers_;  // built at construction, one per worker
  PathMemory memory_;
  RecentAttempts recent_;
  PathRanker ranker_;
  BoundedVector<std::uint32_t> W_;
  BoundedVector<std::uint8_t> Z_;
  BoundedVector<Attempt> tried_;
  // Place recognition.
  VocabularyView vocabulary_{};
  PlaceIndexView index_{};
  std::unique_ptr<FabMapQuery> fabmap_;
  BoundedVector<SurfDescriptor> query_desc_;
  BoundedVector<std::uint32_t> query_words_;
  BoundedVector<PlaceCandidate> found_;
  BoundedVector<std::uint32_t> places_;  // this frame's recognised places, best first
  int n_query_words_ = 0;
  double p_new_ = 0;
  // State.
  LocaliserState state_ = LocaliserState::Uninitialised;
  std::uint32_t node_ = 0;                                     // the pose's reference: nearest node
  std::uint32_t last_matched_ = PathRanker::kNotLocalised;     // n_k of Γ_path's prior
  Eigen::Isometry3d T_node_robot_ = Eigen::Isometry3d::Identity();
  Eigen::Matrix<double, 6, 6> cov_ = Eigen::Matrix<double, 6, 6>::Zero();
  double open_loop_m_ = 0;
  bool fixed_since_seed_ = false;  // a localisation since seed(): check (iv) has a reference
  bool queried_ = false;           // recognise() ran a query for this frame
  bool has_prior_ = false;         // T_node_robot_ is a usable prior (seeded or localised, not lost by lose())
  const LiveFeature* live_ = nullptr;
  AcfView acf_;
  int n_live_ = 0, n_ranked_ = 0;
  std::uint64_t frame_ = 0;
};

}  // namespace dub4
