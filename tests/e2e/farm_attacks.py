#!/usr/bin/python3
"""Attacks on the farm's coordinator, each against real relief-coordinator
(and, where a real one adds something, relief-worker) processes on
127.0.0.1, each followed by a good job that must still finish. The rows are
issue 14's attack table (docs/operations.md, "Limits and hardening").

    farm_attacks.py --bin build/bin --source . --work DIR --case NAME

Cases: slow_sockets, big_bodies, image_flood, lease_theft, lease_hoarding,
full_disk, corrupt_blob, integrity_check, fairness, content_type,
auth_and_logs, poison_job. Standard library only. The workers some cases need are
played by hand-encoded protobuf calls (pb_* below), so that a case can do
what a real worker never would. Waits are bounded only so that a hang
fails; there are no timing thresholds."""

import gzip
import json
import os
import resource
import signal
import socket
import struct
import subprocess
import sys
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import farm_e2e as fe  # noqa: E402
from farm_e2e import Cluster, Fail, check, http, make_scene, wait_for  # noqa: E402

PROTOBUF = "application/x-protobuf"
HANG_S = 20  # a request that takes longer than this is a hang


# ------------------------------------------------------- protobuf by hand

def pb_varint(v):
    out = bytearray()
    v &= (1 << 64) - 1
    while True:
        b = v & 0x7F
        v >>= 7
        out.append(b | (0x80 if v else 0))
        if not v:
            return bytes(out)


def pb_field(num, value):
    """One field: int (varint), str/bytes (length-delimited)."""
    if isinstance(value, int):
        return pb_varint(num << 3) + pb_varint(value)
    if isinstance(value, str):
        value = value.encode()
    return pb_varint(num << 3 | 2) + pb_varint(len(value)) + value


def pb_parse(data):
    """{field number: [values]}: varints as int, length-delimited as bytes."""
    out, i = {}, 0
    while i < len(data):
        key, i = _varint(data, i)
        num, wt = key >> 3, key & 7
        if wt == 0:
            v, i = _varint(data, i)
        elif wt == 2:
            n, i = _varint(data, i)
            v, i = data[i:i + n], i + n
        elif wt == 1:
            v, i = struct.unpack("<Q", data[i:i + 8])[0], i + 8
        elif wt == 5:
            v, i = struct.unpack("<I", data[i:i + 4])[0], i + 4
        else:
            raise Fail("bad protobuf wire type %d" % wt)
        out.setdefault(num, []).append(v)
    return out


def _varint(data, i):
    v, shift = 0, 0
    while True:
        b = data[i]
        i += 1
        v |= (b & 0x7F) << shift
        shift += 7
        if not b & 0x80:
            return v, i


# relief.proto's PROTOCOL_VERSION (2 since frame sequences: TileTask.frame).
PROTOCOL_VERSION = 2


class HandWorker:
    """A worker played by hand over the worker routes."""

    def __init__(self, c, name="hand"):
        self.c = c
        body = pb_field(1, PROTOCOL_VERSION) + pb_field(2, name) + pb_field(3, 1)
        st, _, reply = self.post("/v1/workers/register", body)
        check(st == 200, "register: HTTP %d %s" % (st, reply[:200]))
        self.id = pb_parse(reply)[1][0].decode()

    def post(self, path, body):
        return http("POST", self.c.url + path, body, self.c.worker_token, PROTOBUF)

    def lease(self):
        """(status, lease id, job id, tile index)."""
        st, _, reply = self.post("/v1/leases", pb_field(1, self.id))
        if st != 200:
            return st, None, None, None
        m = pb_parse(reply)
        task = pb_parse(m[2][0])
        return st, m[1][0].decode(), task[1][0].decode(), task.get(2, [0])[0]

    def heartbeat(self, lease_id, as_worker=None):
        """(status, cancel)."""
        st, _, reply = self.post("/v1/leases/%s/heartbeat" % lease_id,
                                 pb_field(1, as_worker or self.id))
        return st, bool(pb_parse(reply).get(2, [0])[0]) if st == 200 else None

    def fail(self, lease_id, message, as_worker=None):
        return self.post("/v1/leases/%s/fail" % lease_id,
                         pb_field(1, as_worker or self.id) + pb_field(2, message))[0]

    def release(self, lease_id, as_worker=None):
        return self.post("/v1/leases/%s/release" % lease_id, pb_field(1, as_worker or self.id))[0]

    def result(self, lease_id, as_worker=None):
        return self.post("/v1/leases/%s/result" % lease_id,
                         pb_field(1, as_worker or self.id) + pb_field(2, 1) + pb_field(3, 1))[0]


# ------------------------------------------------------------- helpers

def peak_rss_mb(pid):
    for line in open("/proc/%d/status" % pid):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024.0
    return 0.0


def raw_request(port, head, body_chunks=(), read=True):
    """Sends a request head and body pieces on a fresh socket; returns the
    reply's status (0 when none came)."""
    s = socket.create_connection(("127.0.0.1", port), timeout=HANG_S)
    try:
        s.sendall(head)
        for piece in body_chunks:
            try:
                s.sendall(piece)
            except OSError:
                break  # the server stopped reading: its reply says why
        if not read:
            return 0
        data = b""
        while b"\r\n" not in data:
            try:
                got = s.recv(4096)
            except OSError:
                break
            if not got:
                break
            data += got
        parts = data.split(b" ", 2)
        return int(parts[1]) if len(parts) > 1 and parts[1].isdigit() else 0
    finally:
        s.close()


def good_job(c, name="good.json"):
    """A small job through the CLI, rendered by the cluster's workers."""
    jid = c.submit(make_scene(os.path.join(c.dir, name), 32, 16))
    j = c.wait_state(jid)
    check(j["state"] == "done", "the good job ended %s: %s" % (j["state"], j.get("error")))
    print("  the good job after the attack: done")


def job_body(size=32, tile=16, spp=1, job=None):
    path = make_scene(os.path.join(fe.ARGS.work, "inline-%d.json" % os.getpid()), size, tile, spp,
                      inline=True)
    j = json.load(open(path))
    if job is not None:
        j["job"] = job
    return json.dumps(j).encode()


# ------------------------------------------------------------- cases

def case_slow_sockets():
    """Row 6: sockets that send one header line a second must not take the
    threads of /healthz and of the workers; the front closes them."""
    with Cluster("slow_sockets", coord_args=["--http-head-timeout-ms", "2000",
                                             "--http-threads", "4"]) as c:
        c.start_coordinator()
        n, closed, stop = 40, [0], threading.Event()
        lock = threading.Lock()

        def slow(i):
            try:
                s = socket.create_connection(("127.0.0.1", c.port), timeout=5)
                s.sendall(b"GET /healthz HTTP/1.1\r\n")
                for k in range(HANG_S * 4):  # outlives the /healthz bound below
                    if stop.is_set():
                        break
                    time.sleep(0.5)
                    s.sendall(b"X-Slow-%d: %d\r\n" % (k, i))
                s.close()
            except OSError:
                with lock:
                    closed[0] += 1  # the server closed it

        threads = [threading.Thread(target=slow, args=(i,), daemon=True) for i in range(n)]
        for t in threads:
            t.start()
        time.sleep(1)
        try:
            st, _, body = http("GET", c.url + "/healthz", timeout=HANG_S)
            check(st == 200, "/healthz under %d slow sockets: HTTP %d (a hang is 0)" % (n, st))
            c.start_worker()
            c.wait_workers(1)
            good_job(c)
            wait_for("the server to close the slow sockets", lambda: closed[0] >= n // 2,
                     timeout=HANG_S * 2)
            print("  %d of %d slow sockets closed by the server" % (closed[0], n))
        finally:
            stop.set()


def case_big_bodies():
    """Row 7: a gzip bomb and a chunked stream are refused before they are
    buffered (no decompression; the limit counts chunked bytes; auth first)."""
    with Cluster("big_bodies", client_token="client-secret", worker_token="worker-secret",
                 coord_args=["--max-body-bytes", "65536"]) as c:
        c.start_coordinator()
        before = peak_rss_mb(c.coord.pid)
        bomb = gzip.compress(b" " * (256 << 20), compresslevel=9)
        head = ("POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                "Content-Encoding: gzip\r\nContent-Length: %d\r\n%s\r\n")
        st = raw_request(c.port, (head % (len(bomb), "")).encode(), [bomb])
        check(st == 401, "unauthenticated gzip bomb: HTTP %d" % st)
        auth = "Authorization: Bearer client-secret\r\n"
        st = raw_request(c.port, (head % (len(bomb), auth)).encode(), [bomb])
        check(st == 415, "authenticated gzip bomb: HTTP %d (415: never decompressed)" % st)
        chunk = b" " * (1 << 20)
        chunks = [b"%x\r\n" % len(chunk) + chunk + b"\r\n" for _ in range(64)] + [b"0\r\n\r\n"]
        chead = ("POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                 "Transfer-Encoding: chunked\r\n%s\r\n")
        st = raw_request(c.port, (chead % "").encode(), chunks)
        check(st == 401, "unauthenticated chunked stream: HTTP %d" % st)
        st = raw_request(c.port, (chead % auth).encode(), chunks)
        check(st == 413, "64 MiB chunked over a 64 KiB limit: HTTP %d" % st)
        grew = peak_rss_mb(c.coord.pid) - before
        print("  peak RSS grew %.0f MB over a 256 MB gzip bomb and a 64 MB chunked body" % grew)
        check(grew < 64, "the coordinator buffered the bodies: peak RSS grew %.0f MB" % grew)
        check(http("GET", c.url + "/healthz")[0] == 200, "the coordinator stopped serving")
        c.start_worker()
        good_job(c)


def case_image_flood():
    """Row 8: parallel GET image.exr of a large job that has rendered nothing:
    one assembly at a time (503 + Retry-After beyond it), then the cache."""
    with Cluster("image_flood", coord_args=["--max-image-assemblies", "1"]) as c:
        c.start_coordinator()
        st, _, body = c.api("POST", "/v1/jobs", job_body(size=2048, tile=64))
        check(st == 201, "submit: HTTP %d %s" % (st, body[:300]))
        jid = json.loads(body)["id"]
        results = []

        def get():
            st, h, _ = c.api("GET", "/v1/jobs/%s/image.exr" % jid)
            results.append((st, h.get("Retry-After")))

        threads = [threading.Thread(target=get) for _ in range(6)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=HANG_S * 6)
        check(len(results) == 6, "image requests hung")
        busy = [r for r in results if r[0] == 503]
        check(all(r[1] for r in busy), "a 503 without Retry-After: %s" % results)
        check(all(r[0] in (200, 503) for r in results), "image replies: %s" % results)
        hits = c.metric("relief_image_cache_hits_total") or 0
        print("  6 parallel requests: %s; cache hits %d" % ([r[0] for r in results], hits))
        check(len(busy) + hits == 5, "expected one assembly, the rest 503 or cached: %s, %d hits"
              % (results, hits))
        c.api("DELETE", "/v1/jobs/" + jid)
        c.start_worker()
        good_job(c)


def case_lease_theft():
    """Row 10: a worker cannot heartbeat, post, fail or release another
    worker's lease (403)."""
    with Cluster("lease_theft", client_token="c", worker_token="w") as c:
        c.start_coordinator()
        st, _, body = c.api("POST", "/v1/jobs", job_body())
        check(st == 201, "submit: HTTP %d" % st)
        a, b = HandWorker(c, "a"), HandWorker(c, "b")
        check(a.id != b.id and len(a.id) >= 17, "worker ids: %s %s" % (a.id, b.id))
        st, lid, _, _ = a.lease()
        check(st == 200, "lease: HTTP %d" % st)
        check(b.heartbeat(lid, as_worker=b.id)[0] == 403, "B heartbeat on A's lease not 403")
        check(b.result(lid, as_worker=b.id) == 403, "B result on A's lease not 403")
        check(b.fail(lid, "x", as_worker=b.id) == 403, "B fail on A's lease not 403")
        check(b.release(lid, as_worker=b.id) == 403, "B release on A's lease not 403")
        check(a.heartbeat(lid) == (200, False), "A's own heartbeat refused")
        check(a.release(lid) == 200, "A's own release refused")
        c.start_worker()
        good_job(c)


def case_lease_hoarding():
    """Row 11: a lease heartbeated forever ends at --max-lease-ms; a worker
    holds at most --max-leases-per-worker leases."""
    with Cluster("lease_hoarding", coord_args=["--max-lease-ms", "1500",
                                               "--max-leases-per-worker", "2"]) as c:
        c.start_coordinator()
        st, _, body = c.api("POST", "/v1/jobs", job_body(size=64, tile=16))
        check(st == 201, "submit: HTTP %d" % st)
        h = HandWorker(c)
        got = [h.lease() for _ in range(3)]
        check([g[0] for g in got] == [200, 200, 204],
              "three lease requests with a cap of 2: %s" % [g[0] for g in got])
        lid = got[0][1]
        t0, cancelled = time.monotonic(), False
        while time.monotonic() - t0 < HANG_S:
            st, cancel = h.heartbeat(lid)
            if st == 200 and cancel:
                cancelled = True
                break
            time.sleep(0.2)
        check(cancelled, "a lease heartbeated for %d s was never ended" % HANG_S)
        print("  the heartbeated lease was cancelled at its maximum lifetime")
        c.start_worker()
        good_job(c)


def case_full_disk():
    """Rows 12 and 13: restarted on a "full disk" (RLIMIT_FSIZE at the size of
    the largest file in the data directory: every write that would grow a
    file fails, as on a full disk, without root), the coordinator stays up read-only and /healthz says why; an image
    it cannot write is an error, never a 200 with 0 bytes; restarted with
    room it finishes the job."""
    with Cluster("full_disk") as c:
        c.start_coordinator()
        scene = fe.slow_scene(c)
        jid = c.submit(scene)
        c.start_worker()
        wait_for("2 tiles done", lambda: c.job(jid)["tiles_done"] >= 2)

        # The worker is killed holding a live lease, so that recovery has a
        # stale lease to expire (a write): frozen first, and let go again
        # while it is between two tiles (its sky tiles take 3 ms, so a kill
        # right after "2 tiles done" could land between an upload and the
        # next lease, and then recovery wrote nothing).
        def frozen_with_a_lease():
            for w in c.workers:
                w.send_signal(signal.SIGSTOP)
            # An upload the worker sent just before it stopped may still be
            # on its way: let it land, so that the lease counted is one the
            # worker still holds.
            time.sleep(0.3)
            if c.job(jid)["tiles_running"] >= 1:
                return True
            for w in c.workers:
                w.send_signal(signal.SIGCONT)
            return False
        wait_for("the worker frozen holding a lease", frozen_with_a_lease)
        for w in c.workers:
            w.kill()
            w.wait()
        c.coord.kill()
        c.coord.wait()
        time.sleep(2.5)  # past the lease timeout: recovery must write

        # No file may grow past the largest one now: what exists can be
        # rewritten, nothing can be added, as on a disk that is full. (The
        # job's WAL is under SQLite's checkpoint size, so recovery appends.)
        limit = max(os.path.getsize(os.path.join(c.data, f)) for f in os.listdir(c.data))

        def full_disk():
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

        log = os.path.join(c.dir, "coordinator.full.log")
        c.logs.append(log)
        cmd = [os.path.join(fe.ARGS.bin, "relief-coordinator"), "--listen",
               "127.0.0.1:%d" % c.port, "--data", c.data, "--lease-timeout-ms", "2000"]
        c.coord = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                   env=c.env(), preexec_fn=full_disk)
        out = []
        threading.Thread(target=lambda: out.extend(c.coord.stdout), daemon=True).start()
        try:
            st = wait_for("the coordinator on a full disk to answer /healthz",
                          lambda: (c.coord.poll() is not None and -1) or
                          http("GET", c.url + "/healthz", timeout=2)[0], timeout=30)
            check(st == 200 and c.coord.poll() is None,
                  "the coordinator on a full disk exited or did not answer: %s"
                  % b"".join(out).decode(errors="replace")[-800:])
            _, _, body = http("GET", c.url + "/healthz")
            h = json.loads(body)
            print("  /healthz on a full disk: %s" % h)
            check(h["status"] == "read_only" and h.get("reason"), "/healthz: %s" % h)
            check(c.job(jid)["state"] in ("running", "queued"), "reads fail read-only")
            st, hd, img = c.api("GET", "/v1/jobs/%s/image.png" % jid)
            check(not (st == 200 and len(img) == 0), "image.png: 200 with 0 bytes")
            check(st != 200 or hd.get("X-Relief-Complete") == "false",
                  "an unfinished job's image claimed complete")
            st, _, _ = c.api("POST", "/v1/jobs", job_body())
            check(st == 503, "a submission while read-only: HTTP %d" % st)
        finally:
            c.coord.kill()
            c.coord.wait()
            open(log, "wb").write(b"".join(out))
        c.start_coordinator(same_port=True)
        c.start_worker()
        j = c.wait_state(jid)
        check(j["state"] == "done", "after the disk has room: %s %s" % (j["state"], j["error"]))
        good_job(c)


def case_corrupt_blob():
    """Row 13: a stored tile changed on disk is never served: the image
    request fails (503 corrupt_tile), the tile renders again, and the image
    is then bit-identical to a local render."""
    import sqlite3
    with Cluster("corrupt_blob") as c:
        c.start_coordinator()
        c.start_worker()
        scene = make_scene(os.path.join(c.dir, "scene.json"), 64, 16)
        ref = fe.reference(scene, os.path.join(c.dir, "ref.exr"))
        jid = c.submit(scene)
        check(c.wait_state(jid)["state"] == "done", "the job did not finish")
        c.coord.send_signal(signal.SIGTERM)
        c.coord.wait()
        db = sqlite3.connect(os.path.join(c.data, "relief.db"))
        row = db.execute("SELECT tile, pixels FROM results WHERE job=? ORDER BY tile LIMIT 1",
                         (jid,)).fetchone()
        px = bytearray(row[1])
        px[len(px) // 2] ^= 0x01
        db.execute("UPDATE results SET pixels=? WHERE job=? AND tile=?", (bytes(px), jid, row[0]))
        db.commit()
        db.close()
        c.start_coordinator(same_port=True)
        st, _, body = c.api("GET", "/v1/jobs/%s/image.exr" % jid)
        check(st == 503 and fe.error_of(body)["code"] == "corrupt_tile",
              "a corrupted blob was served: HTTP %d" % st)
        j = c.wait_state(jid)
        check(j["state"] == "done", "the job did not render the tile again: %s" % j["state"])
        fe.assert_identical(fe.fetch(c, jid, os.path.join(c.dir, "farm.exr")), ref)
        good_job(c)


def case_integrity_check():
    """Row 13: a damaged store is found at startup (PRAGMA quick_check): the
    coordinator stays up read-only and /healthz says why; with the store
    restored it serves again."""
    import shutil
    with Cluster("integrity_check") as c:
        c.start_coordinator()
        c.start_worker()
        jid = c.submit(make_scene(os.path.join(c.dir, "scene.json"), 128, 16))
        check(c.wait_state(jid)["state"] == "done", "the job did not finish")
        c.coord.send_signal(signal.SIGTERM)
        c.coord.wait()
        db = os.path.join(c.data, "relief.db")
        shutil.copy(db, db + ".good")
        size, page = os.path.getsize(db), 4096
        check(size >= 4 * page, "the store is only %d bytes" % size)
        with open(db, "r+b") as f:  # a page in the middle: a table's b-tree
            f.seek((size // page // 2) * page)
            f.write(b"\xa5" * page)
        c.start_coordinator(same_port=True)
        h = json.loads(http("GET", c.url + "/healthz")[2])
        print("  /healthz on a damaged store: %s" % h)
        check(h["status"] == "read_only" and "quick_check" in h.get("reason", ""),
              "a damaged store was not noticed: %s" % h)
        c.coord.send_signal(signal.SIGTERM)
        c.coord.wait()
        shutil.move(db + ".good", db)
        c.start_coordinator(same_port=True)
        check(json.loads(http("GET", c.url + "/healthz")[2])["status"] == "ok", "restored store")
        good_job(c)


def case_fairness():
    """Row 9: a client token cannot raise priority (an operator's can); a
    job past --max-job-samples is refused; within a priority each client
    token gets its share; finished jobs go after --retain-days."""
    with Cluster("fairness", client_token="alice", worker_token="w",
                 coord_args=["--client-token", "alice", "--client-token", "bob",
                             "--operator-token", "op", "--retain-days", "0.00003"]) as c:
        c.start_coordinator()
        st, _, body = c.api("POST", "/v1/jobs", job_body(job={"priority": 1000}))
        check(st == 403, "a client token set priority 1000: HTTP %d" % st)
        st, _, body = c.api("POST", "/v1/jobs", job_body(job={"priority": 1000}), token="op")
        check(st == 201, "the operator token could not set priority 1000: HTTP %d" % st)
        c.api("DELETE", "/v1/jobs/" + json.loads(body)["id"], token="op")
        j = json.loads(job_body())
        j["camera"]["width"], j["camera"]["height"], j["camera"]["spp"] = 16384, 4096, 1024
        j["render"]["tile"] = 64
        st, _, body = c.api("POST", "/v1/jobs", json.dumps(j).encode())
        check(st == 400, "16384 x 4096 at 1024 spp: HTTP %d" % st)
        ids = []
        for who in ("alice", "alice", "bob"):
            st, _, body = c.api("POST", "/v1/jobs", job_body(size=64, tile=16), token=who)
            check(st == 201, "submit: HTTP %d" % st)
            ids.append(json.loads(body)["id"])
        w1, w2 = HandWorker(c, "w1"), HandWorker(c, "w2")
        first, second = w1.lease()[2], w2.lease()[2]
        check(first == ids[0], "the oldest job went first")
        check(second == ids[2], "with alice's job in flight, bob's job should be next, got %s "
              "(alice's %s)" % (second, ids[:2]))
        for jid in ids:
            c.api("DELETE", "/v1/jobs/" + jid)
        wait_for("cancelled jobs to be deleted after --retain-days",
                 lambda: c.api("GET", "/v1/jobs/" + ids[0])[0] == 404, timeout=HANG_S)
        c.start_worker()
        good_job(c)


def case_content_type():
    """Row 14: the README's curl line (form-urlencoded, as curl sends by
    default) and no Content-Type at all are taken as JSON, even over 8 KiB;
    a multipart form is refused with what to send instead."""
    with Cluster("content_type") as c:
        c.start_coordinator()
        body = job_body()
        body = body[:-1] + b" " * 9000 + body[-1:]  # over httplib's 8 KiB form limit
        for ctype in ("application/x-www-form-urlencoded", ""):
            st, _, reply = http("POST", c.url + "/v1/jobs", body, None, ctype)
            check(st == 201, "a %d-byte job as '%s': HTTP %d %s"
                  % (len(body), ctype, st, reply[:200]))
        st, _, reply = http("POST", c.url + "/v1/jobs", b"--b\r\n\r\n{}\r\n--b--\r\n", None,
                            "multipart/form-data; boundary=b")
        check(st == 415 and "Content-Type: application/json" in fe.error_of(reply)["message"],
              "multipart: HTTP %d %s" % (st, reply[:300]))
        c.start_worker()
        good_job(c)


def case_auth_and_logs():
    """Row 15: `bearer` in lower case is accepted; identical client and
    worker tokens draw a warning; a worker name with a newline cannot forge
    a log line."""
    with Cluster("same_tokens", client_token="same", worker_token="same") as c:
        c.start_coordinator()
        check("are the same" in open(c.logs[-1]).read(), "no warning for identical tokens")
    with Cluster("auth_and_logs", client_token="c", worker_token="w") as c:
        c.start_coordinator()
        st, _, _ = http("GET", c.url + "/v1/jobs", None, None)
        check(st == 401, "no token: HTTP %d" % st)
        req = __import__("urllib.request").request.Request(c.url + "/v1/jobs")
        req.add_header("Authorization", "bearer c")
        try:
            with __import__("urllib.request").request.urlopen(req, timeout=HANG_S) as r:
                st = r.status
        except Exception as e:  # noqa: BLE001
            st = getattr(e, "code", 0)
        check(st == 200, "`bearer` in lower case: HTTP %d" % st)
        forged = "[2026-01-01 00:00:00.000] [info] job jdeadbeef done"
        HandWorker(c, "evil\n" + forged)
        time.sleep(0.3)
        lines = open(c.logs[-1]).read().splitlines()
        check(forged not in lines, "a worker name forged a log line")
        c.start_worker()
        good_job(c)


def case_poison_job():
    """A job whose tiles fail for the same reason on two workers fails with
    that reason at once, instead of going round every worker."""
    with Cluster("poison_job") as c:
        c.start_coordinator()
        st, _, body = c.api("POST", "/v1/jobs", job_body(size=64, tile=16))
        check(st == 201, "submit: HTTP %d" % st)
        jid = json.loads(body)["id"]
        a, b = HandWorker(c, "a"), HandWorker(c, "b")
        st, la, _, ta = a.lease()
        st2, lb, _, tb = b.lease()
        check(st == 200 and st2 == 200, "leases")
        check(a.fail(la, "scene set-up: objects[0] world box (tile %d)" % ta) == 200, "fail a")
        check(c.job(jid)["state"] in ("queued", "running"), "one worker's failure failed the job")
        check(b.fail(lb, "scene set-up: objects[0] world box (tile %d)" % tb) == 200, "fail b")
        j = c.job(jid)
        check(j["state"] == "failed" and "same reason" in j["error"],
              "two workers, same reason: %s %s" % (j["state"], j["error"]))
        print("  poison job: " + j["error"])
        c.start_worker()
        good_job(c)


def main():
    return fe.run_cases(globals())


if __name__ == "__main__":
    sys.exit(main())
