#!/usr/bin/env bash
# The refactoring check: renders every scene in scenes/ and scenes/stress/
# (direct, and the five main scenes tessellated too, and wave in each range
# domain) with one build, and either keeps the images and statistics as a
# reference or compares them with one kept before. A change that claims "no
# behaviour change" must give bit-identical EXRs (exr_identical) and the same
# counters in --stats (rays, range evaluations, boxes, cache hits and misses,
# at one thread, where the per-thread caches make them deterministic;
# times and memory are left out).
#   bench/same_images.sh save DIR [--bin BIN] [--size N]
#   bench/same_images.sh compare DIR [--bin BIN] [--size N]
# BIN defaults to build/bin; N (default 128) is the width and height every
# scene is rendered at. Exit status: 0 when everything matches (or was saved),
# 1 when any image or counter differs (each difference is named).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
[ $# -ge 2 ] || { echo "usage: $0 save|compare DIR [--bin BIN] [--size N]" >&2; exit 2; }
mode=$1 dir=$2
shift 2
bin=build/bin size=128
while [ $# -gt 0 ]; do
  case $1 in
    --bin) bin=$2; shift 2 ;;
    --size) size=$2; shift 2 ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
done
case $mode in save | compare) ;; *) echo "mode must be save or compare" >&2; exit 2 ;; esac
mkdir -p "$dir"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# The counters that must not change; time_s, peak_rss_bytes and the like may.
counters() {
  python3 - "$1" <<'EOF'
import json, sys
s = json.load(open(sys.argv[1]))
keep = ("rays", "range_evals", "boxes_tested", "cache_hits", "cache_misses",
        "cache_evictions", "unresolved_cells", "geometry_bytes", "warnings")
print(json.dumps({k: s[k] for k in keep if k in s}, sort_keys=True))
EOF
}

fail=0
render() {  # name scene [flags...]
  local name=$1 scene=$2
  shift 2
  local json="$work/$name.json"
  # Same scene at the check's size; shader paths made absolute.
  python3 bench/scene_at.py "$scene" "$size" "$json"
  local exr="$work/$name.exr" stats="$work/$name.stats.json"
  if ! "$bin/relief" render "$json" -o "$exr" --stats "$stats" --threads 1 -q "$@" \
      2> "$work/$name.err"; then
    echo "FAIL $name: render failed: $(head -c 300 "$work/$name.err")"
    fail=1
    return
  fi
  counters "$stats" > "$work/$name.counters"
  if [ "$mode" = save ]; then
    cp "$exr" "$dir/$name.exr"
    cp "$work/$name.counters" "$dir/$name.counters"
    echo "saved $name"
    return
  fi
  if [ ! -f "$dir/$name.exr" ]; then
    echo "FAIL $name: no reference in $dir"
    fail=1
  elif ! "$bin/exr_identical" "$dir/$name.exr" "$exr" > "$work/$name.cmp" 2>&1; then
    echo "FAIL $name: image differs: $(cat "$work/$name.cmp")"
    fail=1
  elif ! cmp -s "$dir/$name.counters" "$work/$name.counters"; then
    echo "FAIL $name: counters differ: $(cat "$dir/$name.counters") -> $(cat "$work/$name.counters")"
    fail=1
  else
    echo "same $name"
  fi
}

for scene in scenes/*.json scenes/stress/*.json; do
  name=$(basename "$scene" .json)
  [ "$(dirname "$scene")" = scenes/stress ] && name="stress-$name"
  render "$name" "$scene"
done
for scene in wave nail ufo multi spikes; do
  render "$scene-tess" "scenes/$scene.json" --geometry tessellate --tessellation 96
done
for domain in affine interval; do
  render "wave-$domain" scenes/wave.json --bounds "$domain"
done
render wave-spp4-crop scenes/wave.json --spp 4 --crop 16,8,100,90 --cache 20000
exit $fail
