#!/usr/bin/env bash
# The farm past two workers, measured on one machine (issue 17): a
# coordinator in the root network namespace and 1, 2, 4, 8 and 16 workers,
# each in its own namespace (a veth pair to a bridge), every round trip
# 0, 20 or 100 ms longer and 1% of segments lost, and the workers pinned
# round-robin to the machine's cores (taskset) so that they share them
# evenly. Delay and loss come from bench/delay_proxy.py, a TCP proxy in the
# root namespace with one port per worker, because this machine's kernel (a
# Firecracker guest) has no sch_netem: `tc qdisc ... netem` answers
# "Specified qdisc kind is unknown". Not a test: it needs root, and its
# numbers depend on the machine. Writes a Markdown report (the tables
# docs/results/farm.md holds).
#
#   sudo bench/farm_scale.sh [--bin build/bin] [--out out/farm_scale.md]
#        [--workers "1 2 4 8 16"] [--delays "0 20 100"] [--loss 1]
#        [--size 512] [--tile 32] [--queued 100000]
#
# Per worker count and delay: one job of scenes/wave.json at SIZE x SIZE in
# TILE tiles through fresh workers; reported are tiles per second, tiles per
# worker CPU-second (renders per CPU-second: it says something even with 16
# workers on 2 cores), coordinator CPU per tile, bytes on the wire per tile
# (all veth traffic, both ways), and the time from submission to the first
# accepted tile. Then the coordinator with QUEUED tiles queued (one job of
# 100 frames): how long the submission, a status and a lease take, and the
# coordinator's CPU per tile while 4 workers render from it.
#
# Every namespace, veth and the bridge are removed on exit, however it ends
# (trap).
set -euo pipefail

ARGS_GIVEN="$*"
BIN=build/bin
OUT=out/farm_scale.md
WORKERS="1 2 4 8 16"
DELAYS="0 20 100"
LOSS=1
SIZE=512
TILE=32
QUEUED=100000
while [ $# -gt 0 ]; do
  case "$1" in
    --bin) BIN=$2; shift 2 ;;
    --out) OUT=$2; shift 2 ;;
    --workers) WORKERS=$2; shift 2 ;;
    --delays) DELAYS=$2; shift 2 ;;
    --loss) LOSS=$2; shift 2 ;;
    --size) SIZE=$2; shift 2 ;;
    --tile) TILE=$2; shift 2 ;;
    --queued) QUEUED=$2; shift 2 ;;
    *) echo "farm_scale.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
if [ "$(id -u)" -ne 0 ]; then echo "farm_scale.sh: needs root (ip netns)" >&2; exit 2; fi
for t in ip taskset; do
  command -v $t >/dev/null || { echo "farm_scale.sh: needs $t (iproute2, util-linux)" >&2; exit 2; }
done
BIN=$(cd "$BIN" && pwd)
SRC=$(cd "$(dirname "$0")/.." && pwd)
MAXW=0
for n in $WORKERS; do [ "$n" -gt "$MAXW" ] && MAXW=$n; done
if [ "$QUEUED" -gt 0 ] && [ "$MAXW" -lt 4 ]; then MAXW=4; fi  # the queued run's 4 workers

PFX=rfs$$   # names unique to this run: br-$PFX, ${PFX}w1 ...
BR=br$PFX
NETNS=()
cleanup() {
  set +e
  if [ -n "${DRIVER_PID:-}" ]; then kill "$DRIVER_PID" 2>/dev/null; wait "$DRIVER_PID" 2>/dev/null; fi
  for ns in "${NETNS[@]}"; do
    # Processes still in the namespace (workers of an aborted run): ended by PID.
    for p in $(ip netns pids "$ns" 2>/dev/null); do kill -9 "$p" 2>/dev/null; done
    ip netns del "$ns" 2>/dev/null
  done
  ip link del "$BR" 2>/dev/null
  rm -rf "${WORK:-/nonexistent-farm-scale}"
}
trap cleanup EXIT INT TERM

WORK=$(mktemp -d /tmp/farm-scale-XXXXXX)
ip link add "$BR" type bridge
ip addr add 10.77.0.1/16 dev "$BR"
ip link set "$BR" up
for i in $(seq 1 "$MAXW"); do
  ns=${PFX}w$i
  ip netns add "$ns"
  NETNS+=("$ns")
  ip link add "v${PFX}$i" type veth peer name eth0 netns "$ns"
  ip link set "v${PFX}$i" master "$BR" up
  ip -n "$ns" addr add "10.77.1.$i/16" dev eth0
  ip -n "$ns" link set eth0 up
  ip -n "$ns" link set lo up
done

mkdir -p "$(dirname "$OUT")"
CORES=$(nproc)
LOAD_BEFORE=$(cut -d' ' -f1-3 /proc/loadavg)
/usr/bin/python3 "$SRC/bench/farm_scale.py" --bin "$BIN" --source "$SRC" --work "$WORK" \
  --out "$OUT" --prefix "$PFX" --workers "$WORKERS" --delays "$DELAYS" --loss "$LOSS" \
  --size "$SIZE" --tile "$TILE" --queued "$QUEUED" --cores "$CORES" \
  --load-before "$LOAD_BEFORE" --command "bench/farm_scale.sh $ARGS_GIVEN" &
DRIVER_PID=$!
wait "$DRIVER_PID"
rc=$?
DRIVER_PID=
exit $rc
