#!/usr/bin/env bash
# Submits the host map's preparation to Slurm (docs/FLEET.md):
#   1. ingest: one array task per log of the manifest (`dub4-map ingest LOG --out PART.db`), each
#      retried in place up to --retries times when it fails (a killed or crashed task leaves no part:
#      ingest writes under a temporary name and renames);
#   2. close: after every ingest task succeeded (--dependency=afterok), `dub4-map close` of the parts
#      in the manifest's order into the host map;
#   3. export: after close succeeded, `dub4-map export` of the host map into a bundle (--bundle).
# Prints one line per job, "ingest|close|export JOBID", and exits 0 once all three are submitted.
#
#   tools/fleet/submit.sh MANIFEST --map host.db [--work DIR] [--bundle FILE] [--bin DIR]
#                         [--retries N] [--partition P] [--mem-mb MB] [--cues LIST] [--vocab FILE]
#
# MANIFEST: one stereo log directory per line (blank lines and # comments skipped); relative paths
# are taken from the manifest's directory. Every path handed to the jobs is absolute: the jobs may run
# on other nodes, which must see the same file system (logs, work directory, map, binaries).
# --work: where parts, task logs and task status go (default: MAP's directory/fleet-work).
# --bin: the directory holding dub4-map (default: build/tools beside this script's repository).
set -euo pipefail

die() { echo "submit.sh: $*" >&2; exit 1; }
abspath() { local d; d="$(cd "$(dirname "$1")" && pwd)" || return 1; echo "$d/$(basename "$1")"; }

here="$(cd "$(dirname "$0")" && pwd)"
manifest="" map="" work="" bundle="" bin="$here/../../build/tools" retries=2 partition="" mem_mb=4000 cues="" vocab=""
while [[ $# -gt 0 ]]; do
  case "$1" in
    --map) map="$2"; shift 2 ;;
    --work) work="$2"; shift 2 ;;
    --bundle) bundle="$2"; shift 2 ;;
    --bin) bin="$2"; shift 2 ;;
    --retries) retries="$2"; shift 2 ;;
    --partition) partition="$2"; shift 2 ;;
    --mem-mb) mem_mb="$2"; shift 2 ;;
    --cues) cues="$2"; shift 2 ;;
    --vocab) vocab="$2"; shift 2 ;;
    -h|--help) sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) die "unknown option $1" ;;
    *) [[ -z "$manifest" ]] || die "one manifest only (got $manifest and $1)"; manifest="$1"; shift ;;
  esac
done
[[ -n "$manifest" ]] || die "no manifest (usage: submit.sh MANIFEST --map host.db)"
[[ -n "$map" ]] || die "no --map"
[[ -f "$manifest" ]] || die "$manifest: no such file"
[[ "$retries" =~ ^[0-9]+$ ]] || die "--retries: not a count: $retries"
[[ "$mem_mb" =~ ^[0-9]+$ ]] || die "--mem-mb: not a count: $mem_mb"
command -v sbatch >/dev/null || die "sbatch not found: is this a Slurm submit host?"
bin="$(cd "$bin" && pwd)" || die "--bin: no such directory"
[[ -x "$bin/dub4-map" ]] || die "$bin/dub4-map: not found (build it, or name its directory with --bin)"
map="$(abspath "$map")" || die "--map: its directory does not exist"
manifest="$(abspath "$manifest")"
[[ -n "$work" ]] || work="$(dirname "$map")/fleet-work"
mkdir -p "$work/parts" "$work/logs" "$work/status"
work="$(cd "$work" && pwd)"
[[ -z "$bundle" ]] || bundle="$(abspath "$bundle")" || die "--bundle: its directory does not exist"
[[ -z "$vocab" ]] || vocab="$(abspath "$vocab")" || die "--vocab: no such file"

# The manifest, resolved: logs.txt (absolute log paths) and parts.txt (their parts), line for line.
mdir="$(dirname "$manifest")"
: > "$work/logs.txt"
: > "$work/parts.txt"
n=0
while IFS= read -r line || [[ -n "$line" ]]; do
  line="${line%%#*}"
  line="$(echo "$line" | sed 's/^[[:space:]]*//; s/[[:space:]]*$//')"
  [[ -n "$line" ]] || continue
  [[ "$line" == /* ]] || line="$mdir/$line"
  [[ -d "$line" ]] || die "$manifest: $line: no such log directory"
  line="$(cd "$line" && pwd)"
  echo "$line" >> "$work/logs.txt"
  printf '%s/parts/%05d.db\n' "$work" "$n" >> "$work/parts.txt"
  n=$((n + 1))
done < "$manifest"
[[ $n -gt 0 ]] || die "$manifest: no logs"

common=(--parsable --mem="${mem_mb}M")
[[ -z "$partition" ]] || common+=(--partition="$partition")
cue_args=()
[[ -z "$cues" ]] || cue_args=(--cues "$cues")
vocab_args=()
[[ -z "$vocab" ]] || vocab_args=(--vocab "$vocab")

ingest=$(sbatch "${common[@]}" --job-name=dub4-ingest --cpus-per-task=1 --array="0-$((n - 1))" \
  --output="$work/logs/ingest-%a.out" \
  "$here/task.sh" ingest "$work" "$bin" "$retries" "${cue_args[@]}")
ingest="${ingest%%;*}"
close=$(sbatch "${common[@]}" --job-name=dub4-close --cpus-per-task=1 --dependency="afterok:$ingest" \
  --output="$work/logs/close.out" \
  "$here/task.sh" close "$work" "$bin" "$retries" --map "$map" "${vocab_args[@]}")
close="${close%%;*}"
echo "ingest $ingest"
echo "close $close"
if [[ -n "$bundle" ]]; then
  export_job=$(sbatch "${common[@]}" --job-name=dub4-export --cpus-per-task=1 --dependency="afterok:$close" \
    --output="$work/logs/export.out" \
    "$here/task.sh" export "$work" "$bin" "$retries" --map "$map" --out "$bundle")
  echo "export ${export_job%%;*}"
fi
