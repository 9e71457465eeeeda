#!/usr/bin/env bash
# Installs every Debian package relief needs to build, test and run.
# Idempotent: packages already present are skipped, and apt-get runs only when
# something is missing. The packages are listed below, grouped by what needs them.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build pkg-config git ca-certificates
  clang clang-format libclang-rt-14-dev
  libembree-dev
  libopenimageio-dev openimageio-tools
  libopenexr-dev libimath-dev
  libcurl4-openssl-dev libssl-dev
  libcpp-httplib-dev
  libprotobuf-dev protobuf-compiler
  libsqlite3-dev sqlite3
  libtbb-dev
  libcli11-dev nlohmann-json3-dev libspdlog-dev libfmt-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libmpfr-dev libgmp-dev
  curl python3
  python3-yaml
  chromium fonts-dejavu-core
  libassimp-dev assimp-testmodels
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "install-deps: done"
