// Whole-config checks: each field against its range, then what the modules need of each other's
// capacities. The modules clamp or silently drop work when these do not hold; the pod refuses to start.
#include <algorithm>
#include <charconv>
#include <string>

#include "firmware/config/param_table.h"
#include "firmware/config/pod_config.h"

namespace dub4::config {
namespace {

template <class T>
std::string number(T v) {
  char buf[32];
  return std::string(buf, std::to_chars(buf, buf + sizeof buf, v).ptr);
}

// "a (va) op b (vb): why"
template <class A, class B>
std::string compared(const char* a, A va, const char* op, const char* b, B vb, const char* why) {
  return std::string(a) + " (" + number(va) + ") " + op + " " + b + " (" + number(vb) + "): " + why;
}

}  // namespace

std::vector<std::string> validate_pod_config(const PodConfig& c) {
  std::vector<std::string> problems;
  for (const Param& p : pod_params()) {
    std::string error;
    if (!check_value(p, c, error)) problems.push_back(error);
  }
  const int jobs = c.pool.max_jobs_per_round > 0 ? c.pool.max_jobs_per_round : c.pool.threads;
  const long long attempts = static_cast<long long>(jobs) * c.pool.max_rounds;
  if (c.localiser.max_workers < std::uint32_t(std::max(c.pool.threads, 0)))
    problems.push_back(compared("localiser.max_workers", c.localiser.max_workers, "<", "pool.threads", c.pool.threads,
                                "every pool thread needs its own node matcher"));
  if (c.pool.max_jobs_per_round > c.pool.threads)
    problems.push_back(compared("pool.max_jobs_per_round", c.pool.max_jobs_per_round, ">", "pool.threads",
                                c.pool.threads, "a round runs at most one attempt per thread"));
  if (static_cast<long long>(c.localiser.max_attempts) < attempts)
    problems.push_back(compared("localiser.max_attempts", c.localiser.max_attempts, "<",
                                "jobs per round * pool.max_rounds", attempts,
                                "each attempt of a frame needs its own result slot"));
  if (c.vo.max_features > c.vo.max_raw_corners)
    problems.push_back(compared("vo.max_features", c.vo.max_features, ">", "vo.max_raw_corners",
                                c.vo.max_raw_corners, "bucketing can only keep corners that were detected"));
  // Every enabled point cue's features of one frame (brief-gray: VO's, at most vo.max_features).
  long long cue_features = 0;
  for (int t = 0; t < kPointCueCount; ++t)
    if (c.cues.enabled[t])
      cue_features += t == int(FeatureType::BriefGray) ? std::min(c.cues.capacity[t], c.vo.max_features) : c.cues.capacity[t];
  if (cue_features > c.localiser.max_live)
    problems.push_back(compared("point cue features per frame (cues.*.capacity)", cue_features, ">", "localiser.max_live",
                                c.localiser.max_live, "live features beyond max_live would never be matched against the map"));
  if (const char* why = surf_config_error(c.cues.surf)) problems.push_back(std::string("cues.surf: ") + why);
  if (c.map.capacity.max_landmarks_per_node > std::uint32_t(std::max(c.localiser.max_landmarks, 0)))
    problems.push_back(compared("map.max_landmarks_per_node", c.map.capacity.max_landmarks_per_node, ">",
                                "localiser.max_landmarks", c.localiser.max_landmarks,
                                "a cached node's landmarks beyond max_landmarks would never be matched"));
  const journal::JournalCapacity& j = c.journal.capacity;
  if (j.max_landmarks_per_node < cue_features)
    problems.push_back(compared("journal.max_landmarks_per_node", j.max_landmarks_per_node, "<",
                                "point cue features per frame (cues.*.capacity)", cue_features,
                                "a recorded node would lose landmarks"));
  if (j.max_landmarks_per_experience < j.max_landmarks_per_node)
    problems.push_back(compared("journal.max_landmarks_per_experience", j.max_landmarks_per_experience, "<",
                                "journal.max_landmarks_per_node", j.max_landmarks_per_node,
                                "an experience slot must hold at least one full node"));
  if (j.path_batch > j.max_path_edges)
    problems.push_back(compared("journal.path_batch", j.path_batch, ">", "journal.max_path_edges", j.max_path_edges,
                                "the writer would never see a full batch"));
  if (c.map.capacity.cache_nodes < c.localiser.max_candidates)
    problems.push_back(compared("map.cache_nodes", c.map.capacity.cache_nodes, "<", "localiser.max_candidates",
                                c.localiser.max_candidates, "a candidate that is not cached cannot be attempted"));
  if (c.vo.buckets.cols * c.vo.buckets.rows > kMaxBucketCells)
    problems.push_back(compared("vo.buckets.cols * vo.buckets.rows", c.vo.buckets.cols * c.vo.buckets.rows, ">",
                                "the bucketing limit", kMaxBucketCells, "bucketing would keep no features"));
  if (c.vo.stereo.min_disparity >= c.vo.stereo.max_disparity)
    problems.push_back(compared("vo.stereo.min_disparity", c.vo.stereo.min_disparity, ">=", "vo.stereo.max_disparity",
                                c.vo.stereo.max_disparity, "the disparity search range is empty"));
  if (c.map.prefetch_radius_m < c.localiser.search_radius_m)
    problems.push_back(compared("map.prefetch_radius_m", c.map.prefetch_radius_m, "<", "localiser.search_radius_m",
                                c.localiser.search_radius_m, "candidates beyond the prefetch radius are never loaded"));
  // Last: the capacities together against the ceiling, before anything is allocated.
  if (std::string why = memory_ceiling_problem(c); !why.empty()) problems.push_back(std::move(why));
  return problems;
}

}  // namespace dub4::config
