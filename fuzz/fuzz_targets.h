#pragma once
// The bodies of the libFuzzer targets (fuzz/README.md): one per parser of untrusted input, each
// taking the bytes of one file (or, where a parser reads two, both: fuzz/README.md says how they are
// split) and handing them to the parser's own entry point, as the tools and the pod do. Shared by
// the fuzz_* programs (fuzz_main.cpp, clang + libFuzzer) and the normal suite's replay test
// (tests/fuzz/test_fuzz_replay.cpp), which runs every seed and every crash file through the same body.
#include <cstddef>
#include <cstdint>
#include <string>

namespace dub4::fuzz {

// What the parser said: accepted, or refused with a message. A crash, hang or sanitizer report is
// never an outcome: the process dies (libFuzzer records the input).
struct Outcome {
  bool accepted = false;
  std::string message;  // the parser's error when refused
};

using TargetFn = Outcome (*)(const std::uint8_t* data, std::size_t size);

struct Target {
  const char* name;  // fuzz_<name> is its program, fuzz/corpus/<name>/ its seeds
  TargetFn run;
  const char* what;  // the entry points it drives
};

// Every target, in the order of fuzz/README.md.
const Target* targets(std::size_t& count);
const Target* find_target(const std::string& name);

// The separator between the two parts of a two-part input (times.txt and groundtruth.txt; pod.yml
// and --set lines): a line "===".
inline constexpr const char* kPartSeparator = "\n===\n";

// The host map the journal-merge target merges into (every exec gets a fresh copy): two experiences
// of six nodes with landmarks, calib_hash kMergeCalibHash. make_seeds records journals against it.
inline constexpr std::uint64_t kMergeCalibHash = 0x00c0ffee12345678ULL;
bool make_merge_host(const std::string& path, std::string& error);

// The scratch directory the targets write their files into (/dev/shm when there is one), private to
// this process and removed at exit.
const std::string& scratch_dir();

}  // namespace dub4::fuzz
