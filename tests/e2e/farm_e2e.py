#!/usr/bin/python3
"""Farm end-to-end tests: real relief-coordinator and relief-worker processes
on 127.0.0.1 (free ports), the relief CLI, and bitwise image comparison
against a local `relief render` of the same scene (exr_identical).

    farm_e2e.py --bin build/bin --source . --work DIR --case NAME

Cases: basic, one_vs_two_workers, kill_worker, kill_coordinator,
corrupt_tile, bad_requests, cancel, drain. Standard library only (Debian's
/usr/bin/python3). Exit 0 on pass, 1 on failure (with the daemons' logs).
No timing thresholds: waits are bounded only so that a hang fails instead
of blocking ctest."""

import argparse
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request

ARGS = None
WAIT_S = 120  # the longest any wait may take before the test fails


class Fail(Exception):
    pass


def check(cond, msg):
    if not cond:
        raise Fail(msg)


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def http(method, url, body=None, token=None, ctype="application/json", timeout=30):
    """(status, headers, body bytes); status 0 when nothing answered."""
    req = urllib.request.Request(url, data=body, method=method)
    if body is not None:
        req.add_header("Content-Type", ctype)
    if token:
        req.add_header("Authorization", "Bearer " + token)
    try:
        with urllib.request.urlopen(req, timeout=timeout) as r:
            return r.status, dict(r.headers), r.read()
    except urllib.error.HTTPError as e:
        return e.code, dict(e.headers), e.read()
    except (urllib.error.URLError, ConnectionError, socket.timeout, OSError):
        return 0, {}, b""


def wait_for(what, pred, timeout=WAIT_S, step=0.02):
    t0 = time.monotonic()
    while True:
        v = pred()
        if v:
            return v
        if time.monotonic() - t0 > timeout:
            raise Fail("timed out waiting for " + what)
        time.sleep(step)


class Cluster:
    """A coordinator and its workers, each a real process with a log file."""

    def __init__(self, name, client_token=None, worker_token=None, coord_args=()):
        self.dir = os.path.join(ARGS.work, name)
        shutil.rmtree(self.dir, ignore_errors=True)
        os.makedirs(self.dir)
        self.data = os.path.join(self.dir, "data")
        self.client_token, self.worker_token = client_token, worker_token
        self.coord_args = list(coord_args)
        self.coord = None
        self.workers = []
        self.logs = []
        self.port = None
        self.starts = 0

    @property
    def url(self):
        return "http://127.0.0.1:%d" % self.port

    def env(self, extra=None):
        e = dict(os.environ)
        for k in ("RELIEF_CLIENT_TOKEN", "RELIEF_WORKER_TOKEN", "RELIEF_WORKER_CORRUPT_TILES",
                  "RELIEF_COORDINATOR"):
            e.pop(k, None)
        if self.client_token:
            e["RELIEF_CLIENT_TOKEN"] = self.client_token
        if self.worker_token:
            e["RELIEF_WORKER_TOKEN"] = self.worker_token
        e.update(extra or {})
        return e

    def start_coordinator(self, same_port=False):
        for attempt in range(10):
            if not same_port or self.port is None:
                self.port = free_port()
            self.starts += 1
            log = os.path.join(self.dir, "coordinator.%d.log" % self.starts)
            self.logs.append(log)
            cmd = [os.path.join(ARGS.bin, "relief-coordinator"), "--listen",
                   "127.0.0.1:%d" % self.port, "--data", self.data,
                   "--lease-timeout-ms", "2000", "--heartbeat-interval-ms", "200"]
            cmd += self.coord_args
            self.coord = subprocess.Popen(cmd, stdout=open(log, "w"), stderr=subprocess.STDOUT,
                                          env=self.env())
            t0 = time.monotonic()
            while time.monotonic() - t0 < 30:
                if self.coord.poll() is not None:
                    break
                if http("GET", self.url + "/healthz", timeout=2)[0] == 200:
                    return
                time.sleep(0.02)
            if self.coord.poll() is None:
                raise Fail("the coordinator did not answer /healthz")
            if same_port and attempt >= 5:
                raise Fail("the coordinator could not restart on port %d" % self.port)
            time.sleep(0.2)  # the port was taken (a parallel test?): another one
        raise Fail("the coordinator would not start")

    def start_worker(self, threads=1, env=None, name=None):
        i = len(self.workers)
        log = os.path.join(self.dir, "worker%d.log" % i)
        self.logs.append(log)
        cmd = [os.path.join(ARGS.bin, "relief-worker"), "--coordinator", self.url, "--threads",
               str(threads), "--name", name or "w%d" % i]
        p = subprocess.Popen(cmd, stdout=open(log, "w"), stderr=subprocess.STDOUT,
                             env=self.env(env))
        self.workers.append(p)
        return p

    def start_workers_with_tmp(self, n):
        """n workers, each with a TMPDIR of its own (its blob cache lives
        there); waits for them and returns the folders."""
        tmps = [os.path.join(self.dir, "tmp%d" % i) for i in range(n)]
        for t in tmps:
            os.makedirs(t)
            self.start_worker(env={"TMPDIR": t})
        self.wait_workers(n)
        return tmps

    def metric(self, name):
        st, _, body = http("GET", self.url + "/metrics")
        if st != 200:
            return None
        for line in body.decode().splitlines():
            if line.startswith(name + " "):
                return float(line.split()[1])
        return None

    def wait_workers(self, n):
        wait_for("%d workers registered" % n,
                 lambda: (self.metric("relief_workers_alive") or 0) >= n)

    def api(self, method, path, body=None, token="default", ctype="application/json"):
        if token == "default":
            token = self.client_token
        return http(method, self.url + path, body, token, ctype)

    def job(self, jid, tiles=False):
        st, _, body = self.api("GET", "/v1/jobs/%s%s" % (jid, "?tiles=1" if tiles else ""))
        check(st == 200, "GET job %s: HTTP %d %s" % (jid, st, body[:200]))
        return json.loads(body)

    def wait_state(self, jid, states=("done", "failed", "cancelled")):
        return wait_for("job %s to finish" % jid,
                        lambda: (lambda j: j if j["state"] in states else None)(self.job(jid)),
                        step=0.05)

    def relief(self, *args, check_rc=True):
        cmd = [os.path.join(ARGS.bin, "relief")] + list(args)
        r = subprocess.run(cmd, capture_output=True, text=True, env=self.env(), timeout=WAIT_S)
        if check_rc:
            check(r.returncode == 0, "%s: exit %d\n%s%s" % (" ".join(args), r.returncode,
                                                           r.stdout, r.stderr))
        return r

    def submit(self, scene):
        r = self.relief("submit", scene, "--coordinator", self.url, "-q")
        jid = r.stdout.strip().splitlines()[-1]
        check(jid, "submit printed no job id")
        return jid

    def stop(self):
        for p in self.workers + ([self.coord] if self.coord else []):
            if p.poll() is None:
                p.kill()
                p.wait()

    def __enter__(self):
        return self

    def __exit__(self, kind, value, tb):
        # A failing case shows the processes' logs; every process is killed.
        if kind is not None:
            self.dump_logs()
        self.stop()
        return False

    def dump_logs(self):
        for log in self.logs:
            try:
                text = open(log).read()
            except OSError:
                continue
            print("----- %s (last 40 lines)" % log)
            print("\n".join(text.splitlines()[-40:]))


def make_scene(path, size, tile, spp=1, shader_src=None, inline=False):
    """scenes/wave.json at size x size with the given tile and spp, shaders
    by absolute path (relief submit inlines them)."""
    src = os.path.join(ARGS.source, "scenes", "wave.json")
    j = json.load(open(src))
    j["camera"]["width"] = j["camera"]["height"] = size
    j["camera"]["spp"] = spp
    j["render"]["tile"] = tile
    for s in j["shaders"].values():
        s["path"] = os.path.normpath(os.path.join(os.path.dirname(src), s["path"]))
    if shader_src is not None:
        j["shaders"]["wave"] = {"source": shader_src}
    if inline:  # what relief submit ships: every shader as "source"
        for s in j["shaders"].values():
            if "path" in s:
                s["source"] = open(s.pop("path")).read()
    with open(path, "w") as f:
        json.dump(j, f)
    return path


def reference(scene, out):
    r = subprocess.run([os.path.join(ARGS.bin, "relief"), "render", scene, "-o", out, "-q"],
                       capture_output=True, text=True, timeout=WAIT_S * 2)
    check(r.returncode == 0, "relief render failed: " + r.stderr)
    return out


def identical(a, b):
    r = subprocess.run([os.path.join(ARGS.bin, "exr_identical"), a, b], capture_output=True,
                       text=True)
    return r.returncode == 0, (r.stdout + r.stderr).strip()


def assert_identical(a, b):
    ok, msg = identical(a, b)
    check(ok, "farm image %s differs from the local render %s: %s" % (a, b, msg))
    print("  " + msg)


def fetch(c, jid, out):
    c.relief("fetch", jid, "-o", out, "--coordinator", c.url, "-q")
    return out


# ------------------------------------------------------------------ cases

def farm_render(name, workers):
    with Cluster(name) as c:
        c.start_coordinator()
        for _ in range(workers):
            c.start_worker()
        c.wait_workers(workers)
        scene = make_scene(os.path.join(c.dir, "scene.json"), 64, 16)
        ref = reference(scene, os.path.join(c.dir, "ref.exr"))
        out = os.path.join(c.dir, "farm.exr")
        png = os.path.join(c.dir, "farm.png")
        r = c.relief("submit", scene, "--coordinator", c.url, "--wait", "-o", out, "--png", png)
        jid = r.stdout.split()[0]
        check(c.job(jid)["state"] == "done", "job not done after --wait")
        check(os.path.getsize(png) > 0, "no PNG")
        assert_identical(out, ref)
        # The bitwise comparison itself must be able to fail: one ulp off.
        nudged = os.path.join(c.dir, "nudged.exr")
        subprocess.run([os.path.join(ARGS.bin, "ulp_nudge"), ref, nudged], check=True)
        check(not identical(nudged, ref)[0], "exr_identical missed a 1-ulp difference")
        # status: the table lists the job, and one job's view reads done.
        t = c.relief("status", "--coordinator", c.url).stdout
        check(jid in t and "done" in t, "status table lacks the job:\n" + t)
        one = c.relief("status", jid, "--coordinator", c.url).stdout
        check("state:     done" in one, "status JOB:\n" + one)
        return c, jid


def case_basic():
    farm_render("basic", 1)


def case_one_vs_two_workers():
    c1, _ = farm_render("one_worker", 1)
    c2, _ = farm_render("two_workers", 2)
    a = os.path.join(c1.dir, "farm.exr")
    b = os.path.join(c2.dir, "farm.exr")
    assert_identical(a, b)


def slow_scene(c):
    # Big enough that a kill or a cancel lands mid-job with a wide margin: 64
    # tiles of about 30 ms each, 2 s in all on 2 cores. (At 36 tiles of 5 ms
    # the whole job once finished between "2 tiles done" and the cancel.)
    return make_scene(os.path.join(c.dir, "scene.json"), 128, 16, spp=64)


def case_kill_worker():
    with Cluster("kill_worker") as c:
        c.start_coordinator()
        scene = slow_scene(c)
        ref = reference(scene, os.path.join(c.dir, "ref.exr"))
        jid = c.submit(scene)
        victim = c.start_worker()
        c.start_worker()
        j = wait_for("3 tiles done", lambda: (lambda j: j if j["tiles_done"] >= 3 else None)(
            c.job(jid)))
        check(j["tiles_done"] < j["tiles_total"], "the job finished before the kill")
        victim.kill()
        victim.wait()
        print("  killed a worker at %d/%d tiles" % (j["tiles_done"], j["tiles_total"]))
        j = c.wait_state(jid)
        check(j["state"] == "done", "job ended %s: %s" % (j["state"], j.get("error")))
        assert_identical(fetch(c, jid, os.path.join(c.dir, "farm.exr")), ref)


def case_kill_coordinator():
    with Cluster("kill_coordinator") as c:
        c.start_coordinator()
        scene = slow_scene(c)
        ref = reference(scene, os.path.join(c.dir, "ref.exr"))
        jid = c.submit(scene)
        c.start_worker()
        c.start_worker()
        wait_for("4 tiles done", lambda: c.job(jid)["tiles_done"] >= 4)
        # Tiles done in this snapshot were stored before the kill: none of
        # them may be handed out or received again after the restart.
        before = c.job(jid, tiles=True)
        done_before = {t["index"]: t for t in before["tiles"] if t["state"] == "done"}
        check(len(done_before) < before["tiles_total"], "the job finished before the kill")
        c.coord.send_signal(signal.SIGKILL)
        c.coord.wait()
        print("  killed the coordinator with %d/%d tiles done" % (len(done_before),
                                                                  before["tiles_total"]))
        c.start_coordinator(same_port=True)
        j = c.wait_state(jid)
        check(j["state"] == "done", "job ended %s: %s" % (j["state"], j.get("error")))
        after = c.job(jid, tiles=True)
        for t in after["tiles"]:
            if t["index"] in done_before:
                b = done_before[t["index"]]
                check(t["results_received"] <= 1 and t["results_received"] == b["results_received"],
                      "tile %d, done before the kill, was received again: %s -> %s"
                      % (t["index"], b, t))
                check(t["leases_granted"] == b["leases_granted"],
                      "tile %d, done before the kill, was leased again: %s -> %s"
                      % (t["index"], b, t))
        assert_identical(fetch(c, jid, os.path.join(c.dir, "farm.exr")), ref)
        for w in c.workers:
            check(w.poll() is None, "a worker died while the coordinator was away")


def case_corrupt_tile():
    with Cluster("corrupt_tile") as c:
        c.start_coordinator()
        c.start_worker(env={"RELIEF_WORKER_CORRUPT_TILES": "1"})
        c.wait_workers(1)
        scene = make_scene(os.path.join(c.dir, "scene.json"), 64, 16)
        ref = reference(scene, os.path.join(c.dir, "ref.exr"))
        jid = c.submit(scene)
        j = c.wait_state(jid)
        check(j["state"] == "done", "job ended %s: %s" % (j["state"], j.get("error")))
        tiles = c.job(jid, tiles=True)["tiles"]
        redone = [t for t in tiles if t["failures"] >= 1 and t["attempts"] >= 2]
        check(len(redone) == 1, "expected exactly one rejected and re-rendered tile: %s" % tiles)
        log = open(c.logs[-1]).read()
        check("rejected the tile" in log, "the worker did not log the 422")
        assert_identical(fetch(c, jid, os.path.join(c.dir, "farm.exr")), ref)


def error_of(body):
    j = json.loads(body)
    check(isinstance(j.get("error"), dict) and j["error"].get("code") and
          "message" in j["error"], "not a JSON error: %r" % body[:200])
    return j["error"]


def case_bad_requests():
    with Cluster("bad_requests", client_token="client-secret", worker_token="worker-secret",
                 coord_args=["--max-body-bytes", "65536"]) as c:
        c.start_coordinator()
        good = make_scene(os.path.join(c.dir, "good.json"), 32, 16)

        def alive():
            check(http("GET", c.url + "/healthz")[0] == 200, "the coordinator stopped serving")

        st, _, body = c.api("POST", "/v1/jobs", b'{"camera": {"width": 3')
        check(st == 400, "malformed JSON: HTTP %d" % st)
        error_of(body)
        alive()

        bad_src = "displacement wave(float Km = 0.1; float freq = 30) {\n  P += Km * ;\n}\n"
        bad = make_scene(os.path.join(c.dir, "bad.json"), 32, 16, shader_src=bad_src)
        bad_inline = make_scene(os.path.join(c.dir, "bad-inline.json"), 32, 16,
                                shader_src=bad_src, inline=True)
        st, _, body = c.api("POST", "/v1/jobs", open(bad_inline, "rb").read())
        check(st == 400, "shader syntax error: HTTP %d" % st)
        e = error_of(body)
        check(e["code"] == "shader_syntax" and e.get("line") == 2 and e.get("column", 0) > 0,
              "shader error lacks line/column: %s" % e)
        # The CLI prints it as file:line:column with a caret.
        r = c.relief("submit", bad, "--coordinator", c.url, check_rc=False)
        check(r.returncode != 0, "submit of a bad shader succeeded")
        check(":2:%d: error:" % e["column"] in r.stderr and "^" in r.stderr,
              "the CLI's shader error:\n" + r.stderr)
        alive()

        st, _, body = c.api("POST", "/v1/jobs", b" " * 100000)
        check(st == 413, "oversized body: HTTP %d" % st)
        error_of(body)
        alive()

        st, _, body = c.api("GET", "/v1/jobs", token="wrong")
        check(st == 401, "wrong token: HTTP %d" % st)
        error_of(body)
        st, _, body = c.api("GET", "/v1/jobs", token=None)
        check(st == 401, "no token: HTTP %d" % st)
        # The worker token is not a client token.
        st, _, body = c.api("GET", "/v1/jobs", token="worker-secret")
        check(st == 401, "worker token on a client route: HTTP %d" % st)
        alive()

        st, _, body = c.api("GET", "/v1/nothing-here")
        check(st == 404, "unknown route: HTTP %d" % st)
        error_of(body)
        st, _, body = c.api("PUT", "/v1/jobs", b"{}")
        check(st == 405, "wrong method: HTTP %d" % st)
        error_of(body)
        st, _, body = c.api("GET", "/v1/jobs/no-such-job")
        check(st == 404, "unknown job: HTTP %d" % st)
        error_of(body)
        alive()

        # A worker with a wrong token is refused and exits non-zero, not hangs.
        w = subprocess.run([os.path.join(ARGS.bin, "relief-worker"), "--coordinator", c.url,
                            "--token", "wrong"], capture_output=True, text=True, timeout=60,
                           env=c.env())
        check(w.returncode != 0 and "token" in w.stderr, "bad-token worker: %d %s"
              % (w.returncode, w.stderr[-300:]))

        # After all that, a good job still renders.
        c.start_worker()
        jid = c.submit(good)
        check(c.wait_state(jid)["state"] == "done", "the good job did not finish")


def case_cancel():
    with Cluster("cancel") as c:
        c.start_coordinator()
        scene = slow_scene(c)
        # `relief submit --wait` on the job that gets cancelled: it must end
        # non-zero and say why.
        waiter = subprocess.Popen([os.path.join(ARGS.bin, "relief"), "submit", scene,
                                   "--coordinator", c.url, "--wait", "-o",
                                   os.path.join(c.dir, "never.exr")],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                  env=c.env())
        jid = waiter.stdout.readline().strip()
        check(jid, "submit --wait printed no job id")
        c.start_worker()
        wait_for("2 tiles done", lambda: c.job(jid)["tiles_done"] >= 2)
        r = c.relief("cancel", jid, "--coordinator", c.url)
        try:
            _, werr = waiter.communicate(timeout=WAIT_S)
        except subprocess.TimeoutExpired:
            waiter.kill()
            raise Fail("submit --wait did not end after the cancel")
        check(waiter.returncode != 0 and "cancelled" in werr,
              "submit --wait on a cancelled job: exit %d, %s" % (waiter.returncode, werr))
        check(not os.path.exists(os.path.join(c.dir, "never.exr")), "an image was written")
        check("cancelled" in r.stdout, "cancel printed " + r.stdout)
        at_cancel = c.job(jid, tiles=True)
        check(at_cancel["state"] == "cancelled", "state after cancel: " + at_cancel["state"])
        check(at_cancel["tiles_done"] < at_cancel["tiles_total"], "finished before the cancel")
        leases = sum(t["leases_granted"] for t in at_cancel["tiles"])
        # A second job: once the worker renders it, it has polled for leases
        # since the cancel, so any lease it could have got on the cancelled
        # job would show by now.
        small = make_scene(os.path.join(c.dir, "small.json"), 32, 16)
        jid2 = c.submit(small)
        check(c.wait_state(jid2)["state"] == "done", "the next job did not finish")
        after = c.job(jid, tiles=True)
        check(after["state"] == "cancelled", "state changed to " + after["state"])
        check(after["tiles_done"] == at_cancel["tiles_done"],
              "tiles_done grew after the cancel: %d -> %d" % (at_cancel["tiles_done"],
                                                              after["tiles_done"]))
        check(sum(t["leases_granted"] for t in after["tiles"]) == leases,
              "leases were granted on the cancelled job")
        check(c.workers[0].poll() is None, "the worker died")
        # Cancelling twice is an error, not a crash.
        r = c.relief("cancel", jid, "--coordinator", c.url, check_rc=False)
        check(r.returncode != 0, "second cancel succeeded")


def leases_in_log(path):
    """{lease id: last outcome} from a worker log: started, uploaded,
    released, dropped or rejected."""
    out = {}
    for line in open(path):
        m = re.search(r"lease (\S+): job \S+ tile", line)
        if m:
            out[m.group(1)] = "started"
            continue
        m = re.search(r"lease (\S+): tile \d+ uploaded", line)
        if m:
            out[m.group(1)] = "uploaded"
            continue
        m = re.search(r"released lease (\S+)", line)
        if m:
            out[m.group(1)] = "released"
    return out


def case_drain():
    """SIGTERM finishes the tile and deregisters (exit 0); a second SIGTERM
    cancels the render and releases the lease (exit 0). Either way the
    worker holds no lease once it is gone, with no lease expiry needed."""
    with Cluster("drain") as c:
        c.start_coordinator()
        # The render-cancel path of the hurry is covered by the worker's unit
        # test (WorkerDaemon.HurryCancelsTheRenderAndReleasesTheLease); here
        # tiles are quick, so the second signal may find the worker idle.
        scene = slow_scene(c)
        ref = reference(scene, os.path.join(c.dir, "ref.exr"))
        jid = c.submit(scene)
        for hurry in (False, True):
            w = c.start_worker()
            log = c.logs[-1]
            wait_for("the worker to render", lambda: "-> rendering" in open(log).read())
            w.send_signal(signal.SIGTERM)
            if hurry:
                # Two signals at once may merge into one: wait for the first.
                wait_for("the worker to drain",
                         lambda: "-> draining" in open(log).read() or w.poll() is not None)
                if w.poll() is None:
                    w.send_signal(signal.SIGTERM)
            rc = w.wait(timeout=WAIT_S)
            text = open(log).read()
            check(rc == 0, "worker exit %d after %s" % (rc, "two SIGTERMs" if hurry else "SIGTERM"))
            check("-> draining" in text and "deregistered" in text, "no drain/deregister in log")
            leases = leases_in_log(log)
            check(leases, "the worker took no lease")
            if not hurry:
                check(list(leases.values()).count("uploaded") >= 1,
                      "the draining worker did not finish its tile: %s" % leases)
            # A lease granted after the SIGTERM is released, not rendered.
            allowed = ("uploaded", "released")
            for lid, outcome in leases.items():
                check(outcome in allowed, "lease %s ended %s after %s" %
                      (lid, outcome, "hurry" if hurry else "drain"))
            j = c.job(jid)
            check(j["tiles_running"] == 0, "a lease is still held after the worker left: %s" % j)
            print("  %s: %d leases, outcomes %s" % ("hurry" if hurry else "drain", len(leases),
                                                    sorted(set(leases.values()))))
        c.start_worker()
        j = c.wait_state(jid)
        check(j["state"] == "done", "job ended %s" % j["state"])
        assert_identical(fetch(c, jid, os.path.join(c.dir, "farm.exr")), ref)


def run_cases(cases):
    """The main of every e2e script: parses --bin --source --work --case
    into ARGS and runs case_<name> from `cases` (the script's globals())."""
    global ARGS
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--source", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--case", required=True)
    ARGS = ap.parse_args()
    ARGS.work = os.path.abspath(ARGS.work)
    ARGS.source = os.path.abspath(ARGS.source)
    ARGS.bin = os.path.abspath(ARGS.bin)
    os.makedirs(ARGS.work, exist_ok=True)
    fn = cases.get("case_" + ARGS.case)
    if not fn:
        print("unknown case " + ARGS.case)
        return 2
    t0 = time.monotonic()
    try:
        fn()
    except Fail as e:
        print("FAIL %s: %s" % (ARGS.case, e))
        return 1
    print("PASS %s (%.1f s)" % (ARGS.case, time.monotonic() - t0))
    return 0


def main():
    return run_cases(globals())


if __name__ == "__main__":
    sys.exit(main())
