#!/usr/bin/python3
"""End-to-end tests of the farm against bad input (issue 14, the input side):
real relief-coordinator and relief-worker processes on 127.0.0.1 and the
relief CLI, driven through farm_e2e.py's Cluster.

    input_e2e.py --bin build/bin --source . --work DIR --case NAME

Cases:
  params   a string, a 3-vector for a float parameter, an unknown parameter
  kinds    a surface shader in the displacement slot and the reverse
  json     nesting 70,000 deep inside an object, 1e999, a duplicate key
  ranges   camera.eye past 2e18, a translate and a light far out
  runaway  while (1 > 0) refused with the loop's line; a legal 10^5 loop renders
  timelimit  a worker's --tile-time-limit fails a slow tile with its reason
  render   every bad scene given to `relief render`: an error, never a crash

Each attack must get a 400 with the JSON path of the bad value and leave the
coordinator serving; a good job submitted after the attacks must finish.
Standard library only. Waits are bounded so that a hang fails; no timing
thresholds."""

import copy
import json
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import farm_e2e as fe  # noqa: E402  (Cluster, http, check, ...)
from farm_e2e import Cluster, Fail, check, error_of, http  # noqa: E402

RUNAWAY = ("displacement wave(float Km = 0.1; float freq = 30) {\n  float x = 0;\n"
           "  while (1 > 0) {\n    x += 1;\n  }\n  P += Km * x * N;\n}\n")
LEGAL_LOOP = ("displacement wave(float Km = 0.1; float freq = 30) {\n  float x = 0;\n"
              "  float i = 0;\n  for (i = 0; i < 100000; i += 1) {\n    x += 1e-6;\n  }\n"
              "  P += Km * 0.1 * x * sin(freq * u) * N;\n}\n")


def job_body(size=16, tile=16, edit=None):
    """scenes/wave.json as a job body (every shader inline), size x size,
    edited by `edit` (a function of the dict)."""
    path = fe.make_scene(os.path.join(fe.ARGS.work, "base-%d-%d.json" % (size, tile)), size,
                         tile, inline=True)
    j = json.load(open(path))
    if edit:
        edit(j)
    return j


def post(c, body):
    if not isinstance(body, (bytes, bytearray)):
        body = json.dumps(body).encode()
    st, _, out = c.api("POST", "/v1/jobs", body)
    return st, out


def refused(c, what, body, path=None, contains=None):
    """The attack gets 400 with an error naming `path`; the coordinator
    still serves."""
    st, out = post(c, body)
    check(st == 400, "%s: HTTP %d %r" % (what, st, out[:300]))
    e = error_of(out)
    if path is not None:
        check(e.get("path") == path, "%s: path %r, want %r (%s)" % (what, e.get("path"), path,
                                                                   e["message"][:300]))
    if contains is not None:
        check(contains in e["message"], "%s: message lacks %r: %s" % (what, contains,
                                                                      e["message"][:300]))
    check(http("GET", c.url + "/healthz")[0] == 200, "%s: the coordinator stopped serving" % what)
    print("  refused %s: %s" % (what, e["message"][:160].replace("\n", " | ")))
    return e


def good_job_finishes(c):
    """A good job submitted after the attacks renders to the end."""
    st, out = post(c, job_body())
    check(st == 201, "good job: HTTP %d %r" % (st, out[:200]))
    jid = json.loads(out)["id"]
    j = c.wait_state(jid)
    check(j["state"] == "done", "the good job ended %s" % j["state"])


def with_cluster(name, fn, workers=1, worker_args=()):
    with Cluster(name) as c:
        c.start_coordinator()
        for _ in range(workers):
            c.start_worker() if not worker_args else start_worker_with(c, worker_args)
        c.wait_workers(workers)
        fn(c)
        good_job_finishes(c)
        for p in c.workers:
            check(p.poll() is None, "a worker died (exit %s)" % p.poll())


def start_worker_with(c, extra):
    i = len(c.workers)
    log = os.path.join(c.dir, "worker%d.log" % i)
    c.logs.append(log)
    cmd = [os.path.join(fe.ARGS.bin, "relief-worker"), "--coordinator", c.url, "--threads", "1",
           "--name", "w%d" % i] + list(extra)
    p = subprocess.Popen(cmd, stdout=open(log, "w"), stderr=subprocess.STDOUT, env=c.env())
    c.workers.append(p)
    return p


def set_param(name, value):
    def edit(j):
        j["objects"][0]["displacement"].setdefault("params", {})[name] = value
    return edit


# ------------------------------------------------------------------ cases

def case_params():
    def attacks(c):
        refused(c, "a string for a float", job_body(edit=set_param("Km", "x")),
                "objects[0].displacement.params.Km", "is a float")
        refused(c, "a 3-vector for a float", job_body(edit=set_param("Km", [1, 2, 3])),
                "objects[0].displacement.params.Km", "not 3 numbers")
        refused(c, "an unknown parameter", job_body(edit=set_param("Kx", 1)),
                "objects[0].displacement.params.Kx", "has no parameter 'Kx'")
    with_cluster("input_params", attacks)


def case_kinds():
    def surface_as_displacement(j):
        o = j["objects"][0]
        o["displacement"] = {"shader": o["surface"]["shader"]}

    def displacement_as_surface(j):
        o = j["objects"][0]
        o["surface"] = {"shader": o["displacement"]["shader"]}

    def attacks(c):
        refused(c, "a surface shader as displacement", job_body(edit=surface_as_displacement),
                "objects[0].displacement.shader", "takes a displacement shader")
        refused(c, "a displacement shader as surface", job_body(edit=displacement_as_surface),
                "objects[0].surface.shader", "takes a surface shader")
    with_cluster("input_kinds", attacks)


def case_json():
    def attacks(c):
        deep = b'{"x": ' + b"[" * 70000 + b"]" * 70000 + b"}"
        refused(c, "nesting 70,000 deep", deep, None, "nested deeper than the limit of 64")
        text = json.dumps(job_body())
        refused(c, "1e999", text.replace('"fov_deg": 40', '"fov_deg": 1e999', 1).encode(),
                "camera.fov_deg", "number out of range")
        refused(c, "a duplicate key", text.replace('"camera": {', '"camera": {"spp": 2, ', 1)
                .encode(), "camera.spp", "duplicate key")
        refused(c, "a duplicate key in the job fields",
                json.dumps(job_body(edit=lambda j: j.update(job={"name": "a"})))
                .replace('"job": {', '"job": {"name": "b", ', 1).encode(), "job.name",
                "duplicate key")
    with_cluster("input_json", attacks)


def case_ranges():
    def attacks(c):
        refused(c, "camera.eye at 3e18",
                job_body(edit=lambda j: j["camera"].update(eye=[3e18, 0, 1])),
                "camera.eye[0]", "must be in [-1e+09, 1e+09]")
        refused(c, "a translate at 1e12",
                job_body(edit=lambda j: j["objects"][0].setdefault("transform", {}).update(
                    translate=[0, 0, 1e12])), "objects[0].transform.translate[2]")
        refused(c, "a light at 1e20",
                job_body(edit=lambda j: j["lights"][0].update({"from": [1e20, 0, 0]})),
                "lights[0].from[0]")
    with_cluster("input_ranges", attacks)


def case_runaway():
    def attacks(c):
        e = refused(c, "while (1 > 0)",
                    job_body(edit=lambda j: j["shaders"].update(wave={"source": RUNAWAY})),
                    "objects[0].displacement", "runs past the instruction budget")
        check(e.get("line") == 3, "the loop's line: %s" % e)
        # A legal 10^5-iteration loop is accepted and renders (8 x 8 pixels).
        st, out = post(c, job_body(size=8, tile=8,
                                   edit=lambda j: j["shaders"].update(
                                       wave={"source": LEGAL_LOOP})))
        check(st == 201, "the legal loop: HTTP %d %r" % (st, out[:300]))
        j = c.wait_state(json.loads(out)["id"])
        check(j["state"] == "done", "the legal loop's job ended %s" % j["state"])
    with_cluster("input_runaway", attacks)


def case_timelimit():
    # One worker whose limit no real tile meets: the tile fails with the
    # limit as its reason (and the job fails once its tiles have failed too
    # often), and the worker lives on.
    with Cluster("input_timelimit") as c:
        c.start_coordinator()
        start_worker_with(c, ["--tile-time-limit", "0.001"])
        c.wait_workers(1)
        st, out = post(c, job_body(size=128, tile=128))
        check(st == 201, "job: HTTP %d" % st)
        jid = json.loads(out)["id"]
        j = c.wait_state(jid)
        check(j["state"] == "failed", "the job ended %s" % j["state"])
        logs = open(c.logs[-1]).read()
        check("wall-clock limit of 0.001 s per tile" in logs,
              "no time-limit failure in the worker's log")
        check(c.workers[0].poll() is None, "the worker died")


def case_render():
    # Every attack as a scene file for `relief render`: exit 1 with a message
    # naming the bad value; never a signal.
    d = os.path.join(fe.ARGS.work, "input_render")
    os.makedirs(d, exist_ok=True)
    cases = [
        ("string-param", job_body(edit=set_param("Km", "x")), "params.Km"),
        ("vector-param", job_body(edit=set_param("Km", [1, 2, 3])), "params.Km"),
        ("surface-as-displacement",
         job_body(edit=lambda j: j["objects"][0].update(
             displacement={"shader": j["objects"][0]["surface"]["shader"]})),
         "takes a displacement shader"),
        ("huge-eye", job_body(edit=lambda j: j["camera"].update(eye=[3e18, 0, 1])),
         "camera.eye[0]"),
        ("runaway", job_body(edit=lambda j: j["shaders"].update(wave={"source": RUNAWAY})),
         "runs past the instruction budget"),
    ]
    texts = [(n, json.dumps(b).encode(), m) for n, b, m in cases]
    base = json.dumps(job_body())
    texts.append(("deep", b'{"x": ' + b"[" * 70000 + b"]" * 70000 + b"}", "nested deeper"))
    texts.append(("overflow", base.replace('"fov_deg": 40', '"fov_deg": 1e999', 1).encode(),
                  "number out of range"))
    texts.append(("duplicate", base.replace('"camera": {', '"camera": {"spp": 2, ', 1).encode(),
                  "duplicate key"))
    for name, text, msg in texts:
        path = os.path.join(d, name + ".json")
        open(path, "wb").write(text)
        r = subprocess.run([os.path.join(fe.ARGS.bin, "relief"), "render", path, "-o",
                            os.path.join(d, name + ".exr"), "-q"], capture_output=True, text=True,
                           timeout=fe.WAIT_S)
        check(r.returncode == 1, "relief render %s: exit %d (want 1)\n%s" % (name, r.returncode,
                                                                            r.stderr[-500:]))
        check(msg in r.stderr, "relief render %s: %r not in\n%s" % (name, msg, r.stderr[-500:]))
        print("  relief render %s: %s" % (name, r.stderr.strip().splitlines()[0][:150]))


def main():
    return fe.run_cases(globals())


if __name__ == "__main__":
    sys.exit(main())
