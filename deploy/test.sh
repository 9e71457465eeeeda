#!/usr/bin/env bash
# Builds relief and runs every test. Installs the Debian packages first if any
# is missing. Exit status is non-zero on any build or test failure.
#   RELIEF_LONG_TESTS=1   100x more randomized containment samples
#   BUILD_DIR=path        build folder (default build/)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"

"$root/deploy/install-deps.sh"

build=${BUILD_DIR:-build}
jobs=$(nproc 2>/dev/null || echo 2)
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DRELIEF_BUILD_TESTS=ON \
      -DRELIEF_WERROR=ON
cmake --build "$build" -j "$jobs"
cd "$build"
ctest --output-on-failure --verbose -j "$jobs" --timeout 900
