// dub4-eval: the thesis's localisation experiments on logs (thesis §3.2, §5.5, §6.4.1, §7.4.3).
//   dub4-eval --map host.db --log LOG... [options]
//     --np N, --nr N           worker threads and rounds (default 2, 2)
//     --policy path|distance   candidate ranking (default path)
//     --sweep-np 1,2,4         run every log for each N_p (with --policies, both policies)
//     --sweep-nr 1,2           and for each N_r
//     --policies path,distance rankings to run
//     --experiences            the experience policy: failed stretches become experiences (map grows)
//     --record-paths           record path memory into the map
//     --lifelong               logs in order with --experiences and --record-paths; growth curve
//     --nvsn                   N-vs-N: a map from each log alone, localise every other log
//     --cross-validate K       §3.2.3: K folds of the logs; each fold is localised against a map
//                              built from the other folds' logs (no --map needed)
//     --start-node N           bundle node every traverse starts from (default 0; -1: place recognition)
//     --relocalise             place recognition (FAB-MAP): kidnapped starts at random frames of the
//                              logs, then forced losses (--trials, --cover-trials, --trial-seed)
//     --reference-experience ID  global accuracy's reference experience (default: the map's first)
//     --no-deadline            every round runs (comparison only; default: the pod's 1/16 s budget on
//                              the virtual clock, so runs are deterministic and what the pod would do)
//     --report FILE.html       the HTML report;  --json: the numbers on stdout;  --timing: latency in JSON
// The map is exported to a bundle next to the report (or in /tmp) and localised through the pod's loader.
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "mapstore/export_bundle.h"
#include "firmware/config/cli_flags.h"
#include "tools/common/build_with_progress.h"
#include "tools/common/cue_list.h"
#include "tools/common/png_io.h"
#include "tools/common/progress.h"
#include "tools/common/vocab_stage.h"
#include "tools/eval/localise_log.h"
#include "tools/eval/relocalise.h"

namespace {

using dub4::mapstore::Result;

struct Options {
  std::string map, report, start;
  std::vector<std::string> logs;
  std::vector<int> nps, nrs;
  std::vector<dub4::RankingPolicy> policies;
  bool json = false, timing = false, experiences = false, record_paths = false, lifelong = false, nvsn = false;
  int folds = 0;
  bool relocalise = false;
  std::string vocab = dub4::host::shipped_vocabulary_path();  // of the maps built here (--nvsn, --cross-validate)
  dub4::eval::RelocaliseSettings reloc;
  int start_node = 0;
  std::uint64_t reference_experience = 0;
  bool unbounded = false;
  bool cues[dub4::kFeatureTypeCount] = {true, true, true, true, true};
  dub4::config::PodConfig config;  // the pod's defaults with every --set applied
};

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::size_t a = 0;
  for (std::size_t b; (b = s.find(',', a)) != std::string::npos; a = b + 1) out.push_back(s.substr(a, b - a));
  out.push_back(s.substr(a));
  return out;
}

// A comma-separated list of integers in [1, 16] (--np, --nr and their sweeps).
dub4::cli::Flag counts(const char* name, const char* value_name, const char* meaning, std::vector<int>& target) {
  std::string def;
  for (int v : target) {  // appended piecewise: GCC 12's -Wrestrict misfires on "a" + std::string
    if (!def.empty()) def += ',';
    def += std::to_string(v);
  }
  return dub4::cli::custom(name, value_name, meaning, def, [&target](const std::string& v, std::string& e) {
    std::vector<int> out;
    for (const std::string& x : split(v)) {
      long long n = 0;
      if (!dub4::cli::parse_integer(x, n) || n < 1 || n > 16) return e = "'" + x + "' is not an integer in [1, 16]", false;
      out.push_back(int(n));
    }
    target = out;
    return true;
  });
}

dub4::cli::Command command(Options& o) {
  namespace cli = dub4::cli;
  o.nps = {2};
  o.nrs = {2};
  o.policies = {dub4::RankingPolicy::Path};
  const auto policies = [&o](const std::string& v, std::string& e) {
    o.policies.clear();
    for (const std::string& p : split(v)) {
      if (p == "path") o.policies.push_back(dub4::RankingPolicy::Path);
      else if (p == "distance") o.policies.push_back(dub4::RankingPolicy::Distance);
      else return e = "'" + p + "' is not a ranking policy (path, distance)", false;
    }
    return true;
  };
  const auto lifelong = [&o](const std::string&, std::string&) { return o.lifelong = o.experiences = o.record_paths = true; };
  return {"dub4-eval",
          "",
          "the thesis's localisation experiments on logs (§3.2, §5.5, §6.4.1, §7.4.3), scored against their ground\n"
          "truth. The map is exported to a bundle next to the report (or in /tmp) and localised through the pod's\n"
          "loader. Needs --map, except with --nvsn and --cross-validate.",
          {cli::value("--map", "host.db", "the host map to localise against", o.map),
           cli::required(cli::list("--log", "LOG", "the stereo logs to localise, in order", o.logs)),
           counts("--np", "N", "worker threads N_p", o.nps),
           counts("--nr", "N", "rounds N_r per frame", o.nrs),
           counts("--sweep-np", "1,2,4", "run every log for each N_p in the list", o.nps),
           counts("--sweep-nr", "1,2", "and for each N_r in the list", o.nrs),
           cli::custom("--policy", "path|distance", "candidate ranking", "path", policies),
           cli::custom("--policies", "path,distance", "run every log with each ranking in the list", "path", policies),
           cli::flag("--experiences", "the experience policy: failed stretches become experiences (the map grows)",
                     o.experiences),
           cli::flag("--record-paths", "record path memory into the map", o.record_paths),
           cli::custom("--lifelong", "", "logs in order with --experiences and --record-paths; the growth curve", "off",
                       lifelong, cli::Arity::None),
           cli::flag("--nvsn", "N-vs-N: a map from each log alone, every other log localised against it", o.nvsn),
           cli::value("--cross-validate", "K", "K folds of the logs, each against a map of the other folds (0: off)",
                      o.folds, 0, 1000),
           cli::flag("--relocalise", "place recognition: kidnapped starts at random frames, then 10 s of covered camera",
                     o.relocalise),
           cli::value("--trials", "N", "kidnapped starts (--relocalise)", o.reloc.trials, 1, 100000),
           cli::value("--cover-trials", "N", "of those, forced losses (--relocalise)", o.reloc.cover_trials, 0, 100000),
           cli::value("--trial-seed", "S", "the trials' start frames (--relocalise)", o.reloc.seed, 0, UINT64_MAX),
           cli::value("--start-node", "N", "bundle node every traverse starts from (-1: found by place recognition)",
                      o.start_node, -1, INT32_MAX),
           cli::value("--reference-experience", "ID",
                      "global accuracy's reference experience, a host id (0: the map's first)", o.reference_experience, 0,
                      std::uint64_t(INT64_MAX)),
           cli::flag("--no-deadline",
                     "every round runs (comparison only; default: the pod's 1/16 s budget on the virtual clock)",
                     o.unbounded),
           cli::value("--report", "FILE.html", "write the HTML report", o.report),
           cli::value("--vocab", "FILE", "place-recognition vocabulary of the maps built here (--nvsn, --cross-validate); none: none",
                      o.vocab),
           dub4::host::cues_flag(o.cues),
           cli::custom("--set", "NAME=VALUE",
                       "set one pod parameter (dub4 run --print-config lists them); --cues and the flags above win",
                       "none", [&o](const std::string& v, std::string& e) { return dub4::config::apply_override(v, o.config, e); }),
           cli::flag("--json", "print the figures as one JSON object on stdout", o.json),
           cli::flag("--timing", "include per-frame latency in the JSON", o.timing)},
          nullptr,
          0,
          0};
}

bool check(const Options& o, std::string& error) {
  if (o.folds != 0 && (o.folds < 2 || o.folds > int(o.logs.size())))
    error = "dub4-eval: --cross-validate K needs 2 <= K <= the number of logs";
  else if (o.relocalise && (o.nvsn || o.folds))
    error = "dub4-eval: --relocalise runs against --map alone";
  else if (o.map.empty() && !o.nvsn && !o.folds)
    error = "dub4-eval: needs --map (or --nvsn, --cross-validate)";
  return error.empty();
}

std::string scratch_path(const Options& o, const std::string& what) {
  const std::string dir = o.report.empty() ? std::filesystem::temp_directory_path().string()
                                           : std::filesystem::absolute(o.report).parent_path().string();
  return dir + "/dub4-eval-" + std::to_string(::getpid()) + "-" + what;
}

Result export_to(const dub4::mapstore::MapDb& db, const std::string& bundle) {
  dub4::mapstore::ExportReport rep;
  dub4::host::ProgressReporter progress("export the map", "nodes");
  const Result r = dub4::mapstore::export_bundle(db, bundle, rep, [&](std::uint32_t d, std::uint32_t t) { progress.update(long(d), long(t)); });
  progress.finish(r ? "" : "failed");
  return r;
}

std::string describe(const dub4::mapstore::MapDb& db) {
  std::vector<dub4::mapstore::ExperienceInfo> exps;
  std::vector<dub4::mapstore::NodeInfo> nodes;
  db.experiences(exps);
  db.nodes(nodes);
  std::string conds;
  for (const auto& e : exps) conds += (conds.empty() ? "" : ", ") + e.conditions;
  return std::to_string(exps.size()) + " experiences (" + conds + "), " + std::to_string(nodes.size()) + " nodes";
}

// Maps built here extract what the pod extracts by default (VoConfig{}, PointCueConfig{}: the pod's
// defaults, which a test holds equal to the parameter table's), with --cues.
dub4::host::BuildConfig build_config(const Options& o) {
  dub4::host::BuildConfig b;
  std::copy(o.cues, o.cues + dub4::kPointCueCount, b.cues.enabled);
  b.patches = o.cues[int(dub4::FeatureType::Patch)];
  return b;
}

// A map built here gets the place-recognition vocabulary, as `dub4-map build` gives it by default.
Result give_vocabulary(const Options& o, dub4::mapstore::MapDb& db) {
  if (o.vocab == "none") return {};
  std::string what;
  return dub4::host::give_map_vocabulary(db, o.vocab, false, what);
}

// Every log with every (policy, N_p) setting against one map.
Result run_settings(const Options& o, dub4::eval::EvalReport& report) {
  dub4::mapstore::MapDb db;
  if (auto r = db.open(o.map, false); !r) return r;
  report.map_description = describe(db);
  const std::string bundle = scratch_path(o, "map.dub4map");
  if (auto r = export_to(db, bundle); !r) return r;
  for (dub4::RankingPolicy policy : o.policies)
    for (int np : o.nps)
      for (int nr : o.nrs)
      for (const std::string& log : o.logs) {
        dub4::eval::EvalSettings s;
        s.pod = dub4::pod::options_from_config(o.config);
        s.np = np;
        s.nr = nr;
        s.policy = policy;
        s.start_node = o.start_node;
        s.reference_experience = std::int64_t(o.reference_experience);
        s.unbounded = o.unbounded;
        s.experiences = o.experiences;
        s.record_paths = o.record_paths;
        std::copy(o.cues, o.cues + dub4::kPointCueCount, s.pod.pipeline.cues.enabled);
        s.pod.pipeline.patches.enabled = o.cues[int(dub4::FeatureType::Patch)];
        dub4::eval::TraverseResult t;
        double new_metres = 0;
        dub4::host::ProgressReporter progress("localise " + log + " (" + dub4::ranking_policy_name(policy) +
                                                  ", N_p=" + std::to_string(np) + ", N_r=" + std::to_string(nr) + ")",
                                              "frames");
        s.progress = [&progress](int done, int total) { progress.update(done, total); };
        const Result r = dub4::eval::localise_log(db, bundle, log, s, t, &new_metres);
        progress.finish(r ? "" : "failed");
        if (!r) return r;
        std::fprintf(stderr, "%s: %s N_p=%d N_r=%d: P(x>5m) %.4f, P(x>20m) %.4f, RMS lat %.3f m lon %.3f m head %.3f deg, "
                     "%d/%d frames localised, %d new experiences (%.0f m)\n",
                     t.name.c_str(), t.policy.c_str(), np, nr, t.p_fail_5m, t.p_fail_20m, t.rms_lateral_m,
                     t.rms_longitudinal_m, t.rms_heading_deg, t.localised_frames, t.frames, t.new_experiences, new_metres);
        if (o.lifelong) report.growth.push_back({t.condition, t.new_experiences, new_metres});
        report.traverses.push_back(std::move(t));
        if (o.experiences || o.record_paths)  // the map changed: the next traverse sees it
          if (auto r = export_to(db, bundle); !r) return r;
      }
  std::filesystem::remove(bundle);
  return {};
}

// Place recognition: kidnapped starts and forced losses against one map.
Result run_relocalise(const Options& o) {
  dub4::mapstore::MapDb db;
  if (auto r = db.open(o.map, false); !r) return r;
  const std::string bundle = scratch_path(o, "map.dub4map");
  if (auto r = export_to(db, bundle); !r) return r;
  dub4::eval::RelocaliseSettings s = o.reloc;
  s.eval.pod = dub4::pod::options_from_config(o.config);
  s.eval.np = o.nps[0];
  s.eval.nr = o.nrs[0];
  s.eval.policy = o.policies[0];
  s.eval.unbounded = o.unbounded;
  std::copy(o.cues, o.cues + dub4::kPointCueCount, s.eval.pod.pipeline.cues.enabled);
  s.eval.pod.pipeline.patches.enabled = o.cues[int(dub4::FeatureType::Patch)];
  std::vector<dub4::eval::RelocaliseTrial> trials;
  dub4::eval::RelocaliseSummary sum;
  const Result r = dub4::eval::relocalise_logs(db, bundle, o.logs, s, trials, sum);
  std::filesystem::remove(bundle);
  if (!r) return r;
  std::fprintf(stderr,
               "kidnapped: %d/%d correct first fixes within %.0f s (%.1f %%), median %.2f s, %d wrong-place; "
               "forced loss: %d/%d found again within %.0f s (%.1f %%), median %.2f s, %d wrong-place\n",
               sum.fixed_correct, sum.trials, s.window_s, 100 * sum.fraction_correct, sum.median_time_to_fix_s, sum.wrong_place,
               sum.recovered, sum.cover_trials, s.window_s, 100 * sum.fraction_recovered, sum.median_time_to_recover_s,
               sum.recover_wrong_place);
  if (o.json) std::printf("%s\n", dub4::eval::relocalise_json(trials, sum).c_str());
  return {};
}

// N-vs-N (§6.4.1): a map of each log alone, every other log localised against it.
Result run_nvsn(const Options& o, dub4::eval::EvalReport& report) {
  const dub4::host::PngDecoder png;
  auto& m = report.nvsn;
  for (const auto& l : o.logs) {
    const std::string name = (l.back() == '/' ? std::filesystem::path(l).parent_path() : std::filesystem::path(l)).filename().string();
    m.map_names.push_back(name);
    m.live_names.push_back(name);
  }
  m.cells.assign(o.logs.size() * o.logs.size(), -1.0);
  for (std::size_t i = 0; i < o.logs.size(); ++i) {
    const std::string dbp = scratch_path(o, "nvsn.db"), bundle = scratch_path(o, "nvsn.dub4map");
    std::filesystem::remove(dbp);
    {
      dub4::mapstore::MapDb db;
      dub4::host::BuildSummary sum;
      if (auto r = db.open(dbp, true); !r) return r;
      if (auto r = give_vocabulary(o, db); !r) return r;
      if (auto r = dub4::host::build_experience_with_progress(db, o.logs[i], &png, sum, build_config(o)); !r) return r;
      if (auto r = export_to(db, bundle); !r) return r;
      for (std::size_t j = 0; j < o.logs.size(); ++j) {
        if (i == j) continue;
        dub4::eval::EvalSettings s;
        s.pod = dub4::pod::options_from_config(o.config);
        s.np = o.nps[0];
        s.nr = o.nrs[0];
        s.policy = o.policies[0];
        s.unbounded = o.unbounded;
        std::copy(o.cues, o.cues + dub4::kPointCueCount, s.pod.pipeline.cues.enabled);
        s.pod.pipeline.patches.enabled = o.cues[int(dub4::FeatureType::Patch)];
        dub4::eval::TraverseResult t;
        dub4::host::ProgressReporter progress("N-vs-N: map " + m.map_names[i] + ", live " + m.live_names[j], "frames");
        s.progress = [&progress](int done, int total) { progress.update(done, total); };
        const Result r = dub4::eval::localise_log(db, bundle, o.logs[j], s, t);
        progress.finish(r ? "" : "failed");
        if (!r) return r;
        m.cells[i * o.logs.size() + j] = t.p_fail_20m;
        std::fprintf(stderr, "N-vs-N: map %s, live %s: %.4f of the route failed for > 20 m\n", m.map_names[i].c_str(),
                     m.live_names[j].c_str(), t.p_fail_20m);
      }
    }
    for (const auto& p : {dbp, dbp + "-wal", dbp + "-shm", bundle}) std::filesystem::remove(p);
  }
  return {};
}

// Cross-validation (§3.2.3): logs in K folds (round robin); each fold against a map of the others.
Result run_cross_validation(const Options& o, dub4::eval::EvalReport& report) {
  const dub4::host::PngDecoder png;
  for (int fold = 0; fold < o.folds; ++fold) {
    Options f = o;
    f.logs.clear();
    f.map = scratch_path(o, "fold" + std::to_string(fold) + ".db");
    std::filesystem::remove(f.map);
    {
      dub4::mapstore::MapDb db;
      if (auto r = db.open(f.map, true); !r) return r;
      if (auto r = give_vocabulary(o, db); !r) return r;
      for (std::size_t i = 0; i < o.logs.size(); ++i) {
        if (int(i) % o.folds == fold) {
          f.logs.push_back(o.logs[i]);
          continue;
        }
        dub4::host::BuildSummary sum;
        if (auto r = dub4::host::build_experience_with_progress(db, o.logs[i], &png, sum, build_config(o)); !r) return r;
      }
    }
    dub4::eval::EvalReport part;
    if (auto r = run_settings(f, part); !r) return r;
    report.map_description += (fold ? "; fold " : "fold ") + std::to_string(fold) + ": " + part.map_description;
    for (auto& t : part.traverses) report.traverses.push_back(std::move(t));
    for (const auto& p : {f.map, f.map + "-wal", f.map + "-shm"}) std::filesystem::remove(p);
  }
  return {};
}

}  // namespace

static int program_main(int argc, char** argv) {
  Options o;
  const dub4::cli::Command cmd = command(o);
  if (dub4::cli::wants_help(argc - 1, argv + 1)) {
    std::printf("%s", dub4::cli::help(cmd).c_str());
    return 0;
  }
  std::string error;
  if (!dub4::cli::parse(cmd, argc - 1, argv + 1, error) || !check(o, error)) {
    return dub4::cli::usage_error(error, &cmd, "dub4-eval");
  }
  dub4::eval::EvalReport report;
  report.title = o.nvsn ? "dub4 N-vs-N evaluation"
                 : o.lifelong ? "dub4 lifelong localisation"
                 : o.folds ? "dub4 cross-validation (" + std::to_string(o.folds) + " folds)"
                           : "dub4 localisation";
  if (o.relocalise) {
    if (const Result r = run_relocalise(o); !r) {
      std::fprintf(stderr, "dub4-eval: %s\n", r.message.c_str());
      return 1;
    }
    return 0;
  }
  const Result r = o.nvsn ? run_nvsn(o, report) : o.folds ? run_cross_validation(o, report) : run_settings(o, report);
  if (!r) {
    std::fprintf(stderr, "dub4-eval: %s\n", r.message.c_str());
    return 1;
  }
  if (!o.report.empty()) {
    std::ofstream f(o.report, std::ios::trunc);
    f << dub4::eval::report_html(report);
    if (!f.flush()) {
      std::fprintf(stderr, "dub4-eval: cannot write %s\n", o.report.c_str());
      return 1;
    }
  }
  if (o.json) std::printf("%s\n", dub4::eval::report_json(report, o.timing).c_str());
  return 0;
}

// Any exception is an error message and exit status 70, never an abort (issue 14).
int main(int argc, char** argv) { return dub4::cli::guarded_main("dub4-eval", argc, argv, program_main); }
