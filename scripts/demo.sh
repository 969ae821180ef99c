#!/usr/bin/env bash
# The first README command: installs dependencies, builds, renders the default
# synthetic town (1 km loop, overcast) and runs the pod runtime over it.
set -euo pipefail
cd "$(dirname "$0")/.."

build_dir="${DUB4_BUILD_DIR:-build}"
log_dir=".cache/logs/overcast-1000m-s0"
sheet=".cache/contact-sheet.png"

step() { printf '\n== demo: %s ==\n' "$*"; }

step "1/5 dependencies (scripts/setup.sh)"
./scripts/setup.sh

step "2/5 build (scripts/build.sh)"
./scripts/build.sh

step "3/5 render the synthetic town: overcast, 1000 m, seed 0 -> $log_dir"
mkdir -p .cache/logs
"$build_dir/tools/dub4-sim" render --condition overcast --length 1000 --seed 0 --out "$log_dir"

step "4/5 run the pod runtime over the log"
"$build_dir/firmware/dub4" "$log_dir"

step "5/5 contact sheet of every condition -> $sheet"
"$build_dir/tools/dub4-sim" contact-sheet --out "$sheet"

printf '\n== demo: done ==\n'
echo "  stereo log:    $log_dir"
echo "  contact sheet: $sheet"
echo "  binaries:      $build_dir/firmware/dub4, $build_dir/tools/dub4-sim, $build_dir/tools/dub4-import"
