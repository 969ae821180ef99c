// The whole pod with its journal on, every thread counted (tests/vo/alloc_counter.h: malloc, calloc,
// realloc and operator new, on the frame loop, the localisation workers, the status thread and the
// journal's writer): driving the night traverse against a day map, the pod fails to localise, records
// new experiences and the path through them, and its writer commits them to SQLite, all without one
// heap allocation after init. The journal is then merged as the depot would, and the merge finds
// the pod's calibration in it. And the merge's loop closures along a second night experience, against
// the first, scored against ground truth. Its own binary: alloc_counter.h replaces the process's allocator.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>

#include "alloc_counter.h"
#include "firmware/pod/pod_runtime.h"
#include "mapstore/journal_merge.h"
#include "pod_fixture.h"
#include "tools/common/closure_error.h"

using namespace dub4;

TEST(PodJournalRun, NoThreadAllocatesWhileTheJournalRecordsAndWritesNewExperiences) {
  {
    test::AllocationScope control;
    std::vector<int> v(16);
    ASSERT_GT(control.count(), 0) << "the counter must see an allocation, or this test proves nothing";
  }
  const auto& w = test::PodWorld::get();
  ASSERT_TRUE(w.ok);
  const std::string journal = w.dir + "/noalloc.journal", host = w.dir + "/noalloc-host.db";
  for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(journal + suffix);
  pod::PodOptions o;
  o.map_path = w.bundle;
  o.camera = "log:" + w.night_log;  // a day map does not know the night: every pass is new experience
  o.pipeline.patches.enabled = false;  // (its patches localise part of the night: points only here)
  o.can = "candump:" + w.dir + "/noalloc.candump";
  o.rate_hz = 0;
  o.mlock = false;
  o.virtual_clock = true;
  o.journal = journal;
  o.loops = 4;  // at most as many experiences as the journal holds pending: none dropped for capacity
  pod::PodRuntime pod;
  ASSERT_TRUE(pod.init(o).ok);
  pod::PodReport r;
  long allocations = 0;
  {
    test::AllocationScope scope;
    Eigen::internal::set_is_malloc_allowed(false);
    r = pod.run();  // ends with the journal flushed: every experience handed over is written
    Eigen::internal::set_is_malloc_allowed(true);
    allocations = scope.count();
  }
  EXPECT_EQ(allocations, 0) << "heap allocations on some thread of the pod with its journal on";
  EXPECT_GE(r.experiences_written, 2u) << "the journal really recorded and wrote";
  EXPECT_EQ(r.experiences_dropped, 0u);
  EXPECT_GT(r.path_edges_written, 0u);
  EXPECT_FALSE(r.faults & can::kFaultJournalError);

  std::filesystem::copy_file(w.db, host, std::filesystem::copy_options::overwrite_existing);
  for (const char* suffix : {"-wal", "-shm"}) std::filesystem::remove(host + suffix);
  mapstore::MapDb db;
  ASSERT_TRUE(db.open(host, false).ok);
  const mapstore::MergeReport m = mapstore::merge_journal(db, journal);
  ASSERT_TRUE(m.ok()) << m.message;
  EXPECT_EQ(std::uint64_t(m.experiences), r.experiences_written);
  EXPECT_TRUE(m.closures_searched) << "the pod's journal records its calibration: " << m.closures_note;
  EXPECT_TRUE(db.verify().ok);
}

namespace {

pod::PodReport drive(const std::string& log, const std::string& journal) {
  const auto& w = test::PodWorld::get();
  for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(journal + suffix);
  pod::PodOptions o;
  o.map_path = w.bundle;
  o.camera = "log:" + log;
  o.rate_hz = 0;
  o.mlock = false;
  o.virtual_clock = true;
  o.journal = journal;
  // BRIEF on the grayscale image only: with it the pod cannot localise the night against the day map
  // (with every cue it partly can), so each night drive records the whole stretch as a new experience.
  for (int t = 1; t < kPointCueCount; ++t) o.pipeline.cues.enabled[t] = false;
  o.pipeline.patches.enabled = false;
  pod::PodRuntime pod;
  EXPECT_TRUE(pod.init(o).ok);
  return pod.run();
}

// The host experiences a merge added, by id: all after `before` experiences.
std::vector<std::int64_t> added(const mapstore::MapDb& db, std::size_t before) {
  std::vector<mapstore::ExperienceInfo> exps;
  EXPECT_TRUE(db.experiences(exps).ok);
  std::vector<std::int64_t> ids;
  for (std::size_t i = before; i < exps.size(); ++i) ids.push_back(exps[i].id);
  return ids;
}

}  // namespace

// Thesis §4.3.3: a new experience joins the graph wherever it matches older nodes, not only by its
// anchor and resume links. Two night drives against the day map: the first merge adds night
// experience; the second drive's experience (the pod still has the day-only bundle) then closes loops
// along its length against the first night's nodes, found by the builder's closure finder from the
// anchor, no ground truth used. Scored against the renderer's ground truth (tools/common/closure_error).
TEST(PodJournalMerge, ANewExperienceClosesLoopsAlongItsLengthAgainstOlderOnes) {
  const auto& w = test::PodWorld::get();
  ASSERT_TRUE(w.ok);
  sim::RenderRequest req;  // a second night, another seed: another lateral offset and speed profile
  req.length_m = 40, req.seed = 14, req.condition = "night", req.out_dir = w.dir + "/night2";
  sim::RenderResult rendered;
  ASSERT_TRUE(sim::render_log(req, rendered));
  const std::string host = w.dir + "/closures-host.db";
  std::filesystem::copy_file(w.db, host, std::filesystem::copy_options::overwrite_existing);
  for (const char* suffix : {"-wal", "-shm"}) std::filesystem::remove(host + suffix);
  mapstore::MapDb db;
  ASSERT_TRUE(db.open(host, false).ok);
  std::vector<mapstore::ExperienceInfo> day;
  ASSERT_TRUE(db.experiences(day).ok);
  ASSERT_EQ(day.size(), 1u);
  std::map<std::int64_t, std::string> logs = {{day[0].id, w.map_log}};

  const pod::PodReport r1 = drive(w.night_log, w.dir + "/night1.journal");
  ASSERT_GE(r1.experiences_written, 1u);
  const mapstore::MergeReport m1 = mapstore::merge_journal(db, w.dir + "/night1.journal");
  ASSERT_TRUE(m1.ok()) << m1.message;
  ASSERT_TRUE(m1.closures_searched) << m1.closures_note;
  const auto night1 = added(db, 1);
  for (std::int64_t e : night1) logs[e] = w.night_log;

  const pod::PodReport r2 = drive(req.out_dir, w.dir + "/night2.journal");
  ASSERT_GE(r2.experiences_written, 1u);
  const mapstore::MergeReport m2 = mapstore::merge_journal(db, w.dir + "/night2.journal");
  ASSERT_TRUE(m2.ok()) << m2.message;
  const auto night2 = added(db, 1 + night1.size());
  for (std::int64_t e : night2) logs[e] = req.out_dir;
  EXPECT_TRUE(db.verify().ok);
  std::printf("night 1: %d nodes, %d closures along (against the day map); night 2: %d nodes, %d closures along, %d "
              "match attempts\n",
              m1.nodes, m1.closures_along, m2.nodes, m2.closures_along, m2.closure_attempts);
  EXPECT_GE(m2.closures_along, m2.nodes / 2) << "most of the second night's nodes match the first night's";

  // Night against night: landmarks are few and far (lamp-lit), so a match is looser than by day
  // (the builder's day closures: median 6.5 mm); measured here median 0.12 m, max 0.54 m.
  std::vector<host::ClosureError> errors;
  int along = 0;
  for (std::int64_t e : night2) {
    std::vector<host::ClosureError> from_e;
    ASSERT_TRUE(host::closure_errors(db, logs, e, from_e).ok);
    for (const auto& c : from_e) {
      const bool link = std::find(night1.begin(), night1.end(), c.dst_experience) == night1.end();
      if (link) continue;  // the anchor and resume links go to the day map; closures along go to night 1
      ++along;
      EXPECT_LT(c.translation_m, 1.0) << "closure " << c.src << " -> " << c.dst;
      EXPECT_LT(c.rotation_deg, 2.0) << "closure " << c.src << " -> " << c.dst;
      errors.push_back(c);
    }
  }
  EXPECT_EQ(along, m2.closures_along) << "every closure along goes to the older night experience";
  const host::ErrorSummary s = host::summarise(errors);
  EXPECT_LT(s.median_m, 0.25);
  std::printf("closures along night 2: %d, error median %.4f m, p95 %.4f m, max %.4f m; rotation median %.3f deg, "
              "max %.3f deg\n",
              s.count, s.median_m, s.p95_m, s.max_m, s.median_deg, s.max_deg);
}
