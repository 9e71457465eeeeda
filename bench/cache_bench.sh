#!/usr/bin/env bash
# The box-cache benchmark: the paper's Table 2 redone. wave, nail and ufo at
# the paper's cache sizes (20 KB, 200 KB, 2 MB, unlimited), each eviction
# policy (paper, clock) and each ray order within a tile (scanline, morton,
# hilbert), all in one run, as ratios to the unlimited cache of the same ray
# order. Every render's EXR must equal the unlimited one byte for byte.
#   bench/cache_bench.sh [--size N] [--threads T] [--reps R] [--quick]
# Defaults: wave and nail at 256 x 256, ufo (the costly shader) at 128 x 128
# (--size N: all at N), 1 render thread (the paper's single processor: the
# whole budget in one pool), 5 repetitions (the fastest is kept). Also: the
# default configuration with 2 threads (the budget split in two pools), and
# wave at 512 x 512 without a cache against unlimited (2 threads).
# Writes docs/results/cache.md and docs/results/cache.csv.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
size="" threads=1 reps=5 quick=0
while [ $# -gt 0 ]; do
  case $1 in
    --size) size=$2; shift 2 ;;
    --threads) threads=$2; shift 2 ;;
    --reps) reps=$2; shift 2 ;;
    --quick) quick=1; size=128; reps=1; shift ;;
    *) echo "usage: $0 [--size N] [--threads T] [--reps R] [--quick]" >&2; exit 2 ;;
  esac
done
cmake --build build --target relief >/dev/null
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
csv=docs/results/cache.csv
echo "set,scene,size,threads,order,policy,cache_bytes,time_s,range_evals,hits,misses,evictions,peak_bytes,identical" > "$csv"
scene_at() {  # scene size -> path of the scene at that size
  local out="$work/$1-$2.json"
  sed "s/\"width\": 512, \"height\": 512/\"width\": $2, \"height\": $2/; s#\"\\.\\./shaders/lib/#\"$root/shaders/lib/#g" \
    "scenes/$1.json" > "$out"
  echo "$out"
}
# run scene size threads order policy cache: the fastest of $reps renders.
run() {
  local set=$1 scene=$2 sz=$3 th=$4 order=$5 policy=$6 cache=$7 best="" line
  local json exr ref
  json="$work/s.json"
  exr="$work/$scene-$sz-$th-$order-$policy-$cache.exr"
  ref="$work/$scene-$sz-ref.exr"  # the first render of this scene and size
  for ((r = 0; r < reps; ++r)); do
    build/bin/relief render "$(scene_at "$scene" "$sz")" -o "$exr" --stats "$json" -q \
      --threads "$th" --ray-order "$order" --cache-policy "$policy" --cache "$cache"
    line=$(python3 - "$json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1])); c = j["cache"]
print(f'{j["time_s"]:.4f},{j["range_evals"]},{c["hits"]},{c["misses"]},{c["evictions"]},{c["peak_bytes"]}')
PY
)
    if [ -z "$best" ] || python3 -c "import sys; sys.exit(not float('${line%%,*}') < float('${best%%,*}'))"; then
      best=$line
    fi
  done
  local same=ref
  if [ -f "$ref" ]; then
    # Pixels, every channel, exactly (the EXR header carries a date).
    if idiff -fail 0 -warn 0 "$exr" "$ref" >/dev/null 2>&1; then same=yes; else same=NO; fi
  else
    cp "$exr" "$ref"
  fi
  echo "$set,$scene,$sz,$th,$order,$policy,$cache,$best,$same" >> "$csv"
  echo "$scene $sz t$th $order $policy $cache: $best $same"
}
orders="scanline morton hilbert"
sizes="20480 204800 2097152"
[ $quick = 1 ] && orders="scanline hilbert"
for scene in wave nail ufo; do
  sz=${size:-256}
  [ -z "$size" ] && [ $scene = ufo ] && sz=128
  for order in $orders; do
    run main "$scene" "$sz" "$threads" "$order" clock unlimited
    for c in $sizes; do
      for policy in paper clock; do run main "$scene" "$sz" "$threads" "$order" "$policy" "$c"; done
    done
  done
  # The default configuration with 2 threads: each pool holds half the
  # budget; and no cache at all (2 threads, to keep the run short).
  if [ "$threads" != 2 ]; then
    run two "$scene" "$sz" 2 hilbert clock unlimited
    for c in $sizes; do run two "$scene" "$sz" 2 hilbert clock "$c"; done
  fi
  reps=1 run two "$scene" "$sz" 2 hilbert clock 0
done
# The speed-up target: wave at 512 x 512, no cache against unlimited, 2 threads.
[ $quick = 1 ] || {
  run big wave 512 2 hilbert clock unlimited
  reps=1 run big wave 512 2 hilbert clock 0
}
# Hand-written notes at the end of the page (from the marker line on) are kept.
notes=$(sed -n '/^<!-- notes/,$p' docs/results/cache.md 2>/dev/null || true)
python3 - "$csv" "$*" > docs/results/cache.md <<'PY'
import csv, sys, datetime
rows = list(csv.DictReader(open(sys.argv[1])))
def key(r): return (r["set"] == "big", r["scene"], r["size"], r["threads"], r["order"])
unl = {key(r): r for r in rows if r["cache_bytes"] == "unlimited"}
def kb(c):
    if c in ("unlimited", "0"): return {"unlimited": "unlimited", "0": "none"}[c]
    return f'{int(c) / 1024:g} KB' if int(c) < 2**20 else f'{int(c) / 2**20:g} MB'
print("# Box cache: the paper's Table 2, redone\n")
print(f"Produced by `bench/cache_bench.sh {sys.argv[2]}` on {datetime.date.today()} (2-core machine shared with")
print("other builds: times are noisy, evaluations are exact). Each render is the fastest of the")
print("repetitions; `time_s` of `--stats` (compile, BVH and render). Ratios (x unl) are to the unlimited")
print("cache of the same scene, size, threads and ray order, measured in the same run. Hit rate is")
print("hits / (hits + misses) over cell boxes. `same` says whether the EXR equals the unlimited render")
print("byte for byte (`ref`: the first render of that scene and size, which the others are compared with).")
print("The budget is the whole process's: with T threads each pool gets 1/T of it.")
print("Raw numbers: `docs/results/cache.csv`.\n")
def table(sel, title):
    print(f"## {title}\n")
    print("| scene | size | threads | order | policy | cache | time s | time x unl | evals | evals x unl | hit rate | evicted nodes | peak KB | same |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in sel:
        u = unl.get(key(r))
        tr = float(r["time_s"]) / float(u["time_s"]) if u else float("nan")
        er = int(r["range_evals"]) / int(u["range_evals"]) if u else float("nan")
        h, m = int(r["hits"]), int(r["misses"])
        hr = h / (h + m) if h + m else 0
        pol = "-" if r["cache_bytes"] in ("unlimited", "0") else r["policy"]
        print(f'| {r["scene"]} | {r["size"]} | {r["threads"]} | {r["order"]} | {pol} | {kb(r["cache_bytes"])} | '
              f'{float(r["time_s"]):.2f} | {tr:.2f} | {int(r["range_evals"])} | {er:.2f} | {hr:.3f} | '
              f'{int(r["evictions"])} | {int(r["peak_bytes"]) / 1024:.1f} | {r["identical"]} |')
    print()
main = [r for r in rows if r["set"] == "main"]
size = {r["scene"]: r["size"] for r in main}
for scene in ("wave", "nail", "ufo"):
    table([r for r in main if r["scene"] == scene], f'{scene}, {size[scene]} x {size[scene]}, {main[0]["threads"]} thread(s)')
two = [r for r in rows if r["set"] == "two"]
if two: table(two, "The default (clock, hilbert) with 2 threads (each pool holds half the budget), and no cache")
big = [r for r in rows if r["set"] == "big"]
if big: table(big, "wave at 512 x 512, 2 threads: no cache against unlimited")
print("## Targets (the default configuration: clock, hilbert)\n")
def ratio(scene, threads, cache, field="time_s"):
    for r in main + two:
        if (r["scene"], r["threads"], r["order"], r["policy"], r["cache_bytes"]) == (scene, threads, "hilbert", "clock", cache):
            u = unl[key(r)]
            return float(r[field]) / float(u[field])
    return float("nan")
for th in sorted({r["threads"] for r in main} | {r["threads"] for r in two}):
    for cache, limit in (("204800", 1.10), ("20480", 1.5)):
        for scene in ("wave", "nail", "ufo"):
            t = ratio(scene, th, cache); e = ratio(scene, th, cache, "range_evals")
            ok = "met" if t <= limit else "MISSED"
            print(f"- {scene}, {kb(cache)}, {th} thread(s): time {t:.2f}x (evals {e:.2f}x) of unlimited; target {limit}x: **{ok}**")
if big:
    n = next(r for r in big if r["cache_bytes"] == "0"); u = next(r for r in big if r["cache_bytes"] == "unlimited")
    s = float(n["time_s"]) / float(u["time_s"])
    print(f"- wave 512 x 512: unlimited is {s:.1f}x faster than no cache ({float(n['time_s']):.2f} s against {float(u['time_s']):.2f} s; "
          f"{int(n['range_evals']) / int(u['range_evals']):.1f}x fewer evaluations); target 3x: **{'met' if s >= 3 else 'MISSED'}**")
PY
[ -n "$notes" ] && printf '\n%s\n' "$notes" >> docs/results/cache.md
echo "wrote docs/results/cache.md"
