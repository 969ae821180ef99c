// validate_pod_config: the defaults are usable, and each cross-field or range problem is reported
// once, naming the parameters involved.
#include <gtest/gtest.h>

#include "firmware/config/pod_config.h"

namespace dub4::config {
namespace {

std::string joined(const std::vector<std::string>& problems) {
  std::string s;
  for (const std::string& p : problems) s += p + "\n";
  return s;
}

TEST(Validate, DefaultsAreUsable) { EXPECT_EQ(joined(validate_pod_config(PodConfig{})), ""); }

struct Broken {
  std::vector<const char*> overrides;
  std::vector<const char*> mentions;  // all in the one problem reported
};

std::ostream& operator<<(std::ostream& os, const Broken& b) { return os << b.overrides.front(); }

class ValidateCatches : public ::testing::TestWithParam<Broken> {};

TEST_P(ValidateCatches, ExactlyThisProblem) {
  PodConfig cfg;
  std::string error;
  for (const char* o : GetParam().overrides) ASSERT_TRUE(apply_override(o, cfg, error)) << error;
  const std::vector<std::string> problems = validate_pod_config(cfg);
  ASSERT_EQ(problems.size(), 1u) << joined(problems);
  for (const char* m : GetParam().mentions) EXPECT_NE(problems[0].find(m), std::string::npos) << problems[0];
}

INSTANTIATE_TEST_SUITE_P(
    CrossField, ValidateCatches,
    ::testing::Values(
        Broken{{"pool.threads=8"}, {"localiser.max_workers (4) < pool.threads (8)"}},
        Broken{{"pool.max_rounds=9"}, {"localiser.max_attempts (16) <", "pool.max_rounds", "(18)"}},
        Broken{{"pool.max_jobs_per_round=2", "pool.max_rounds=9"}, {"localiser.max_attempts (16) <", "(18)"}},
        Broken{{"pool.max_jobs_per_round=3"}, {"pool.max_jobs_per_round (3) > pool.threads (2)"}},
        Broken{{"vo.max_raw_corners=1000"}, {"vo.max_features (1500) > vo.max_raw_corners (1000)"}},
        Broken{{"localiser.max_live=1000"}, {"point cue features per frame (cues.*.capacity) (2700) > localiser.max_live (1000)"}},
        Broken{{"localiser.max_live=2000", "cues.surf_inv.enabled=false", "cues.brief_inv.capacity=500"}, {"(2300) > localiser.max_live (2000)"}},
        Broken{{"map.max_landmarks_per_node=3000"},
               {"map.max_landmarks_per_node (3000) > localiser.max_landmarks (2700)"}},
        Broken{{"journal.max_landmarks_per_node=1000"},
               {"journal.max_landmarks_per_node (1000) < point cue features per frame (cues.*.capacity) (2700)"}},
        Broken{{"journal.max_landmarks_per_experience=1000"},
               {"journal.max_landmarks_per_experience (1000) < journal.max_landmarks_per_node (2700)"}},
        Broken{{"journal.path_batch=10000"}, {"journal.path_batch (10000) > journal.max_path_edges (8192)"}},
        Broken{{"map.cache_nodes=100"}, {"map.cache_nodes (100) < localiser.max_candidates (512)"}},
        Broken{{"vo.buckets.cols=64", "vo.buckets.rows=64"}, {"vo.buckets.cols * vo.buckets.rows (4096) >"}},
        Broken{{"vo.stereo.min_disparity=200"}, {"vo.stereo.min_disparity (200) >= vo.stereo.max_disparity (128)"}},
        Broken{{"map.prefetch_radius_m=10"}, {"map.prefetch_radius_m (10", ") < localiser.search_radius_m (12"}}));

// Configs built in code bypass the parsers; validation still applies every field's range.
TEST(Validate, FieldRangesOfConfigsBuiltInCode) {
  const struct {
    void (*breaks)(PodConfig&);
    const char* mentions;
  } cases[] = {
      {[](PodConfig& c) { c.pod.rate_hz = -1; }, "pod.rate_hz: -1 is out of range 0 or [1, 1000]"},
      // Issue 14: a rate of 1e-9 Hz made the frame period 31 years (the run hung).
      {[](PodConfig& c) { c.pod.rate_hz = 1e-9; }, "pod.rate_hz: 1e-09 is out of range 0 or [1, 1000]"},
      {[](PodConfig& c) { c.pod.status_rate_hz = -1; }, "pod.status_rate_hz: -1 is out of range"},
      {[](PodConfig& c) { c.localiser.max_candidates = 0; }, "localiser.max_candidates: 0 is out of range [1, 65536]"},
      {[](PodConfig& c) { c.vo.fast.threshold = 0; }, "vo.fast.threshold: 0 is out of range [1, 254]"},
      {[](PodConfig& c) { c.map.capacity.cache_nodes = 0; }, "map.cache_nodes: 0 is out of range"},
      {[](PodConfig& c) { c.pod.can = "can0"; }, "pod.can: 'can0' must be socketcan:IFACE"},
      {[](PodConfig& c) { c.map.path = "a\nb"; }, "map.path: 'a\nb' must be one line of printable text"},
  };
  for (const auto& k : cases) {
    PodConfig cfg;
    k.breaks(cfg);
    const std::string all = joined(validate_pod_config(cfg));
    EXPECT_NE(all.find(k.mentions), std::string::npos) << k.mentions << " not in:\n" << all;
  }
}

// Issue 14: capacities that passed validation (a 6 GB map cache, a huge journal) ended in an uncaught
// std::bad_alloc at init. Against pod.memory_ceiling_mb they are refused first, with the figures.
TEST(Validate, Issue14CapacitiesBeyondTheMemoryCeilingAreRefusedWithTheFigures) {
  PodConfig cfg;
  std::string error;
  ASSERT_TRUE(apply_override("map.cache_nodes=25000", cfg, error)) << error;  // 25000 x 2700 landmarks
  const PodMemoryBudget b = pod_memory_budget(cfg);
  ASSERT_GT(b.map_cache, 6e9);  // a 6 GB map cache
  const std::string all = joined(validate_pod_config(cfg));
  EXPECT_NE(all.find("pod.memory_ceiling_mb: the capacities need " + std::to_string(b.total()) + " bytes"),
            std::string::npos)
      << all;
  EXPECT_NE(all.find("more than the ceiling of 512 MiB"), std::string::npos) << all;
  EXPECT_NE(all.find("map cache " + std::to_string(b.map_cache)), std::string::npos) << all;
  // The ceiling decides, not a fixed limit: raised, the same capacities validate.
  ASSERT_TRUE(apply_override("pod.memory_ceiling_mb=16384", cfg, error)) << error;
  EXPECT_EQ(joined(validate_pod_config(cfg)), "");

  PodConfig journal;
  for (const char* o : {"journal.path=/data/j.journal", "journal.max_pending_experiences=1024",
                        "journal.max_landmarks_per_experience=67108864"})
    ASSERT_TRUE(apply_override(o, journal, error)) << error;
  const std::string j = joined(validate_pod_config(journal));
  EXPECT_NE(j.find("journal " + std::to_string(pod_memory_budget(journal).journal)), std::string::npos) << j;
  // Without a journal file the journal allocates nothing, and the same capacities cost nothing.
  ASSERT_TRUE(apply_override("journal.path=", journal, error)) << error;
  EXPECT_EQ(joined(validate_pod_config(journal)), "");
}

TEST(Validate, TheDefaultsFitTheCeilingWithACameraToo) {
  PodConfig cfg;
  EXPECT_EQ(memory_ceiling_problem(cfg, 1241, 376), "");
  EXPECT_EQ(memory_ceiling_problem(cfg, 1920, 1080), "");
  std::string error;
  ASSERT_TRUE(apply_override("pod.memory_ceiling_mb=64", cfg, error)) << error;
  const std::string why = memory_ceiling_problem(cfg, 1241, 376);
  EXPECT_NE(why.find("with 1241x376 images, more than the ceiling of 64 MiB"), std::string::npos) << why;
  EXPECT_NE(why.find("vo "), std::string::npos) << why;
}

}  // namespace
}  // namespace dub4::config
