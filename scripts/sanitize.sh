#!/usr/bin/env bash
# CI's sanitizer runs (issue 14), after the native suite (scripts/test.sh calls this when CI=true or
# DUB4_SANITIZE=1; DUB4_SANITIZE=0 turns it off). Three parts, each in its own clang build at -O1:
#   1. every libFuzzer target (fuzz/README.md) for DUB4_FUZZ_SECONDS (default 45 s) from its seed
#      corpus: any crash, hang (-timeout=10 s), leak or ASan/UBSan report fails;
#   2. a focused suite under ASan + UBSan (the same build: DUB4_FUZZ=ON instruments every library with
#      both): the parsers', map's, journal's, CAN's, configuration's, pod's and core's test binaries,
#      leaving out those the native suite already runs for minutes (test_pod's 2000-frame run, the
#      tools' end-to-end tests, the simulator's);
#   3. the worker pool, journal and pod tests under ThreadSanitizer (DUB4_TSAN=ON).
# Only the targets these need are built. Exit status 0 when all three passed, else the first failure's.
#   DUB4_SANITIZE_BUILD_DIR  ASan + UBSan + fuzz build (default: build-sanitize)
#   DUB4_TSAN_BUILD_DIR      TSan build (default: build-tsan)
#   DUB4_FUZZ_SECONDS        seconds per fuzz target (default 45: 10 targets, 7.5 min)
#   DUB4_SANITIZE_PARTS      which parts to run (default "fuzz asan tsan")
set -euo pipefail
cd "$(dirname "$0")/.."

asan_dir="${DUB4_SANITIZE_BUILD_DIR:-build-sanitize}"
tsan_dir="${DUB4_TSAN_BUILD_DIR:-build-tsan}"
fuzz_seconds="${DUB4_FUZZ_SECONDS:-45}"
parts=" ${DUB4_SANITIZE_PARTS:-fuzz asan tsan} "
jobs="$(nproc)"
fuzz_targets=(calib_yml meta_yml pod_yml pnm times_groundtruth candump landmark_blob bundle map_db journal_merge)
# The ASan + UBSan suite: test binaries (ctest labels) and tests left out by name.
# (test_rectify replaces malloc to count allocations, which ASan owns: left out.)
asan_tests=(test_core test_hal test_geometry test_features test_surf test_patch test_place test_graph
            test_simd test_mapstore test_worker_pool test_path_memory test_can test_node_matcher test_localiser
            test_place_recognition test_journal test_pod_config test_fuzz_replay test_pod test_hardening)
asan_exclude='NoHeapPerFrameOver2000Frames'
tsan_tests=(test_worker_pool test_journal test_pod)
tsan_exclude='NoHeapPerFrameOver2000Frames|WhenVoFailsThePodCoastsAndPublishesGrowingSigmas'

total_start=$SECONDS
rc=0
fail() {
  echo "== sanitize: FAILED: $* ==" >&2
  [[ $rc -ne 0 ]] || rc=1
}

configure() {  # DIR EXTRA_CMAKE_ARGS...
  local dir="$1"
  shift
  cmake -S . -B "$dir" -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" -DDUB4_BUILD_BENCH=OFF "$@" >/dev/null
}

label_regex() {  # the ctest label regex of the test binaries given
  local IFS='|'
  echo "^($*)\$"
}

export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
export TSAN_OPTIONS="${TSAN_OPTIONS:-halt_on_error=1:second_deadlock_stack=1}"

if [[ "$parts" == *" fuzz "* || "$parts" == *" asan "* ]]; then
  echo "== sanitize: ASan + UBSan + libFuzzer build ($asan_dir) =="
  start=$SECONDS
  configure "$asan_dir" -DDUB4_FUZZ=ON -DDUB4_BUILD_TESTS=ON
  build_targets=()
  [[ "$parts" != *" fuzz "* ]] || build_targets+=("${fuzz_targets[@]/#/fuzz_}")
  [[ "$parts" != *" asan "* ]] || build_targets+=("${asan_tests[@]}")
  cmake --build "$asan_dir" -j"$jobs" --target "${build_targets[@]}"
  echo "== sanitize: built in $((SECONDS - start)) s =="
fi

if [[ "$parts" == *" fuzz "* ]]; then
  echo "== sanitize: every fuzz target for $fuzz_seconds s =="
  start=$SECONDS
  work="$(mktemp -d)"
  for t in "${fuzz_targets[@]}"; do
    mkdir -p "$work/$t"
    log="$work/$t.log"
    if "$asan_dir/fuzz/fuzz_$t" -max_total_time="$fuzz_seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
      -artifact_prefix="$work/$t/" "$work/$t" "fuzz/corpus/$t" >"$log" 2>&1; then
      echo "fuzz_$t: $(grep -o 'stat::number_of_executed_units: [0-9]*' "$log" | awk '{ print $2 }') executions, no crash"
    else
      tail -n 40 "$log" >&2
      fail "fuzz_$t (the input is in $work/$t/: copy it to tests/fuzz/crashes/$t/, fuzz/README.md)"
    fi
  done
  echo "== sanitize: fuzzing took $((SECONDS - start)) s =="
fi

if [[ "$parts" == *" asan "* ]]; then
  echo "== sanitize: the focused suite under ASan + UBSan =="
  start=$SECONDS
  ctest --test-dir "$asan_dir" -j"$jobs" --timeout 900 --output-on-failure -L "$(label_regex "${asan_tests[@]}")" \
    -E "$asan_exclude" || fail "tests under ASan + UBSan"
  echo "== sanitize: ASan + UBSan tests took $((SECONDS - start)) s =="
fi

if [[ "$parts" == *" tsan "* ]]; then
  echo "== sanitize: TSan build ($tsan_dir) =="
  start=$SECONDS
  configure "$tsan_dir" -DDUB4_TSAN=ON -DDUB4_BUILD_TESTS=ON
  cmake --build "$tsan_dir" -j"$jobs" --target "${tsan_tests[@]}"
  echo "== sanitize: built in $((SECONDS - start)) s; the worker pool, journal and pod tests under TSan =="
  start=$SECONDS
  ctest --test-dir "$tsan_dir" -j"$jobs" --timeout 900 --output-on-failure -L "$(label_regex "${tsan_tests[@]}")" \
    -E "$tsan_exclude" || fail "tests under TSan"
  echo "== sanitize: TSan tests took $((SECONDS - start)) s =="
fi

if [[ $rc -eq 0 ]]; then
  echo "== sanitize: passed ($((SECONDS - total_start)) s) =="
fi
exit "$rc"
