#!/usr/bin/env bash
# The error-against-time report: docs/results/error-vs-time.md, its CSV and
# plots, regenerated in one run (bench/report.py holds the study).
#   bench/report.sh [--quick] [--size N] [--mem-limit-gib G] [--summary-tess N,N..]
#                   [--section all|summary|errors|mesh] [--summary-size N] [--scenes a,b]
#     full: 256x256, median of 3, every setting (about 55 minutes on 2 cores),
#       and section 5's summary at 512x512
#     --quick: 128x128, fewer settings (< 10 min); its summary at 128x128
#     --section summary: section 5's side-by-side summary alone, written to
#       docs/results/error-vs-time-summary.md (with --quick: at 128x128);
#       with --scenes, those scenes only, to error-vs-time-summary-<scenes>.md
#     --section errors --scenes terrain [--tess N,N..] [--ref-bounds D] [--timeout S]:
#       section 1 alone for those scenes,
#       written to docs/results/error-vs-time-terrain.md and .csv
#     --section mesh [--tess N,N..] [--tols T,T..] [--ref-bounds D] [--timeout S]:
#       the displaced-mesh study (scenes/mesh.json, its own view and a close-up):
#       direct at 2, 1, 0.5, 0.25 px against tessellation at N = 1 .. 64 per
#       model triangle edge, the equal-error geometry and time ratios, to
#       docs/results/error-vs-time-mesh.md, .csv, .png and .dz-VIEW.png depth-error
#       maps (19 minutes on the loaded 2 cores;
#       --quick: 128x128, N up to 16)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
if [ ! -f build/build.ninja ]; then
  deploy/install-deps.sh
  cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
fi
cmake --build build --target relief exr_compare dce_bench terrain_gen >/dev/null
# The terrain scene's textures (scenes/textures/, not committed: 8 MiB).
[ -f scenes/textures/terrain_height.tif ] || build/bin/terrain_gen scenes/textures >/dev/null
# Plots need matplotlib (bench only; the tests do not).
# A machine without the index would wait on pip for long: it gets a minute.
python3 -c "import matplotlib" 2>/dev/null || timeout 60 python3 -m pip install -q matplotlib ||
  echo "report: matplotlib unavailable, the report will have no plots" >&2
exec python3 bench/report.py "$@"
