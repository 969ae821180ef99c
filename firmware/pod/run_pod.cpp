#include "firmware/pod/run_pod.h"

#include "firmware/config/param_table.h"
#include "firmware/config/pod_config.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>

#include "hal/log/stereo_log.h"

namespace dub4::pod {

int run_started(PodRuntime& pod, const PodOptions& o, RunSummary& s);

PodOptions options_from_config(const config::PodConfig& c) {
  PodOptions o;
  o.map_path = c.map.path;
  o.camera = c.pod.camera;
  o.can = c.pod.can;
  o.rate_hz = c.pod.rate_hz;
  o.status_rate_hz = c.pod.status_rate_hz;
  o.sensor_timeout_periods = c.pod.sensor_timeout_periods;
  o.start_node = c.pod.start_node;
  o.mlock = c.pod.mlockall;
  o.publish_margin_ms = c.pod.publish_margin_ms;
  o.virtual_clock = c.pod.clock == config::FrameClockKind::virtual_clock;
  o.pose_records = c.pod.pose_records;
  o.latency_bin_us = c.pod.latency_bin_us;
  o.latency_range_ms = c.pod.latency_range_ms;
  o.journal = c.journal.path;
  o.journal_capacity = c.journal.capacity;
  o.min_experience_m = c.journal.min_experience_m;
  o.pipeline.vo = c.vo;
  o.pipeline.cues = c.cues;
  o.pipeline.localiser = c.localiser;
  o.pipeline.bundle = c.map.capacity;
  o.pipeline.pool = c.pool;
  o.pipeline.prefetch_margin_m = std::max(0.0, c.map.prefetch_radius_m - c.localiser.search_radius_m);
  o.pipeline.coast_sigma_fraction = c.pipeline.coast_sigma_fraction;
  o.pipeline.coast_sigma_m = c.pipeline.coast_sigma_m;
  o.pipeline.coast_sigma_deg = c.pipeline.coast_sigma_deg;
  o.pipeline.lost_after_blind_s = c.pipeline.lost_after_blind_s;
  o.pipeline.cue_thread = c.pipeline.cue_thread;
  o.pipeline.patches = c.pipeline.patches;
  o.max_consecutive_bad_frames = c.pipeline.max_consecutive_bad_frames;
  const config::PodMemoryBudget b = config::pod_memory_budget(c);
  o.budget_pipeline_bytes = b.map_cache + b.map_search + b.localiser + b.vo + b.cues + b.patches;
  o.budget_journal_bytes = b.journal;
  o.budget_records_bytes = b.records;
  return o;
}

PodOptions default_options() { return options_from_config(config::PodConfig{}); }

namespace {

// A flag that is another name for one entry of the parameter table: it documents and sets that entry.
cli::Flag alias(const char* flag, const char* value_name, const char* param, RunFlags& f) {
  const config::Param* p = config::find_param(param);
  if (!p) std::abort();  // a programming error, caught by every test that starts the pod
  const std::string def = *p->default_text ? p->default_text : "none";
  return cli::custom(flag, value_name, std::string(p->doc) + " (= --set " + param + ")", def,
                     [&f, param](const std::string& v, std::string&) {
                       f.assignments.push_back(std::string(param) + "=" + v);
                       return true;
                     });
}

}  // namespace

cli::Command run_flags(RunFlags& f) {
  return {"dub4 run",
          "",
          "runs the pod: camera in, pose out on CAN, within the fixed memory budget and the frame deadline\n"
          "(docs/POD.md). Needs a map and a camera, from the flags or the configuration.",
          {cli::value("--config", "FILE", "the pod's configuration, OpenCV YAML (firmware/config/pod.yml); read first",
                      f.config),
           cli::custom("--set", "NAME=VALUE", "set one parameter of the configuration (--print-config lists them)",
                       "none",
                       [&f](const std::string& v, std::string&) {
                         f.assignments.push_back(v);
                         return true;
                       }),
           cli::flag("--print-config", "print every parameter with its value and documentation to stderr",
                     f.print_config),
           alias("--map", "pod.dub4map", "map.path", f),
           alias("--camera", "log:DIR", "pod.camera", f),
           alias("--can", "socketcan:IFACE|candump:FILE|none", "pod.can", f),
           alias("--journal", "FILE", "journal.path", f),
           alias("--rate", "HZ", "pod.rate_hz", f),
           alias("--clock", "wall|virtual", "pod.clock", f),
           alias("--np", "N", "pool.threads", f),
           alias("--nr", "N", "pool.max_rounds", f),
           alias("--start-node", "ID", "pod.start_node", f),
           cli::custom("--no-mlock", "", "do not lock the pod's memory (= --set pod.mlockall=false)", "lock",
                       [&f](const std::string&, std::string&) {
                         f.assignments.push_back("pod.mlockall=false");
                         return true;
                       },
                       cli::Arity::None),
           cli::value("--loops", "N", "play the camera log this many times, re-seeding at the start node each time",
                      f.loops, 1, 1000000),
           cli::value("--linger", "S", "after the camera stops, keep the heartbeat going this many seconds",
                      f.linger_s, 0, 86400),
           cli::value("--pose-log", "FILE", "write the poses as the pod held them (for checking a CAN decoder)",
                      f.pose_log),
           cli::flag("--json", "print the run's summary as one JSON object", f.json)},
          nullptr,
          0,
          0};
}

namespace {

// Where and how often to say that the configuration was refused: the config file if it loaded, then
// every assignment that applies on its own, in order (the refused ones are skipped).
RefusedStatus refused_status(const RunFlags& f, const std::string& reason) {
  config::PodConfig cfg;
  std::string ignored;
  if (!f.config.empty()) config::load_pod_config(f.config, cfg, ignored);
  for (const std::string& a : f.assignments) config::apply_override(a, cfg, ignored);
  RefusedStatus r;
  r.can = cfg.pod.can;
  r.status_rate_hz = cfg.pod.status_rate_hz;
  r.linger_s = f.linger_s;
  r.reason = reason;
  return r;
}

}  // namespace

bool parse_run_options(int argc, char** argv, PodOptions& o, bool& json, std::string& error, RefusedStatus* refused) {
  RunFlags f;
  const cli::Command c = run_flags(f);
  if (!cli::parse(c, argc, argv, error)) return false;
  config::PodConfig cfg;
  const auto refuse = [&] {
    if (refused) *refused = refused_status(f, error);
    return false;
  };
  if (!f.config.empty() && !config::load_pod_config(f.config, cfg, error)) return refuse();
  for (const std::string& a : f.assignments)
    if (!config::apply_override(a, cfg, error)) return refuse();
  if (const auto problems = config::validate_pod_config(cfg); !problems.empty()) {
    error = "configuration: " + problems.front();
    return refuse();
  }
  // The budget again with the camera's image size (its buffers), before init allocates anything. A
  // calibration that does not read is init's to refuse (with FaultCalibrationError).
  if (hal::LogCalib calib; cfg.pod.camera.rfind("log:", 0) == 0 &&
                           hal::read_log_calib(cfg.pod.camera.substr(4) + "/calib.yml", calib))
    if (std::string why = config::memory_ceiling_problem(cfg, calib.calib.width, calib.calib.height); !why.empty()) {
      error = "configuration: " + why;
      return refuse();
    }
  if (f.print_config) std::fprintf(stderr, "%s", config::describe_pod_config(cfg).c_str());
  o = options_from_config(cfg);
  o.loops = f.loops;
  o.linger_s = f.linger_s;
  o.pose_log = f.pose_log;
  json = f.json;
  if (o.map_path.empty() || o.camera.empty()) {
    error = "run needs --map and --camera (or map.path and pod.camera in the config)";
    return false;
  }
  return true;
}

namespace {

// init refused to start: the FAULT heartbeat on the configured bus (after the pod that may hold it
// is gone), with FaultCalibrationError when the camera's calib.yml is what was refused.
void refused_heartbeat(const PodOptions& o) {
  RefusedStatus r;
  r.can = o.can;
  r.status_rate_hz = o.status_rate_hz;
  r.linger_s = o.linger_s;
  hal::LogCalib calib;
  if (o.camera.rfind("log:", 0) == 0 && !hal::read_log_calib(o.camera.substr(4) + "/calib.yml", calib))
    r.faults |= can::kFaultCalibrationError;
  std::string error;
  publish_refused_status(r, error);
  if (!error.empty()) std::fprintf(stderr, "dub4: no FAULT status sent: %s\n", error.c_str());
}

}  // namespace

int run_pod(const PodOptions& o, RunSummary& s) {
  auto pod = std::make_unique<PodRuntime>();
  if (auto st = pod->init(o); !st) {
    std::fprintf(stderr, "dub4: %s\n", st.message);
    pod.reset();
    refused_heartbeat(o);
    return 1;
  }
  return run_started(*pod, o, s);
}

int run_started(PodRuntime& pod, const PodOptions& o, RunSummary& s) {
  s.report = pod.run();
  s.rss_kib_per_loop = pod.rss_kib_per_loop();
  s.map_error = pod.map_error();
  if (o.can.rfind("candump:", 0) == 0) s.candump_log = o.can.substr(8);
  const PodReport& r = s.report;
  if (!o.pose_log.empty() && (r.pose_log_errors || r.poses_dropped)) {
    // The run went on; the file the caller asked for is incomplete.
    std::fprintf(stderr, "dub4: %s is incomplete: %llu write errors, %llu poses dropped (writer behind; pod.pose_records)\n",
                 o.pose_log.c_str(), (unsigned long long)r.pose_log_errors, (unsigned long long)r.poses_dropped);
    return 1;
  }
  if (r.stopped_on_bad_frames) return 4;  // the camera gave max_consecutive_bad_frames unreadable frames in a row
  return s.map_error.empty() ? 0 : 3;
}

std::string run_summary_json(const RunSummary& s) {
  const PodReport& r = s.report;
  char buf[1536];
  std::snprintf(buf, sizeof buf,
                "{\"frames\": %d, \"localised\": %d, \"constant_velocity\": %d, \"deadline_misses\": %d, "
                "\"rounds_skipped\": %d, \"frames_late\": %d, \"unlocalised_cut\": %d, "
                "\"latency_ms_median\": %.3f, \"latency_ms_p99\": %.3f, \"latency_ms_max\": %.3f, \"latency_bin_ms\": %.3f, "
                "\"can_frames\": %llu, \"can_errors\": %llu, \"experiences_written\": %llu, \"experiences_dropped\": %llu, "
                "\"poses_dropped\": %llu, \"pose_log_errors\": %llu, \"memory_locked\": %s, \"map_page_releases\": %llu, "
                "\"map_page_release_failures\": %llu, \"map_unlock_failures\": %llu, "
                "\"rss_kib_frame100\": %ld, \"rss_kib_end\": %ld, \"final_state\": %d, \"faults\": %d, "
                "\"bad_frames\": %d, \"bad_frames_max_run\": %d, \"stopped_on_bad_frames\": %s, \"map_record_faults\": %llu, "
                "\"candump_log\": \"%s\"}",
                r.frames, r.localised, r.constant_velocity, r.deadline_misses, r.rounds_skipped, r.frames_late,
                r.unlocalised_cut, r.latency_ms_median, r.latency_ms_p99, r.latency_ms_max, r.latency_bin_ms,
                (unsigned long long)r.can_frames, (unsigned long long)r.can_errors,
                (unsigned long long)r.experiences_written, (unsigned long long)r.experiences_dropped,
                (unsigned long long)r.poses_dropped, (unsigned long long)r.pose_log_errors, r.memory_locked ? "true" : "false",
                (unsigned long long)r.map_page_releases, (unsigned long long)r.map_page_release_failures,
                (unsigned long long)r.map_unlock_failures, r.rss_kib_frame100, r.rss_kib_end, int(r.final_state),
                int(r.faults), r.bad_frames, r.bad_frames_max_run, r.stopped_on_bad_frames ? "true" : "false",
                (unsigned long long)r.map_record_faults, s.candump_log.c_str());
  std::string out(buf);
  out.pop_back();  // the closing brace
  out += ", \"rss_kib_per_loop\": [";
  for (std::size_t i = 0; i < s.rss_kib_per_loop.size(); ++i) out += (i ? ", " : "") + std::to_string(s.rss_kib_per_loop[i]);
  return out + "]}";
}

void print_run_summary(const RunSummary& s, bool json) {
  const PodReport& r = s.report;
  if (json) {
    std::printf("%s\n", run_summary_json(s).c_str());
    return;
  }
  if (r.bad_frames > 0)
    std::printf("dub4: %d camera frames could not be read and were coasted over (at most %d in a row)%s\n", r.bad_frames,
                r.bad_frames_max_run, r.stopped_on_bad_frames ? "; the run stopped there" : "");
  std::printf("dub4: %d frames, %d localised, %d coasted on constant velocity (VO failed), %d deadline misses (%d late, %d rounds skipped), latency median %.1f ms, "
              "p99 %.1f ms, %llu CAN frames (%llu errors), resident %ld KiB at frame 100, %ld KiB at the end\n",
              r.frames, r.localised, r.constant_velocity, r.deadline_misses, r.frames_late, r.rounds_skipped, r.latency_ms_median, r.latency_ms_p99,
              (unsigned long long)r.can_frames, (unsigned long long)r.can_errors, r.rss_kib_frame100, r.rss_kib_end);
}

}  // namespace dub4::pod
