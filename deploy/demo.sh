#!/usr/bin/env bash
# The main job: installs the dependencies, builds what is missing, starts the
# local two-worker farm (deploy/local-cluster.sh), renders scenes/wave.json
# through it with `relief submit --wait` into out/wave.exr and out/wave.png,
# and stops the farm again on exit (unless it was already running).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
"$root/deploy/install-deps.sh"
build=${BUILD_DIR:-build}
need=0
for b in relief relief-coordinator relief-worker; do [ -x "$build/bin/$b" ] || need=1; done
if [ "$need" = 1 ]; then
  cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
  cmake --build "$build" -j "$(nproc 2>/dev/null || echo 2)" \
    --target relief relief-coordinator relief-worker
fi
mkdir -p out
was_running=0
if "$root/deploy/local-cluster.sh" status >/dev/null 2>&1; then was_running=1; fi
cleanup() { if [ "$was_running" = 0 ]; then "$root/deploy/local-cluster.sh" stop >/dev/null; fi; }
trap cleanup EXIT
url=$("$root/deploy/local-cluster.sh" start | tail -1)
"$build/bin/relief" submit scenes/wave.json --coordinator "$url" --name demo-wave --wait \
  -o out/wave.exr --png out/wave.png
echo "demo: wrote $root/out/wave.exr and $root/out/wave.png (rendered by the local farm at $url)"
