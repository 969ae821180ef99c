#!/usr/bin/env bash
# Configures and builds dub4: every target, or only the targets named as arguments
# (scripts/demo.sh builds just the programs the demo runs).
#   DUB4_BUILD_DIR  build directory (default: build)
#   DUB4_BUILD_TYPE CMake build type (default: Release)
#   DUB4_SANITIZE=1 build with AddressSanitizer + UndefinedBehaviorSanitizer
set -euo pipefail
cd "$(dirname "$0")/.."

build_dir="${DUB4_BUILD_DIR:-build}"
build_type="${DUB4_BUILD_TYPE:-Release}"
sanitize=OFF
if [[ "${DUB4_SANITIZE:-0}" == "1" ]]; then
  sanitize=ON
fi

echo "build: configuring $build_dir ($build_type, sanitizers $sanitize)"
cmake -S . -B "$build_dir" \
  -DCMAKE_BUILD_TYPE="$build_type" \
  -DDUB4_SANITIZE="$sanitize"

jobs="$(nproc)"
targets=()
if [[ $# -gt 0 ]]; then
  targets=(--target "$@")
  echo "build: compiling $* with $jobs jobs"
else
  echo "build: compiling everything (programs and tests) with $jobs jobs"
fi
start=$SECONDS
cmake --build "$build_dir" -j"$jobs" "${targets[@]}"
echo "build: done ($build_dir, $((SECONDS - start)) s)"
