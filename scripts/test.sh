#!/usr/bin/env bash
# The second README command: builds dub4 and runs the test suite.
# Exits with ctest's status.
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
exit "$rc"
