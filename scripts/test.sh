#!/usr/bin/env bash
# The second README command: builds dub4 and runs the test suite.
# Exits with ctest's status (and, where the aarch64 run or the sanitizer runs are on, below, with the
# first of their statuses that failed if ctest passed).
set -euo pipefail
cd "$(dirname "$0")/.."

build_dir="${DUB4_BUILD_DIR:-build}"

echo "== test: dependencies (scripts/setup.sh) =="
./scripts/setup.sh

echo "== test: build (scripts/build.sh) =="
./scripts/build.sh

echo "== test: ctest =="
rc=0
ctest --test-dir "$build_dir" --output-on-failure -j2 --timeout 600 || rc=$?
if [[ $rc -eq 0 ]]; then
  echo "== test: all tests passed =="
else
  echo "== test: FAILED (ctest exit status $rc) ==" >&2
fi

# The aarch64 (ECU) build and its tests under QEMU (scripts/cross-aarch64.sh --test, docs/ECU.md):
# on in CI (CI=true), or with DUB4_CROSS_AARCH64=1; DUB4_CROSS_AARCH64=0 turns it off. It builds
# into its own folder (build-aarch64), after the native suite, so its result never hides that one's.
cross="${DUB4_CROSS_AARCH64:-}"
if [[ -z "$cross" && "${CI:-}" == "true" ]]; then
  cross=1
fi
if [[ "$cross" == "1" ]]; then
  echo "== test: aarch64 cross build and QEMU tests (scripts/cross-aarch64.sh --test) =="
  cross_rc=0
  DUB4_BUILD_DIR="${DUB4_CROSS_BUILD_DIR:-build-aarch64}" ./scripts/cross-aarch64.sh --test || cross_rc=$?
  if [[ $cross_rc -ne 0 ]]; then
    echo "== test: FAILED (aarch64 under QEMU: exit status $cross_rc) ==" >&2
    [[ $rc -ne 0 ]] || rc=$cross_rc
  fi
fi
# The sanitizer runs (scripts/sanitize.sh, issue 14): every fuzz target for a bounded time, a focused
# suite under ASan + UBSan, the worker pool, journal and pod tests under TSan, in clang builds of their
# own (build-sanitize, build-tsan), when DUB4_SANITIZE=1 (which also makes scripts/build.sh's native
# build an ASan + UBSan one).
# Not yet on by default in CI: its first whole run here (2026-12-18) found two ASan failures of the
# tests themselves (a second allocation counter without the nothrow forms, a death test expecting
# gcc's ASan), and its TSan part and its time on CI are still to be measured. DUB4_SANITIZE=1 runs it.
sanitize="${DUB4_SANITIZE:-0}"
if [[ "$sanitize" == "1" ]]; then
  echo "== test: sanitizers (scripts/sanitize.sh) =="
  sanitize_rc=0
  ./scripts/sanitize.sh || sanitize_rc=$?
  if [[ $sanitize_rc -ne 0 ]]; then
    echo "== test: FAILED (sanitizers: exit status $sanitize_rc) ==" >&2
    [[ $rc -ne 0 ]] || rc=$sanitize_rc
  fi
fi
exit "$rc"
