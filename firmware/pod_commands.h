#pragma once
// The dub4 command's subcommands: run (the pod), demo (README command 1), bench (constrained hardware).
// Each has one flag table (firmware/config/cli_flags.h) for its parser and its --help.
#include <string>

#include "firmware/config/cli_flags.h"
#include "firmware/pod/run_pod.h"

namespace dub4::pod {

struct DemoFlags {
  bool json = false;
  double length_m = 500;
  std::string cache = ".cache/demo";
};
cli::Command demo_flags(DemoFlags& f);
int demo_command(int argc, char** argv);  // argv: what follows "demo"

struct BenchFlags {
  bool json = false;
  std::string map = ".cache/demo/pod.dub4map", camera = "log:.cache/demo/dusk-500m-s4";
  double rate_hz = 0;
};
cli::Command bench_flags(BenchFlags& f);
int bench_command(int argc, char** argv);  // argv: what follows "bench"

}  // namespace dub4::pod
