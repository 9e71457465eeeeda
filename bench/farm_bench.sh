#!/usr/bin/env bash
# Farm benchmark (not a test): scenes/wave.json at SIZE x SIZE through a local
# coordinator with 1 and then 2 workers of one thread each, for each tile
# size, in one run. Reports throughput, the speed-up of 2 workers over 1, the
# coordinator's CPU time per tile (from /metrics
# relief_coordinator_cpu_seconds_total), and the bytes shipped to each worker
# for the job (spec_bytes) against the size of a tessellated mesh of the same
# scene (relief render --geometry tessellate --stats: geometry_bytes).
# Writes docs/results/farm.md (RELIEF_BENCH_OUT overrides).
#   RELIEF_BENCH_SIZE=1024  RELIEF_BENCH_TILES="32 64"  BUILD_DIR=build
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
size=${RELIEF_BENCH_SIZE:-1024}
tiles=${RELIEF_BENCH_TILES:-32 64}
build=${BUILD_DIR:-build}
out=${RELIEF_BENCH_OUT:-docs/results/farm.md}
work=out/bench/farm
py=/usr/bin/python3
[ -x "$py" ] || py=python3
for b in relief relief-coordinator relief-worker; do
  if [ ! -x "$build/bin/$b" ]; then
    "$root/deploy/install-deps.sh"
    cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
    cmake --build "$build" -j "$(nproc 2>/dev/null || echo 2)" \
      --target relief relief-coordinator relief-worker
    break
  fi
done
rm -rf "$work"
mkdir -p "$work" "$(dirname "$out")"

pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
}
trap cleanup EXIT

free_port() { "$py" -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
metric() { curl -fsS "$1/metrics" | awk -v n="$2" '$1 == n { print $2 }'; }
jget() { "$py" -c 'import json,sys; print(json.load(sys.stdin)[sys.argv[1]])' "$1"; }
now() { date +%s.%N; }

# The scene at the benchmark size, per tile size (shaders by absolute path).
mkscene() {  # tile -> path
  "$py" - "$size" "$1" "$work/wave-$1.json" <<'PY'
import json, os, sys
size, tile, path = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
src = "scenes/wave.json"
j = json.load(open(src))
j["camera"]["width"] = j["camera"]["height"] = size
j["render"]["tile"] = tile
for s in j["shaders"].values():
    s["path"] = os.path.abspath(os.path.join(os.path.dirname(src), s["path"]))
json.dump(j, open(path, "w"))
PY
  echo "$work/wave-$1.json"
}

load0=$(cut -d' ' -f1-3 /proc/loadavg)
rows=()
declare -A wall
spec_bytes=0
for tile in $tiles; do
  scene=$(mkscene "$tile")
  for nw in 1 2; do
    port=$(free_port)
    url="http://127.0.0.1:$port"
    d="$work/t$tile-w$nw"
    mkdir -p "$d"
    pids=()
    "$build/bin/relief-coordinator" --listen "127.0.0.1:$port" --data "$d/data" \
      --log-level warn >"$d/coordinator.log" 2>&1 &
    cpid=$!
    pids+=("$cpid")
    for _ in $(seq 1 200); do curl -fsS "$url/healthz" >/dev/null 2>&1 && break; sleep 0.05; done
    for i in $(seq 1 "$nw"); do
      "$build/bin/relief-worker" --coordinator "$url" --threads 1 --name "bench$i" \
        >"$d/worker$i.log" 2>&1 &
      pids+=("$!")
    done
    for _ in $(seq 1 200); do
      [ "$(metric "$url" relief_workers_alive)" = "$nw" ] && break
      sleep 0.05
    done
    cpu0=$(metric "$url" relief_coordinator_cpu_seconds_total)
    t0=$(now)
    id=$("$build/bin/relief" submit "$scene" --coordinator "$url" --wait -q | head -1)
    t1=$(now)
    cpu1=$(metric "$url" relief_coordinator_cpu_seconds_total)
    # The final image, separately: assembly and EXR compression are per job.
    "$build/bin/relief" fetch "$id" --coordinator "$url" -o "$d/wave.exr" >/dev/null
    cpu2=$(metric "$url" relief_coordinator_cpu_seconds_total)
    st=$(curl -fsS "$url/v1/jobs/$id")
    ntiles=$(echo "$st" | jget tiles_total)
    spec_bytes=$(echo "$st" | jget spec_bytes)
    w=$("$py" -c "print(f'{$t1 - $t0:.2f}')")
    wall[$tile,$nw]=$w
    tps=$("$py" -c "print(f'{$ntiles / ($t1 - $t0):.2f}')")
    mpx=$("$py" -c "print(f'{$size * $size / 1e6 / ($t1 - $t0):.3f}')")
    cpt=$("$py" -c "print(f'{($cpu1 - $cpu0) / $ntiles * 1e3:.3f}')")
    asm=$("$py" -c "print(f'{($cpu2 - $cpu1) * 1e3:.0f}')")
    echo "tile $tile, $nw worker(s): $ntiles tiles in $w s ($tps tiles/s, $mpx Mpx/s), coordinator $cpt ms CPU/tile" >&2
    rows+=("| $tile | $nw | $ntiles | $w | $tps | $mpx | $cpt | $asm |")
    cleanup
    pids=()
  done
done
if [ "${#rows[@]}" -ge 2 ] && [ -f "$work/t$(echo $tiles | awk '{print $1}')-w1/wave.exr" ]; then
  first=$(echo $tiles | awk '{print $1}')
  if [ -x "$build/bin/exr_identical" ]; then
    same=$("$build/bin/exr_identical" "$work/t$first-w1/wave.exr" "$work/t$first-w2/wave.exr" || true)
  else
    same="(exr_identical not built)"
  fi
fi

# The tessellated mesh of the same scene, for the bytes-shipped comparison.
"$build/bin/relief" render "$work/wave-$(echo $tiles | awk '{print $1}').json" \
  -o "$work/tess.exr" --geometry tessellate --crop 0,0,1,1 --stats "$work/tess.json" -q
geo=$(jget geometry_bytes <"$work/tess.json")
tess=$("$py" -c 'import json; print(json.load(open("scenes/wave.json"))["render"]["tessellation"])')

load1=$(cut -d' ' -f1-3 /proc/loadavg)
{
  echo "# Farm benchmark"
  echo
  echo "\`bench/farm_bench.sh\` on $(date -u +%Y-%m-%d), $(nproc) cores ($(uname -m)),"
  echo "a machine shared with other builds, so absolute times are noisy; compare within one run."
  echo "Scene: scenes/wave.json at ${size}x${size}, spp 1; workers run \`--threads 1\`; coordinator and"
  echo "workers on 127.0.0.1. Wall time is from \`relief submit\` to the job's \`done\` (the"
  echo "\`--wait\` poll, 0.5 s granularity), before the EXR download. Load average (1, 5, 15 min)"
  echo "at the start: $load0; at the end: $load1. With two cores, a load above 2 means the"
  echo "workers competed for CPU with other processes, which caps the 2-worker speed-up."
  echo
  echo "Coordinator CPU per tile covers the job from submission (validation and shader"
  echo "compilation included) to done: leases, heartbeats, result checks and SQLite commits, and"
  echo "the status polls of \`relief submit --wait\`. The final EXR (assembly, zip compression"
  echo "of 9 float channels) is a per-job cost, measured apart."
  echo
  echo "| tile | workers | tiles | wall s | tiles/s | Mpx/s | coordinator CPU ms/tile | EXR assembly CPU ms/job |"
  echo "|---:|---:|---:|---:|---:|---:|---:|---:|"
  for r in "${rows[@]}"; do echo "$r"; done
  echo
  echo "Speed-up of 2 workers over 1:"
  for tile in $tiles; do
    echo "- tile $tile: $("$py" -c "print(f'{${wall[$tile,1]} / ${wall[$tile,2]}:.2f}')")x"
  done
  echo
  echo "Bytes shipped to each worker for the job (\`spec_bytes\`, the scene with its shaders"
  echo "inline): **$spec_bytes B**. The tessellated mesh of the same scene"
  echo "(\`--geometry tessellate\`, ${tess}x${tess} grid, mesh plus BVH: \`geometry_bytes\`):"
  echo "**$geo B**, $("$py" -c "print(f'{$geo / max($spec_bytes, 1):.0f}')")x more."
  echo
  echo "Determinism check (tile $(echo $tiles | awk '{print $1}'), 1 vs 2 workers): ${same:-not run}"
} >"$out"
echo "farm_bench: wrote $out" >&2
