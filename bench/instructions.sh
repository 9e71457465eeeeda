#!/usr/bin/env bash
# Instructions a render executes inside Renderer::render (callgrind: start-up,
# scene loading and the EXR write left out), with the traversal's counters:
# deterministic, so builds compare on a noisy machine.
#   bench/instructions.sh [--bin DIR] [--size N] SCENE...   (default: wave ufo, 128)
# Prints one line a scene: instructions, rays, range evaluations, boxes tested
# and their counts per ray. Needs valgrind.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=$root/build/bin size=128 scenes=()
while [ $# -gt 0 ]; do
  case $1 in
    --bin) bin=$2; shift 2 ;;
    --size) size=$2; shift 2 ;;
    *) scenes+=("$1"); shift ;;
  esac
done
[ ${#scenes[@]} -gt 0 ] || scenes=(wave ufo)
command -v valgrind >/dev/null || { echo "instructions: needs valgrind (apt-get install valgrind)" >&2; exit 2; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
printf '%-8s %14s %8s %10s %10s %8s %8s\n' scene instructions rays evals boxes evals/ray boxes/ray
for s in "${scenes[@]}"; do
  python3 "$root/bench/scene_at.py" "$root/scenes/$s.json" "$size" "$work/$s.json"
  valgrind --tool=callgrind --callgrind-out-file="$work/cg" \
    --toggle-collect='relief::render::Renderer::render*' \
    "$bin/relief" render "$work/$s.json" -o "$work/$s.exr" --threads 1 -q >/dev/null 2>&1
  ir=$(callgrind_annotate "$work/cg" 2>/dev/null | awk '/PROGRAM TOTALS/ {gsub(",", "", $1); print $1}')
  "$bin/relief" render "$work/$s.json" -o "$work/$s.exr" --threads 1 -q --stats "$work/st.json"
  python3 - "$s" "$ir" "$work/st.json" <<'PY'
import json, sys
s, ir, path = sys.argv[1], int(sys.argv[2]), sys.argv[3]
d = json.load(open(path))
r = max(d["rays"], 1)
print(f"{s:<8} {ir:>14,} {d['rays']:>8} {d['range_evals']:>10} {d['boxes_tested']:>10} "
      f"{d['range_evals'] / r:>8.2f} {d['boxes_tested'] / r:>8.1f}")
PY
done
