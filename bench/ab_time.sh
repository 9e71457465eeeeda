#!/usr/bin/env bash
# Two builds timed side by side: the same scenes rendered by build A and
# build B in alternation (A B A B ...), so that the machine's load drifts over
# both alike. For each scene, the fastest time_s of each (from --stats) and
# the ratio B / A. Used to show that a change meant to be neutral (a
# refactoring) is within the noise, and to measure one lever of a change that
# is not.
#   bench/ab_time.sh A_BIN B_BIN [--size N] [--reps R] [--threads T] [--out FILE]
# Defaults: 256 x 256, 5 repetitions, 1 thread; scenes wave, nail, ufo, multi,
# spikes, and wave tessellated (N = 256). --out writes the table (Markdown)
# there as well as to stdout.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
[ $# -ge 2 ] || { echo "usage: $0 A_BIN B_BIN [--size N] [--reps R] [--threads T] [--out FILE]" >&2; exit 2; }
a_bin=$1 b_bin=$2
shift 2
size=256 reps=5 threads=1 out=""
while [ $# -gt 0 ]; do
  case $1 in
    --size) size=$2; shift 2 ;;
    --reps) reps=$2; shift 2 ;;
    --threads) threads=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
done
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

scene_at() {  # scene -> the scene at $size with absolute shader paths
  python3 bench/scene_at.py "scenes/$1.json" "$size" "$work/$1.json"
  echo "$work/$1.json"
}
time_of() {  # bin scene-json flags... -> time_s
  local bin=$1 json=$2
  shift 2
  "$bin/relief" render "$json" -o "$work/out.exr" --stats "$work/stats.json" --threads "$threads" \
    -q "$@" >/dev/null
  python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["time_s"])' "$work/stats.json"
}
min() { sort -g | head -1; }

table="| case | A time_s | B time_s | B / A |
|---|---|---|---|"
run_case() {  # label scene flags...
  local label=$1 json
  json=$(scene_at "$2")
  shift 2
  : > "$work/a" ; : > "$work/b"
  for _ in $(seq "$reps"); do
    time_of "$a_bin" "$json" "$@" >> "$work/a"
    time_of "$b_bin" "$json" "$@" >> "$work/b"
  done
  local ta tb
  ta=$(min < "$work/a")
  tb=$(min < "$work/b")
  table+=$'\n'"$(python3 -c "print(f'| $label | {$ta:.3f} | {$tb:.3f} | {$tb / $ta:.3f} |')")"
}
for s in wave nail ufo multi spikes; do run_case "$s" "$s"; done
run_case "wave, tessellated N = 256" wave --geometry tessellate --tessellation 256
header="A = $a_bin, B = $b_bin; ${size} x ${size}, $threads thread(s), fastest of $reps, alternating."
printf '%s\n\n%s\n' "$header" "$table"
if [ -n "$out" ]; then printf '%s\n\n%s\n' "$header" "$table" > "$out"; fi
