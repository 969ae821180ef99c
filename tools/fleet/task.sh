#!/usr/bin/env bash
# One Slurm task of tools/fleet/submit.sh: runs one stage of `dub4-map`, retrying it in place.
#   task.sh ingest WORK BIN RETRIES [--cues LIST]        array task $SLURM_ARRAY_TASK_ID: line N+1 of
#                                                        WORK/logs.txt into the part on that line of WORK/parts.txt
#   task.sh close  WORK BIN RETRIES --map MAP [--vocab F] every part of WORK/parts.txt, in order, into MAP
#   task.sh export WORK BIN RETRIES --map MAP --out F     MAP into the bundle F
# Each attempt's exit code goes to WORK/status/STAGE[-N].attempts, one line each; the task exits with
# the last attempt's code, so a stage that fails RETRIES + 1 times fails its job (and afterok stops
# the stages after it).
set -uo pipefail
stage="$1" work="$2" bin="$3" retries="$4"
shift 4

case "$stage" in
  ingest)
    i="${SLURM_ARRAY_TASK_ID:?not an array task}"
    log="$(sed -n "$((i + 1))p" "$work/logs.txt")"
    part="$(sed -n "$((i + 1))p" "$work/parts.txt")"
    [[ -n "$log" && -n "$part" ]] || { echo "task.sh: no line $((i + 1)) in $work/logs.txt" >&2; exit 2; }
    cmd=("$bin/dub4-map" ingest "$log" --out "$part" "$@")
    status="$work/status/ingest-$i.attempts"
    ;;
  close)
    mapfile -t parts < "$work/parts.txt"
    cmd=("$bin/dub4-map" close "${parts[@]}" "$@")
    status="$work/status/close.attempts"
    ;;
  export)
    # dub4-map export takes the map as its argument: --map MAP --out F -> MAP --out F
    [[ "${1:-}" == "--map" ]] || { echo "task.sh: export needs --map MAP" >&2; exit 2; }
    map="$2"
    shift 2
    cmd=("$bin/dub4-map" export "$map" "$@")
    status="$work/status/export.attempts"
    ;;
  *)
    echo "task.sh: unknown stage $stage" >&2
    exit 2
    ;;
esac

rc=1
for attempt in $(seq 1 $((retries + 1))); do
  echo "task.sh: $stage attempt $attempt: ${cmd[*]}"
  "${cmd[@]}"
  rc=$?
  echo "$attempt $rc" >> "$status"
  [[ $rc -eq 0 ]] && break
  echo "task.sh: $stage attempt $attempt failed with exit code $rc" >&2
done
exit $rc
