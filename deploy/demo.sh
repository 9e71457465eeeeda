#!/usr/bin/env bash
# The main job: a local two-worker cluster renders scenes/wave.json into out/.
# The renderer and the farm are not built yet (issues 4 and 6). Until they land
# this script builds what exists and says so, with a non-zero status.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
"$root/deploy/install-deps.sh"
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build build -j "$(nproc 2>/dev/null || echo 2)"
if [ ! -x build/bin/relief ] || [ ! -x build/bin/relief-coordinator ]; then
  echo "demo: not ready yet: the renderer (relief render) and the farm" >&2
  echo "demo: (relief-coordinator, relief-worker) have not landed; only the range" >&2
  echo "demo: arithmetic core is built. Run deploy/test.sh to exercise it." >&2
  exit 2
fi
