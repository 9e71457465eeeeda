#!/usr/bin/env bash
# A local render farm: relief-coordinator on 127.0.0.1 and two relief-workers
# (--threads 1 each), pids and logs under out/cluster/.
#   deploy/local-cluster.sh start    starts it (or finds it running); prints the URL last
#   deploy/local-cluster.sh stop     drains the workers (SIGTERM), stops the coordinator
#   deploy/local-cluster.sh status   prints what runs; exit 0 when all three do
# Environment: RELIEF_PORT (default 7878), RELIEF_WORKERS (default 2),
# BUILD_DIR (default build/). Builds the binaries if they are missing.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
port=${RELIEF_PORT:-7878}
nworkers=${RELIEF_WORKERS:-2}
build=${BUILD_DIR:-build}
dir=out/cluster
url="http://127.0.0.1:$port"
bins=(relief relief-coordinator relief-worker)

alive() { [ -f "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; }

healthy() { curl -fsS --max-time 2 "$url/healthz" >/dev/null 2>&1; }

workers_alive() {
  curl -fsS --max-time 2 "$url/metrics" 2>/dev/null |
    awk '$1 == "relief_workers_alive" { print int($2) }'
}

ensure_built() {
  local missing=0
  for b in "${bins[@]}"; do [ -x "$build/bin/$b" ] || missing=1; done
  if [ "$missing" = 1 ]; then
    "$root/deploy/install-deps.sh"
    cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
    cmake --build "$build" -j "$(nproc 2>/dev/null || echo 2)" --target "${bins[@]}"
  fi
}

status() {
  local ok=0
  if alive "$dir/coordinator.pid"; then
    echo "coordinator: running (pid $(cat "$dir/coordinator.pid")) at $url"
  else
    echo "coordinator: stopped"
    ok=1
  fi
  for i in $(seq 1 "$nworkers"); do
    if alive "$dir/worker$i.pid"; then
      echo "worker$i: running (pid $(cat "$dir/worker$i.pid"))"
    else
      echo "worker$i: stopped"
      ok=1
    fi
  done
  if healthy; then echo "workers registered: $(workers_alive)"; fi
  return $ok
}

start() {
  ensure_built
  mkdir -p "$dir/data"
  if ! alive "$dir/coordinator.pid"; then
    if healthy; then
      echo "local-cluster: something else already answers on $url (set RELIEF_PORT)" >&2
      exit 1
    fi
    nohup "$build/bin/relief-coordinator" --listen "127.0.0.1:$port" --data "$dir/data" \
      >>"$dir/coordinator.log" 2>&1 &
    echo $! >"$dir/coordinator.pid"
  fi
  for _ in $(seq 1 300); do
    healthy && break
    alive "$dir/coordinator.pid" || { tail -20 "$dir/coordinator.log" >&2; exit 1; }
    sleep 0.1
  done
  healthy || { echo "local-cluster: the coordinator does not answer $url/healthz" >&2; exit 1; }
  for i in $(seq 1 "$nworkers"); do
    if ! alive "$dir/worker$i.pid"; then
      nohup "$build/bin/relief-worker" --coordinator "$url" --threads 1 --name "local-worker$i" \
        >>"$dir/worker$i.log" 2>&1 &
      echo $! >"$dir/worker$i.pid"
    fi
  done
  for _ in $(seq 1 300); do
    [ "$(workers_alive || echo 0)" -ge "$nworkers" ] 2>/dev/null && break
    sleep 0.1
  done
  if [ "$(workers_alive || echo 0)" -lt "$nworkers" ] 2>/dev/null; then
    echo "local-cluster: only $(workers_alive) of $nworkers workers registered" >&2
    exit 1
  fi
  echo "local-cluster: coordinator and $nworkers workers up; logs in $root/$dir" >&2
  echo "$url"
}

stop_pid() {  # pidfile, seconds to wait after SIGTERM
  local f=$1 wait=$2
  if alive "$f"; then
    local pid
    pid=$(cat "$f")
    kill -TERM "$pid" 2>/dev/null || true
    for _ in $(seq 1 $((wait * 10))); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -0 "$pid" 2>/dev/null && kill -KILL "$pid" 2>/dev/null || true
  fi
  rm -f "$f"
}

stop() {
  # Workers first (SIGTERM drains: finish the tile, deregister), then the coordinator.
  for f in "$dir"/worker*.pid; do [ -e "$f" ] && stop_pid "$f" 30; done
  stop_pid "$dir/coordinator.pid" 10
  echo "local-cluster: stopped"
}

case "${1:-}" in
  start) start ;;
  stop) stop ;;
  status) status ;;
  *) echo "usage: $0 start|stop|status" >&2; exit 2 ;;
esac
