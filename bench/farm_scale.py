#!/usr/bin/python3
"""The driver of bench/farm_scale.sh (which builds the namespaces and the
bridge and removes them): runs the coordinator, the delay proxy
(bench/delay_proxy.py: this machine's kernel has no sch_netem) and the
workers, measures, and writes the Markdown report. Not a test. Standard
library only."""

import argparse
import json
import os
import subprocess
import sys
import time
import urllib.error
import urllib.request

CLIENT = "scale-client-token"
WORKER = "scale-worker-token"
COORD_IP = "10.77.0.1"
CLK_TCK = os.sysconf("SC_CLK_TCK")


def http(method, url, body=None, token=CLIENT, timeout=60):
    req = urllib.request.Request(url, data=body, method=method)
    if body is not None:
        req.add_header("Content-Type", "application/json")
    req.add_header("Authorization", "Bearer " + token)
    try:
        with urllib.request.urlopen(req, timeout=timeout) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.read()


def cpu_s(pid):
    """User + system CPU seconds of a live process (and its reaped children)."""
    with open("/proc/%d/stat" % pid) as f:
        fields = f.read().rsplit(")", 1)[1].split()
    # fields[11..14] = utime stime cutime cstime (stat fields 14-17)
    return sum(int(x) for x in fields[11:15]) / CLK_TCK


def veth_bytes(prefix, n):
    total = 0
    for i in range(1, n + 1):
        for d in ("rx_bytes", "tx_bytes"):
            with open("/sys/class/net/v%s%d/statistics/%s" % (prefix, i, d)) as f:
                total += int(f.read())
    return total


class Farm:
    def __init__(self, a, name, extra=()):
        self.a = a
        self.dir = os.path.join(a.work, name)
        os.makedirs(self.dir)
        self.port = 7900 + len(os.listdir(a.work))
        self.url = "http://%s:%d" % (COORD_IP, self.port)
        self.log = open(os.path.join(self.dir, "coordinator.log"), "w")
        env = dict(os.environ, RELIEF_CLIENT_TOKEN=CLIENT, RELIEF_WORKER_TOKEN=WORKER)
        self.coord = subprocess.Popen(
            [os.path.join(a.bin, "relief-coordinator"), "--listen", "%s:%d" % (COORD_IP, self.port),
             "--data", os.path.join(self.dir, "data"), "--log-level", "warn",
             "--http-threads", "32"] + list(extra),
            stdout=self.log, stderr=subprocess.STDOUT, env=env)
        t0 = time.monotonic()
        while True:
            try:
                if http("GET", self.url + "/healthz", timeout=2)[0] == 200:
                    break
            except OSError:
                pass
            if time.monotonic() - t0 > 30 or self.coord.poll() is not None:
                raise RuntimeError("the coordinator did not start")
            time.sleep(0.05)
        self.workers = []
        self.proxy = None

    def start_proxy(self, n, rtt_ms, loss):
        """bench/delay_proxy.py: port base+i is worker i's way to the coordinator."""
        self.proxy_base = self.port + 1000
        ports = ",".join(str(self.proxy_base + i) for i in range(1, n + 1))
        self.proxy = subprocess.Popen(
            ["/usr/bin/python3", os.path.join(self.a.source, "bench", "delay_proxy.py"),
             "--listen", COORD_IP, "--ports", ports, "--to", "%s:%d" % (COORD_IP, self.port),
             "--rtt-ms", str(rtt_ms), "--loss", str(loss)],
            stdout=open(os.path.join(self.dir, "proxy.log"), "w"), stderr=subprocess.STDOUT)
        time.sleep(0.5)

    def proxy_cpu(self):
        return cpu_s(self.proxy.pid) if self.proxy else 0.0

    def worker_url(self, i):
        if self.proxy:
            return "http://%s:%d" % (COORD_IP, self.proxy_base + i)
        return self.url

    def start_workers(self, n):
        env = dict(os.environ, RELIEF_WORKER_TOKEN=WORKER)
        for i in range(1, n + 1):
            ns = "%sw%d" % (self.a.prefix, i)
            core = (i - 1) % self.a.cores
            log = open(os.path.join(self.dir, "worker%d.log" % i), "w")
            p = subprocess.Popen(
                ["ip", "netns", "exec", ns, "taskset", "-c", str(core),
                 os.path.join(self.a.bin, "relief-worker"), "--coordinator", self.worker_url(i),
                 "--threads", "1", "--name", "w%d" % i],
                stdout=log, stderr=subprocess.STDOUT, env=env)
            self.workers.append(p)
        t0 = time.monotonic()
        while self.alive() < n:
            if time.monotonic() - t0 > 120:
                raise RuntimeError("workers did not register")
            time.sleep(0.1)

    def alive(self):
        st, body = http("GET", self.url + "/v1/workers")
        return sum(1 for w in json.loads(body)["workers"] if w["state"] == "alive")

    def coord_cpu(self):
        return cpu_s(self.coord.pid)

    def workers_cpu(self):
        return sum(cpu_s(p.pid) for p in self.workers if p.poll() is None)

    def stop_workers(self):
        for p in self.workers:
            if p.poll() is None:
                p.terminate()
        for p in self.workers:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        self.workers = []

    def close(self):
        self.stop_workers()
        for p in (self.coord, self.proxy):
            if p and p.poll() is None:
                p.terminate()
                p.wait()


def scene(a, size, tile, frames=None):
    src = os.path.join(a.source, "scenes", "wave.json")
    j = json.load(open(src))
    j["camera"]["width"] = j["camera"]["height"] = size
    j["render"]["tile"] = tile
    for name, s in j["shaders"].items():
        s["source"] = open(os.path.normpath(os.path.join(os.path.dirname(src), s.pop("path")))).read()
    if frames:
        j["frames"] = {"start": 1, "end": frames, "step": 1}
    return json.dumps(j).encode()


def run_one(a, n, delay):
    f = Farm(a, "w%d-d%d" % (n, delay))
    try:
        f.start_proxy(n, delay, a.loss)
        f.start_workers(n)
        time.sleep(1)  # registration traffic settles
        c0, w0, b0 = f.coord_cpu(), f.workers_cpu(), veth_bytes(a.prefix, a.max_workers)
        p0 = f.proxy_cpu()
        t0 = time.monotonic()
        st, body = http("POST", f.url + "/v1/jobs", scene(a, a.size, a.tile))
        assert st == 201, body
        jid = json.loads(body)["id"]
        first = None
        while True:
            st, body = http("GET", f.url + "/v1/jobs/" + jid)
            j = json.loads(body)
            if first is None and j["tiles_done"] > 0:
                first = time.monotonic() - t0
            if j["state"] in ("done", "failed", "cancelled"):
                break
            time.sleep(0.02 if first is None else 0.2)
        wall = time.monotonic() - t0
        c1, w1, b1 = f.coord_cpu(), f.workers_cpu(), veth_bytes(a.prefix, a.max_workers)
        p1 = f.proxy_cpu()
        assert j["state"] == "done", j
        tiles = j["tiles_total"]
        return {"workers": n, "delay_ms": delay, "tiles": tiles, "wall_s": wall,
                "tiles_per_s": tiles / wall, "tiles_per_worker_cpu_s": tiles / max(1e-9, w1 - w0),
                "worker_cpu_s": w1 - w0, "coord_cpu_ms_per_tile": 1000 * (c1 - c0) / tiles,
                "bytes_per_tile": (b1 - b0) / tiles, "first_tile_s": first,
                "proxy_cpu_ms_per_tile": 1000 * (p1 - p0) / tiles}
    finally:
        f.close()


def timed(fn):
    t0 = time.monotonic()
    r = fn()
    return r, time.monotonic() - t0


def run_queued(a):
    """The coordinator with a.queued tiles queued: one job of 100 frames."""
    frames = 100
    per_frame = max(1, a.queued // frames)
    tile = 8
    side = 8
    while (side // tile) ** 2 < per_frame:
        side += tile
    f = Farm(a, "queued", ["--max-tiles-per-job", str(frames * (side // tile) ** 2 + 1)])
    try:
        body = scene(a, side, tile, frames)
        c0 = f.coord_cpu()
        (st, rb), submit_s = timed(lambda: http("POST", f.url + "/v1/jobs", body, timeout=600))
        assert st == 201, rb
        jid = json.loads(rb)["id"]
        tiles = json.loads(rb)["tiles_total"]
        submit_cpu = f.coord_cpu() - c0
        _, status_s = timed(lambda: http("GET", f.url + "/v1/jobs/" + jid))
        _, list_s = timed(lambda: http("GET", f.url + "/v1/jobs"))
        _, tiles_s = timed(lambda: http("GET", f.url + "/v1/jobs/" + jid + "/tiles", timeout=600))
        f.start_workers(4)
        c1 = f.coord_cpu()
        st, b = http("GET", f.url + "/v1/jobs/" + jid)
        d0 = json.loads(b)["tiles_done"]
        t0 = time.monotonic()
        time.sleep(30)
        st, b = http("GET", f.url + "/v1/jobs/" + jid)
        d1 = json.loads(b)["tiles_done"]
        rate = (d1 - d0) / (time.monotonic() - t0)
        cpu = f.coord_cpu() - c1
        _, cancel_s = timed(lambda: http("DELETE", f.url + "/v1/jobs/" + jid, timeout=600))
        return {"tiles": tiles, "side": side, "tile": tile, "frames": frames, "submit_s": submit_s,
                "submit_cpu_s": submit_cpu, "status_s": status_s, "list_s": list_s,
                "tiles_route_s": tiles_s, "rate": rate,
                "coord_cpu_ms_per_tile": 1000 * cpu / max(1, d1 - d0), "cancel_s": cancel_s,
                "done_in_30s": d1 - d0}
    finally:
        f.close()


def main():
    ap = argparse.ArgumentParser()
    for k in ("bin", "source", "work", "out", "prefix", "workers", "delays", "command",
              "load_before"):
        ap.add_argument("--" + k.replace("_", "-"), required=True)
    ap.add_argument("--loss", type=float, required=True)
    ap.add_argument("--size", type=int, required=True)
    ap.add_argument("--tile", type=int, required=True)
    ap.add_argument("--queued", type=int, required=True)
    ap.add_argument("--cores", type=int, required=True)
    a = ap.parse_args()
    a.workers = [int(x) for x in a.workers.split()]
    a.delays = [int(x) for x in a.delays.split()]
    a.max_workers = max(a.workers + ([4] if a.queued > 0 else []))
    rows = []
    for delay in a.delays:
        for n in a.workers:
            r = run_one(a, n, delay)
            rows.append(r)
            print("workers %2d rtt +%3d ms: %.1f tiles/s, %.2f tiles per worker CPU-s, "
                  "coordinator %.2f ms CPU/tile, %.0f B/tile, first tile %.2f s, proxy %.2f ms "
                  "CPU/tile" %
                  (n, delay, r["tiles_per_s"], r["tiles_per_worker_cpu_s"],
                   r["coord_cpu_ms_per_tile"], r["bytes_per_tile"], r["first_tile_s"],
                   r["proxy_cpu_ms_per_tile"]), flush=True)
    q = run_queued(a) if a.queued > 0 else None
    load_after = open("/proc/loadavg").read().split()[:3]
    with open(a.out, "w") as o:
        o.write("Command: `%s` (%s, %d cores; load average before %s, after %s)\n\n" %
                (a.command.strip(), time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), a.cores,
                 a.load_before, " ".join(load_after)))
        o.write("One job of scenes/wave.json at %d x %d, %d px tiles (%d tiles); each worker "
                "`--threads 1` in its own network namespace (veth to a bridge), pinned "
                "round-robin to the cores; every worker connection through "
                "bench/delay_proxy.py: each round trip %s ms longer, and %g%% of 1448-byte "
                "segments lost, each loss costing 200 ms + the added round trip.\n\n" %
                (a.size, a.size, a.tile, rows[0]["tiles"], "/".join(str(d) for d in a.delays),
                 a.loss))
        o.write("| added RTT | workers | wall s | tiles/s | tiles per worker CPU-s | worker CPU s "
                "| coordinator CPU ms/tile | proxy CPU ms/tile | bytes/tile | first tile s |\n")
        o.write("|---|---|---|---|---|---|---|---|---|---|\n")
        for r in rows:
            o.write("| %d ms | %d | %.1f | %.1f | %.1f | %.1f | %.2f | %.2f | %.0f | %.2f |\n" %
                    (r["delay_ms"], r["workers"], r["wall_s"], r["tiles_per_s"],
                     r["tiles_per_worker_cpu_s"], r["worker_cpu_s"], r["coord_cpu_ms_per_tile"],
                     r["proxy_cpu_ms_per_tile"], r["bytes_per_tile"], r["first_tile_s"]))
        if q:
            o.write("\n%d tiles queued (one job: %d frames of %d x %d in %d px tiles), no delay:\n\n"
                    % (q["tiles"], q["frames"], q["side"], q["side"], q["tile"]))
            o.write("| submission s | its coordinator CPU s | status s | job list s | tile list s "
                    "| tiles/s, 4 workers | coordinator CPU ms/tile | cancel s |\n")
            o.write("|---|---|---|---|---|---|---|---|\n")
            o.write("| %.2f | %.2f | %.3f | %.3f | %.2f | %.1f | %.2f | %.2f |\n" %
                    (q["submit_s"], q["submit_cpu_s"], q["status_s"], q["list_s"],
                     q["tiles_route_s"], q["rate"], q["coord_cpu_ms_per_tile"], q["cancel_s"]))
    print("wrote " + a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
