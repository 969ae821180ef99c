// One libFuzzer program per target: fuzz_<name> runs fuzz_targets.cpp's body of that name
// (DUB4_FUZZ_TARGET, set by fuzz/CMakeLists.txt). Run it on its seed corpus, e.g.
//   build-fuzz/fuzz/fuzz_bundle -max_total_time=60 /tmp/corpus-bundle fuzz/corpus/bundle
#include <cstdio>
#include <cstdlib>

#include "fuzz/fuzz_targets.h"

namespace {
const dub4::fuzz::Target& target() {
  static const dub4::fuzz::Target* t = dub4::fuzz::find_target(DUB4_FUZZ_TARGET);
  if (!t) {
    std::fprintf(stderr, "fuzz: no target named %s\n", DUB4_FUZZ_TARGET);
    std::abort();
  }
  return *t;
}
}  // namespace

// DUB4_FUZZ_VERBOSE=1 prints each input's outcome (triage: fuzz_<name> FILE...).
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const bool verbose = std::getenv("DUB4_FUZZ_VERBOSE") != nullptr;
  const dub4::fuzz::Outcome o = target().run(data, size);
  if (verbose) std::fprintf(stderr, "fuzz: %zu bytes %s%s%s\n", size, o.accepted ? "accepted" : "refused", o.accepted ? "" : ": ",
                            o.message.c_str());
  return 0;
}
