#!/usr/bin/env bash
# The main job. Until the farm lands (issue 6), it renders scenes/wave.json
# locally with `relief render` into out/wave.exr and out/wave.png; then it
# will start the local two-worker cluster and submit the scene to it.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
"$root/deploy/install-deps.sh"
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build build -j "$(nproc 2>/dev/null || echo 2)" --target relief
mkdir -p out
build/bin/relief render scenes/wave.json -o out/wave.exr --png out/wave.png --stats out/wave-stats.json
echo "demo: wrote $root/out/wave.exr and $root/out/wave.png (local render; the farm is not built yet)"
