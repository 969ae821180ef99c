#pragma once
// `dub4 run`: options from the command line, one pod run, its summary (text or JSON) and the pose log
// an independent CAN decoder can be checked against.
#include <string>
#include <vector>

#include "firmware/config/cli_flags.h"
#include "firmware/config/pod_config.h"
#include "firmware/pod/pod_runtime.h"
#include "firmware/pod/refused_status.h"

namespace dub4::pod {

struct RunSummary {
  PodReport report;
  std::vector<long> rss_kib_per_loop;  // resident memory at the end of each loop
  std::string candump_log, map_error;
};

// The pod's options from the one configuration (firmware/config): what `dub4 run`, demo and bench start from.
PodOptions options_from_config(const config::PodConfig& c);
PodOptions default_options();

// The flags of `dub4 run`, from one table (firmware/config/cli_flags.h) that drives both the parser and
// --help. --config FILE (OpenCV YAML, firmware/config/pod.yml) is read first; then --set NAME=VALUE and
// the aliases (--map, --camera, --can, --journal, --rate, --np, --nr, --start-node, --no-mlock), which
// are entries of the pod's parameter table (firmware/config/param_table.h) with its documentation,
// default and range, apply in command-line order. --loops, --linger and --pose-log are of the run only.
struct RunFlags {
  std::string config;                    // --config FILE
  std::vector<std::string> assignments;  // NAME=VALUE, from --set and the aliases, in order
  int loops = 1;
  double linger_s = 0;
  std::string pose_log;
  bool json = false, print_config = false;
};
cli::Command run_flags(RunFlags& f);
// refused (optional): when the command line parses but the configuration it names is refused (the
// --config file, a --set or flag value, validation), reason is set and can / status_rate_hz /
// linger_s are what could be worked out (the last accepted values), for publish_refused_status.
bool parse_run_options(int argc, char** argv, PodOptions& out, bool& json, std::string& error,
                       RefusedStatus* refused = nullptr);
// Runs the pod; writes the pose log if asked. 0 on success; 3 when the map was unusable (the pod
// still ran, publishing FAULT); 4 when it stopped at pipeline.max_consecutive_bad_frames unreadable
// camera frames in a row; 1 when it could not start (after the FAULT heartbeat of
// publish_refused_status, with FaultCalibrationError when the camera's calib.yml was refused).
int run_pod(const PodOptions& options, RunSummary& summary);
void print_run_summary(const RunSummary& s, bool json);
std::string run_summary_json(const RunSummary& s);

}  // namespace dub4::pod
