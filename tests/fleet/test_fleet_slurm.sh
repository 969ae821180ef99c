#!/usr/bin/env bash
# The fleet pipeline on a real, single-node Slurm (issue 15): scripts/slurm-local.sh starts munged,
# slurmctld and slurmd; tools/fleet/submit.sh runs ingest as an array, then close and export. The map
# must equal `dub4-map build` of the same logs on one machine, compared as the canonical dump
# (dub4-map dump). One ingest task is killed half-way: its in-place retry must still give that map.
# Exits 77 (ctest: skipped) when Slurm cannot start here, saying why.
#   test_fleet_slurm.sh BIN_DIR REPO_DIR
set -euo pipefail
bin="$(cd "$1" && pwd)"
repo="$(cd "$2" && pwd)"
tmp="$(mktemp -d "${TMPDIR:-/tmp}/dub4-fleet.XXXXXX")"
slurm="$tmp/slurm"
cleanup() {
  "$repo/scripts/slurm-local.sh" stop "$slurm" >/dev/null 2>&1 || true
  rm -rf "$tmp"
}
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; for f in "$tmp"/work/logs/*.out; do echo "--- $f" >&2; tail -n 20 "$f" >&2; done; exit 1; }

rc=0
"$repo/scripts/slurm-local.sh" start "$slurm" || rc=$?
if [[ $rc -eq 3 ]]; then
  echo "SKIP: Slurm cannot start here: $(cat "$slurm/why.txt" 2>/dev/null)"
  exit 77
fi
[[ $rc -eq 0 ]] || fail "slurm-local.sh start exited $rc"
export SLURM_CONF="$slurm/slurm.conf"

# Four short logs of the network town: two conditions, two traverses each, one route.
logs=()
i=0
for spec in "overcast 1" "sunny-afternoon 2" "dusk 3" "overcast 4"; do
  set -- $spec
  "$bin/dub4-sim" render --out "$tmp/log$i" --length 30 --condition "$1" --seed "$2" --route-seed 7 --quiet
  logs+=("$tmp/log$i")
  i=$((i + 1))
done
printf '%s\n' log0 log1 log2 log3 > "$tmp/manifest.txt"

# One machine.
"$bin/dub4-map" build "${logs[@]}" --map "$tmp/local.db" > "$tmp/local.out" 2>&1 || { cat "$tmp/local.out"; fail "dub4-map build"; }
"$bin/dub4-map" dump "$tmp/local.db" > "$tmp/local.dump"

# Slurm.
"$repo/tools/fleet/submit.sh" "$tmp/manifest.txt" --map "$tmp/fleet.db" --work "$tmp/work" --bundle "$tmp/fleet.dub4map" \
  --bin "$bin" --retries 2 --mem-mb 2000 > "$tmp/jobs.txt"
cat "$tmp/jobs.txt"
ingest="$(awk '$1 == "ingest" {print $2}' "$tmp/jobs.txt")"
close="$(awk '$1 == "close" {print $2}' "$tmp/jobs.txt")"
export_job="$(awk '$1 == "export" {print $2}' "$tmp/jobs.txt")"
[[ -n "$ingest" && -n "$close" && -n "$export_job" ]] || fail "submit.sh printed no job ids"

# Kill array task 2's dub4-map ingest half-way: once its part's temporary file exists.
killed=0
for _ in $(seq 1 1200); do
  pid="$(pgrep -f "dub4-map ingest $tmp/log2 " | head -n 1 || true)"
  if [[ -n "$pid" ]] && [[ -f "$tmp/work/parts/00002.db.tmp" ]]; then
    sleep 1
    kill -9 "$pid" 2>/dev/null && killed=1
    break
  fi
  sleep 0.1
done
[[ $killed -eq 1 ]] || fail "could not catch array task 2's ingest running"
echo "killed array task 2's ingest (pid $pid) half-way"

# Wait for the three jobs (at most 30 min).
for _ in $(seq 1 1800); do
  [[ -z "$(squeue -h -j "$ingest,$close,$export_job" 2>/dev/null)" ]] && break
  sleep 1
done
[[ -z "$(squeue -h -j "$ingest,$close,$export_job" 2>/dev/null)" ]] || fail "the jobs did not finish in 30 min"
for j in "$close" "$export_job"; do
  state="$(scontrol show job "$j" | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' | head -n 1)"
  [[ "$state" == "COMPLETED" ]] || fail "job $j: $state"
done

# Task 2 ran twice: the kill, then the retry.
attempts="$(cat "$tmp/work/status/ingest-2.attempts")"
echo "array task 2 attempts (attempt rc): $(echo $attempts)"
[[ "$(wc -l < "$tmp/work/status/ingest-2.attempts")" -eq 2 ]] || fail "array task 2 was not retried once: $attempts"
[[ "$(tail -n 1 "$tmp/work/status/ingest-2.attempts")" == "2 0" ]] || fail "array task 2's retry failed: $attempts"
compgen -G "$tmp/work/parts/*.tmp*" > /dev/null && fail "a temporary part was left behind"

"$bin/dub4-map" dump "$tmp/fleet.db" > "$tmp/fleet.dump"
if ! cmp -s "$tmp/local.dump" "$tmp/fleet.dump"; then
  diff "$tmp/local.dump" "$tmp/fleet.dump" | head -n 20 >&2
  fail "the Slurm map differs from dub4-map build's"
fi
"$bin/dub4-map" verify "$tmp/fleet.dub4map" || fail "the exported bundle does not verify"
echo "identical: $(tail -n 1 "$tmp/fleet.dump") ($(grep -c . "$tmp/fleet.dump") lines); the bundle verifies"
