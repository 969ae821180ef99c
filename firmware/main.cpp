// dub4: the pod runtime.
//   dub4 run ...     the pod (firmware/pod/run_pod.cpp)
//   dub4 demo ...    README command 1 after the build (firmware/demo_command.cpp)
//   dub4 bench ...   the N_p x N_r sweep on constrained hardware (firmware/bench_command.cpp)
// `dub4 --help` lists every command with its flags; `dub4 COMMAND --help` one command.
#include <cstdio>
#include <cstring>
#include <string>

#include "firmware/pod/pod_runtime.h"
#include "firmware/pod_commands.h"

namespace {

std::string full_help() {
  dub4::pod::RunFlags r;
  dub4::pod::DemoFlags d;
  dub4::pod::BenchFlags b;
  const dub4::cli::Command run = dub4::pod::run_flags(r), demo = dub4::pod::demo_flags(d), bench = dub4::pod::bench_flags(b);
  return dub4::cli::help("dub4", "The dub4 pod: stereo camera in, pose out on CAN.", {&run, &demo, &bench});
}

int usage_error(const std::string& what, const dub4::cli::Command* c = nullptr) {
  return dub4::cli::usage_error(what, c, "dub4");
}

}  // namespace

static int program_main(int argc, char** argv) {
  const std::string cmd = argc > 1 ? argv[1] : "";
  if (cmd == "--help" || cmd == "-h") {
    std::printf("%s", full_help().c_str());
    return 0;
  }
  if (cmd == "demo") return dub4::pod::demo_command(argc - 2, argv + 2);
  if (cmd == "bench") return dub4::pod::bench_command(argc - 2, argv + 2);
  if (cmd != "run") return usage_error(cmd.empty() ? "dub4: no command" : "dub4: unknown command " + cmd);
  if (dub4::cli::wants_help(argc - 2, argv + 2)) {
    dub4::pod::RunFlags r;
    std::printf("%s", dub4::cli::help(dub4::pod::run_flags(r)).c_str());
    return 0;
  }
  dub4::pod::PodOptions o;
  bool json = false;
  std::string error;
  dub4::pod::RefusedStatus refused;
  if (!dub4::pod::parse_run_options(argc - 2, argv + 2, o, json, error, &refused)) {
    if (!refused.reason.empty()) {  // the configuration, not the command line: say so on CAN, then exit
      std::string can_error;
      dub4::pod::publish_refused_status(refused, can_error);
      std::fprintf(stderr, "dub4 run: configuration refused: %s\n", refused.reason.c_str());
      if (!can_error.empty()) std::fprintf(stderr, "dub4 run: no FAULT status sent: %s\n", can_error.c_str());
      return dub4::pod::kConfigRefusedExitStatus;
    }
    dub4::pod::RunFlags r;
    const dub4::cli::Command run = dub4::pod::run_flags(r);
    return usage_error(error.rfind("dub4 run: ", 0) == 0 ? error : "dub4 run: " + error, &run);
  }
  dub4::pod::RunSummary summary;
  const int rc = dub4::pod::run_pod(o, summary);
  if (rc == 0 || rc == 4) dub4::pod::print_run_summary(summary, json);  // 4: the run ended at bad frames
  return rc;
}

// Any exception is an error message and exit status 70, never an abort (issue 14).
int main(int argc, char** argv) { return dub4::cli::guarded_main("dub4", argc, argv, program_main); }
