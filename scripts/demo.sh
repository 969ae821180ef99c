#!/usr/bin/env bash
# The first README command: installs dependencies, builds, then runs `dub4 demo` on the built-in
# synthetic town: renders it where not cached (.cache/demo), builds a host map from two conditions,
# exports the pod map, evaluates and runs the pod on a third condition with CAN to a candump log.
# Builds only the programs the demo runs (not the tests); every long step reports its progress.
set -euo pipefail
cd "$(dirname "$0")/.."

build_dir="${DUB4_BUILD_DIR:-build}"
step() { printf '\n== demo: %s ==\n' "$*"; }

step "1/3 dependencies (scripts/setup.sh)"
./scripts/setup.sh

# `dub4 demo` runs the pod itself and these host programs as subprocesses (firmware/demo_command.cpp).
step "2/3 build the demo's programs (scripts/build.sh dub4 dub4-sim dub4-map dub4-eval)"
./scripts/build.sh dub4 dub4-sim dub4-map dub4-eval

step "3/3 dub4 demo"
"$build_dir/firmware/dub4" demo "$@"
