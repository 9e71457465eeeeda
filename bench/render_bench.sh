#!/usr/bin/env bash
# The renderer benchmark: for wave, nail and ufo, the direct method
# (reduced-affine and affine, tolerance 0.5 px) against tessellation
# (N = 256, 1024, 2048), in one run. Records wall time (compile, BVH build,
# tessellation and render: the `time_s` of --stats), peak memory,
# geometry_bytes, and depth error (mean and max, in pixel footprints) against
# the finest direct render (affine, tolerance 0.1 px).
#   bench/render_bench.sh [--quick]     (--quick: 256x256 only)
# Writes docs/results/render.md and docs/results/render.csv.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
cmake --build build --target relief exr_compare >/dev/null
sizes="512 1024"
[ "${1:-}" = "--quick" ] && sizes="256"
work=$(mktemp -d)
csv=docs/results/render.csv
echo "scene,size,method,time_s,peak_rss_bytes,geometry_bytes,depth_err_mean_px,depth_err_max_px,hit_miss_differ" > "$csv"
run() {  # scene size name args...
  local scene=$1 size=$2 name=$3
  shift 3
  sed "s/\"width\": 512, \"height\": 512/\"width\": $size, \"height\": $size/; s#\"\\.\\./shaders/lib/#\"$root/shaders/lib/#g; s#\"spikes.sl\"#\"$root/scenes/spikes.sl\"#" \
    "scenes/$scene.json" > "$work/$scene-$size.json"
  build/bin/relief render "$work/$scene-$size.json" -o "$work/$scene-$size-$name.exr" \
    --stats "$work/$scene-$size-$name.json" -q "$@"
}
field() { python3 -c "import json,sys; print(json.load(open(sys.argv[1]))[sys.argv[2]])" "$1" "$2"; }
for size in $sizes; do
  for scene in wave nail ufo; do
    fov=$(python3 -c "import json; print(json.load(open('scenes/$scene.json'))['camera']['fov_deg'])")
    footprint=$(python3 -c "import math; print(2*math.tan(math.radians($fov)/2)/$size)")
    run "$scene" "$size" ref --bounds affine --tolerance 0.1
    for m in "direct-ra:--bounds reduced-affine" "direct-affine:--bounds affine" \
             "tess-256:--geometry tessellate --tessellation 256" \
             "tess-1024:--geometry tessellate --tessellation 1024" \
             "tess-2048:--geometry tessellate --tessellation 2048"; do
      name=${m%%:*}
      args=${m#*:}
      # shellcheck disable=SC2086
      run "$scene" "$size" "$name" $args
      st="$work/$scene-$size-$name.json"
      err=$(build/bin/exr_compare "$work/$scene-$size-$name.exr" "$work/$scene-$size-ref.exr" "$footprint")
      echo "$scene,$size,$name,$(field "$st" time_s),$(field "$st" peak_rss_bytes),$(field "$st" geometry_bytes),$err" >> "$csv"
      echo "$scene $size $name: $(tail -1 "$csv")"
    done
  done
done
python3 - "$csv" "$*" > docs/results/render.md <<'PY'
import csv, sys, datetime
rows = list(csv.DictReader(open(sys.argv[1])))
print("# Renderer: direct against tessellation\n")
print(f"Produced by `bench/render_bench.sh {sys.argv[2]}` on {datetime.date.today()} (2-core shared")
print("machine, RelWithDebInfo, all threads). Time is `time_s` of `--stats`: shader compilation,")
print("the Embree build, any tessellation and the render. Depth error is |Z - Z_ref| in pixel")
print("footprints over pixels both renders hit, against direct affine at tolerance 0.1 px;")
print("`hit/miss` is the fraction of pixels whose coverage differs from it. Peak memory is the")
print("process's maximum resident set. Raw numbers: `docs/results/render.csv`.\n")
print("| scene | size | method | time s | peak RSS MiB | geometry MiB | depth err mean | max | hit/miss |")
print("|---|---|---|---|---|---|---|---|---|")
for r in rows:
    print(f"| {r['scene']} | {r['size']} | {r['method']} | {float(r['time_s']):.2f} | "
          f"{int(r['peak_rss_bytes'])/2**20:.1f} | {int(r['geometry_bytes'])/2**20:.2f} | "
          f"{float(r['depth_err_mean_px']):.3f} | {float(r['depth_err_max_px']):.2f} | "
          f"{float(r['hit_miss_differ']):.4f} |")
PY
rm -rf "$work"
echo "wrote docs/results/render.md"
