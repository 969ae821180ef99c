#!/usr/bin/env bash
# The pod's soak (issue 14): `dub4 run` at 16 Hz on the wall clock for HOURS (rounded up to whole loops
# of the log), its camera log played in a loop, the journal on and CAN to a candump log, with every
# allocation of the process counted
# (bench/alloc_probe.c, LD_PRELOAD). While it runs, every INTERVAL seconds a row of the CSV records
# the resident set (/proc/PID/status VmRSS, RssAnon, RssFile), the allocation count, and what the pod's last DUB4_Status
# frame on CAN said (state, pose age, deadline misses, the CAN-error fault). At the end the pod's
# JSON summary gives latency, deadline misses and CAN errors over the whole run, and the summary
# checks the soak's figures: RSS flat within 1 MiB from minute 1, 0 deadline misses, 0 allocations
# after minute 1, the journal on.
#
#   bench/soak.sh HOURS [OUT_DIR]          e.g. nice -n 5 bench/soak.sh 1;  bench/soak.sh 0.05 (3 minutes)
#
#   DUB4_BUILD_DIR      build with firmware/dub4 and bench/libdub4_alloc_probe.so (default: build)
#   DUB4_SOAK_MAP       the pod's map bundle (default: .cache/demo/pod.dub4map, made by scripts/demo.sh)
#   DUB4_SOAK_LOG       the camera log played in a loop (default: .cache/demo/dusk-500m-s4)
#   DUB4_SOAK_INTERVAL  seconds between samples (default: 10, or less for runs under 200 s)
#   DUB4_SOAK_ARGS      more `dub4 run` flags (e.g. "--np 2")
# OUT_DIR (default .cache/soak/<UTC time>) receives soak.csv, summary.txt, run.json, pod.stderr, the
# journal and the candump log. Exit status: 0 when every check passed, 1 when one failed, 2 on usage
# or a pod that did not run.
set -euo pipefail
cd "$(dirname "$0")/.."

usage() {
  sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//' >&2
  exit 2
}
[[ $# -ge 1 && $# -le 2 ]] || usage
hours="$1"
[[ "$hours" =~ ^[0-9]+(\.[0-9]+)?$ ]] || usage

build_dir="${DUB4_BUILD_DIR:-build}"
pod="$build_dir/firmware/dub4"
probe="$build_dir/bench/libdub4_alloc_probe.so"
map="${DUB4_SOAK_MAP:-.cache/demo/pod.dub4map}"
log="${DUB4_SOAK_LOG:-.cache/demo/dusk-500m-s4}"
out="${2:-.cache/soak/$(date -u +%Y%m%dT%H%M%SZ)}"
rate=16

for f in "$pod" "$probe" "$map" "$log/times.txt"; do
  if [[ ! -e "$f" ]]; then
    echo "soak: $f is missing (build: cmake --build $build_dir --target dub4 dub4_alloc_probe; map and log: scripts/demo.sh)" >&2
    exit 2
  fi
done

duration_s=$(awk -v h="$hours" 'BEGIN { printf "%d", h * 3600 + 0.5 }')
[[ $duration_s -ge 60 ]] || { echo "soak: at least 60 s (0.017 h): the checks start at minute 1" >&2; exit 2; }
frames=$(grep -cv '^[[:space:]]*\(#\|$\)' "$log/times.txt")
loops=$(( (duration_s * rate + frames - 1) / frames ))
interval="${DUB4_SOAK_INTERVAL:-}"
if [[ -z "$interval" ]]; then
  interval=10
  [[ $duration_s -ge 200 ]] || interval=5
fi

mkdir -p "$out"
csv="$out/soak.csv" summary="$out/summary.txt" allocs="$out/allocations.bin"
journal="$out/journal.db" candump="$out/can.candump"
rm -f "$journal" "$journal-wal" "$journal-shm" "$candump" "$allocs"

echo "soak: $hours h ($duration_s s): $pod run at $rate Hz, $loops loops of $log ($frames frames), map $map, journal $journal"
echo "soak: sampling every $interval s into $csv"
start=$(date +%s.%N)
# shellcheck disable=SC2086
LD_PRELOAD="$(realpath "$probe")" DUB4_ALLOC_PROBE_FILE="$allocs" \
  "$pod" run --map "$map" --camera "log:$log" --rate "$rate" --clock wall --loops "$loops" \
  --journal "$journal" --can "candump:$candump" --json ${DUB4_SOAK_ARGS:-} >"$out/run.json" 2>"$out/pod.stderr" &
pid=$!
trap 'kill "$pid" 2>/dev/null || true' INT TERM

# The last DUB4_Status frame (id 0x300) of the candump log: "state pose_age_s deadline_misses can_fault".
last_status() {
  local line data v
  line=$(tail -c 8192 "$candump" 2>/dev/null | grep -E '^\([0-9.]+\) [^ ]+ 300#[0-9A-Fa-f]{16}$' | tail -n 1 || true)
  [[ -n "$line" ]] || { echo ",,,"; return; }
  data=${line##*#}
  v=$((16#${data:14:2}${data:12:2}${data:10:2}${data:8:2}${data:6:2}${data:4:2}${data:2:2}${data:0:2}))
  awk -v s=$(((v >> 12) & 15)) -v age=$(((v >> 46) & 1023)) -v miss=$(((v >> 56) & 255)) -v fault=$(((v >> 21) & 1)) \
    'BEGIN { printf "%d,%.3f,%d,%d", s, age * 0.002, miss, fault }'
}

# rss_kib = rss_anon_kib (heap, stacks) + rss_file_kib (mapped files: the bundle's graph pages, which
# the pod drops with MADV_DONTNEED now and then) + shared memory.
echo "t_s,rss_kib,rss_anon_kib,rss_file_kib,allocations,can_bytes,journal_bytes,state,pose_age_s,deadline_misses_can,can_error_fault" >"$csv"
while kill -0 "$pid" 2>/dev/null; do
  sleep "$interval"
  mem=$(awk '/^VmRSS:/ { r = $2 } /^RssAnon:/ { a = $2 } /^RssFile:/ { f = $2 } END { if (r != "") print r "," a "," f }' \
        "/proc/$pid/status" 2>/dev/null || true)
  [[ -n "$mem" ]] || break  # the pod has exited
  n_alloc=$(od -An -t u8 -N 8 "$allocs" 2>/dev/null | tr -d ' ' || true)
  t=$(awk -v s="$start" -v n="$(date +%s.%N)" 'BEGIN { printf "%.1f", n - s }')
  echo "$t,$mem,${n_alloc:-},$(stat -c %s "$candump" 2>/dev/null || echo 0),$(stat -c %s "$journal" 2>/dev/null || echo 0),$(last_status)" >>"$csv"
done
rc=0
wait "$pid" || rc=$?
trap - INT TERM
elapsed=$(awk -v s="$start" -v n="$(date +%s.%N)" 'BEGIN { printf "%.0f", n - s }')

json_num() { grep -o "\"$1\": [-0-9.e+]*" "$out/run.json" | head -n 1 | awk '{ print $2 }'; }
{
  echo "soak: $hours h requested, $elapsed s run; dub4 run exited with $rc; $(git log -1 --format='commit %h' 2>/dev/null || true); load $(cut -d' ' -f1-3 /proc/loadavg)"
  if [[ ! -s "$out/run.json" ]]; then
    echo "no summary from the pod; its stderr:"
    tail -n 20 "$out/pod.stderr"
  else
    echo "frames $(json_num frames), localised $(json_num localised), deadline misses $(json_num deadline_misses) (late $(json_num frames_late), rounds skipped $(json_num rounds_skipped))"
    echo "latency ms: median $(json_num latency_ms_median), p99 $(json_num latency_ms_p99), max $(json_num latency_ms_max)"
    echo "CAN frames $(json_num can_frames), CAN errors $(json_num can_errors); experiences written to the journal $(json_num experiences_written), dropped $(json_num experiences_dropped); faults $(json_num faults); bad frames $(json_num bad_frames)"
    echo "RSS KiB at frame 100 $(json_num rss_kib_frame100), at the end $(json_num rss_kib_end); per loop: $(grep -o '"rss_kib_per_loop": \[[^]]*\]' "$out/run.json" | sed 's/.*\[//; s/\]//')"
  fi
  # From the samples: RSS and allocations from minute 1 to the last sample a full interval before the end
  # (after run() the pod prints its summary, which allocates).
  awk -F, -v end="$elapsed" -v iv="$interval" '
    NR == 1 { next }
    $1 >= 60 && $1 <= end - iv {
      if (!n++) { r0 = $2; a0 = $5; lo = hi = $2; alo = ahi = $3; flo = fhi = $4 }
      if ($2 < lo) lo = $2; if ($2 > hi) hi = $2; a1 = $5; t1 = $1
      if ($3 < alo) alo = $3; if ($3 > ahi) ahi = $3; if ($4 < flo) flo = $4; if ($4 > fhi) fhi = $4
    }
    END {
      if (!n) { print "RSS from minute 1: no samples"; exit }
      printf "RSS from minute 1 (%d samples, to t=%ss): first %d KiB, min %d, max %d, spread %d KiB", n, t1, r0, lo, hi, hi - lo
      printf " (anonymous %d..%d, spread %d KiB; mapped files %d..%d, spread %d KiB)\n", alo, ahi, ahi - alo, flo, fhi, fhi - flo
      printf "allocations from minute 1 to t=%ss: %d (count %d -> %d)\n", t1, a1 - a0, a0, a1
      printf "CHECK rss_flat_1MiB %s\n", (hi - lo <= 1024) ? "pass" : "FAIL"
      printf "CHECK allocations_0 %s\n", (a1 == a0) ? "pass" : "FAIL"
    }' "$csv"
  misses=$(json_num deadline_misses)
  echo "CHECK deadline_misses_0 $([[ "${misses:-x}" == 0 ]] && echo pass || echo FAIL)"
  can_errors=$(json_num can_errors)
  echo "CHECK can_errors_0 $([[ "${can_errors:-x}" == 0 ]] && echo pass || echo FAIL)"
  echo "CHECK journal_on $([[ -s "$journal" ]] && echo pass || echo FAIL)"
  echo "CHECK pod_exit_0 $([[ $rc -eq 0 ]] && echo pass || echo FAIL)"
} | tee "$summary"

[[ -s "$out/run.json" ]] || exit 2
grep -q '^CHECK .* FAIL$' "$summary" && exit 1
exit 0
