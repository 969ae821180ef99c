#!/usr/bin/env bash
# Fleet map preparation figures (issue 15, docs/FLEET.md), printed as "figure: value" lines.
#
#   bench/fleet.sh speedup LOG...        wall time of `dub4-map build LOG...` on one machine against the
#                                        same logs through Slurm (scripts/slurm-local.sh): the ingest
#                                        array alone and the whole pipeline; their dumps must agree
#   bench/fleet.sh stages LOG...         CPU seconds (user + sys) per stage and per km of log: ingest of
#                                        each log, then close of the 1st, 2nd, ... part into a map of
#                                        the ones before it (how close grows with the map), then export,
#                                        and the bytes of each region's bundle
#
# BIN (default build/tools) names the directory of dub4-map; WORK (default a new temporary
# directory, removed at the end unless KEEP=1) where maps and parts go. Logs are taken in the order
# given. Needs /usr/bin/time (Debian's time package) for the CPU figures.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
mode="${1:-}"
shift || true
[[ "$mode" == speedup || "$mode" == stages ]] && [[ $# -gt 0 ]] || { sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//'; exit 2; }
bin="$(cd "${BIN:-$repo/build/tools}" && pwd)"
work="${WORK:-$(mktemp -d "${TMPDIR:-/tmp}/dub4-fleet-bench.XXXXXX")}"
mkdir -p "$work"
work="$(cd "$work" && pwd)"
[[ "${KEEP:-0}" == 1 ]] || trap 'rm -rf "$work"' EXIT
logs=()
for l in "$@"; do logs+=("$(cd "$l" && pwd)"); done
now() { date +%s.%N; }
secs() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.1f", b - a }'; }
log_m() {  # metres of route a rendered log drove: the last station of its meta.yml's lateral_s
  sed -n '/^lateral_s:/,/]/p' "$1/meta.yml" | tr -c '0-9.\n' ' ' | tr ' ' '\n' | grep -E '^[0-9]+\.?[0-9]*$' | tail -n 1 |
    awk '{ printf "%.0f", $1 }'
}
echo "load at start: $(cat /proc/loadavg)"

if [[ "$mode" == speedup ]]; then
  t0=$(now)
  "$bin/dub4-map" build "${logs[@]}" --map "$work/one.db" > "$work/one.out" 2> "$work/one.err"
  t1=$(now)
  echo "sequential dub4-map build, ${#logs[@]} logs: $(secs "$t0" "$t1") s wall"
  "$repo/scripts/slurm-local.sh" start "$work/slurm" > /dev/null
  export SLURM_CONF="$work/slurm/slurm.conf"
  trap '"$repo/scripts/slurm-local.sh" stop "$work/slurm" > /dev/null 2>&1 || true; [[ "${KEEP:-0}" == 1 ]] || rm -rf "$work"' EXIT
  printf '%s\n' "${logs[@]}" > "$work/manifest.txt"
  t2=$(now)
  "$repo/tools/fleet/submit.sh" "$work/manifest.txt" --map "$work/fleet.db" --work "$work/fw" --bin "$bin" > "$work/jobs.txt"
  ingest="$(awk '$1 == "ingest" {print $2}' "$work/jobs.txt")"
  close="$(awk '$1 == "close" {print $2}' "$work/jobs.txt")"
  t_ingest=""
  while :; do
    q="$(squeue -h -j "$ingest,$close" -o '%i %T' 2>/dev/null || true)"
    if [[ -z "$t_ingest" ]] && ! grep -q "^${ingest}_" <<< "$q"; then t_ingest=$(now); fi
    [[ -n "$q" ]] || break
    sleep 0.2
  done
  t3=$(now)
  echo "Slurm ingest array (2 CPUs, one task per log): $(secs "$t2" "$t_ingest") s wall, $(awk -v a="$(secs "$t2" "$t_ingest")" -v b="$(secs "$t0" "$t1")" 'BEGIN { printf "%.2f", a / b }')x the sequential build"
  echo "Slurm pipeline, ingest then close: $(secs "$t2" "$t3") s wall, $(awk -v a="$(secs "$t2" "$t3")" -v b="$(secs "$t0" "$t1")" 'BEGIN { printf "%.2f", a / b }')x the sequential build"
  a="$("$bin/dub4-map" dump "$work/one.db" --hash)"
  b="$("$bin/dub4-map" dump "$work/fleet.db" --hash)"
  echo "dumps: one machine $a, Slurm $b: $([[ "$a" == "$b" ]] && echo identical || echo DIFFERENT)"
  echo "load at end: $(cat /proc/loadavg)"
  [[ "$a" == "$b" ]]
  exit
fi

# stages
cpu() {  # cpu OUTFILE CMD...: runs CMD, prints its user + sys seconds
  local out="$1"
  shift
  /usr/bin/time -f '%U %S %e %M' -o "$work/time.txt" "$@" > "$out" 2>&1 || { cat "$out" >&2; return 1; }
  awk '{ printf "%.1f s CPU (%.1f s wall, %d MB peak)", $1 + $2, $3, $4 / 1024 }' "$work/time.txt"
}
cpu_s() { awk '{ printf "%.2f", $1 + $2 }' "$work/time.txt"; }
total_m=0
parts=()
for i in "${!logs[@]}"; do
  m="$(log_m "${logs[$i]}")"
  [[ -n "$m" ]] || m=0
  total_m=$(awk -v a="$total_m" -v b="$m" 'BEGIN { print a + b }')
  part="$work/part$i.db"
  echo "ingest ${logs[$i]} ($m m): $(cpu "$work/ingest$i.out" "$bin/dub4-map" ingest "${logs[$i]}" --out "$part")," \
    "$(awk -v s="$(cpu_s)" -v m="$m" 'BEGIN { if (m > 0) printf "%.0f s CPU per km", s / m * 1000 }')," \
    "part $(( $(stat -c %s "$part") / 1024 )) KB"
  parts+=("$part")
done
for i in "${!parts[@]}"; do
  echo "close part $((i + 1)) into a map of $i experiences: $(cpu "$work/close$i.out" "$bin/dub4-map" close "${parts[$i]}" --map "$work/host.db")," \
    "$(grep -o '[0-9][0-9]* loop closures,' "$work/close$i.out" | tail -n 1 | tr -d ,)"
done
echo "export of ${#parts[@]} experiences ($total_m m of logs): $(cpu "$work/export.out" "$bin/dub4-map" export "$work/host.db" --out "$work/all.dub4map"), $(( $(stat -c %s "$work/all.dub4map") / 1024 )) KB"
for tile in 100 250; do
  "$bin/dub4-map" regions "$work/host.db" --tile-m "$tile" --margin-m 20 > "$work/regions.txt"
  echo "regions of ${tile} m (margin 20 m): $(head -n 1 "$work/regions.txt" | sed 's/^[^:]*: //')"
  while read -r name own _ _ _ _ inb _; do
    "$bin/dub4-map" export "$work/host.db" --region "$name" --tile-m "$tile" --margin-m 20 --out "$work/r.dub4map" > /dev/null 2>&1
    echo "  region $name: $own nodes of its own, $inb in its bundle, $(( $(stat -c %s "$work/r.dub4map") / 1024 )) KB"
  done < <(tail -n +2 "$work/regions.txt")
done
echo "load at end: $(cat /proc/loadavg)"
