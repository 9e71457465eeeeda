#!/usr/bin/python3
"""Displaced meshes through the farm: scenes/mesh.json (Wuson.ply from
Debian's assimp-testmodels, displaced by dented.sl) rendered by real
relief-coordinator and relief-worker processes must be bit-identical to a
local `relief render`, the model shipped once as a blob; and bad models
(the malformed and empty ones of assimp-testmodels, NaN vertices, 10^8
declared faces in a small file, a file that makes the importer abort, a
missing file), each refused with its object's path at submission, or, sent
around `relief submit` straight to the API, failing its job with a clear
error while the workers live on and a good job still finishes.

    mesh_e2e.py --bin build/bin --source . --work DIR --case NAME

Cases: wuson, bad_models. Standard library only; no timing thresholds."""

import glob
import json
import os
import shutil
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import farm_e2e as fe  # noqa: E402
from farm_e2e import Cluster, check  # noqa: E402
from texture_e2e import error_code, sha  # noqa: E402

MODELS = "/usr/share/assimp/models"


def mesh_scene(d, model, size=64, name="mesh.json"):
    """scenes/mesh.json with its shaders copied into d and the model copied
    to d/models/ (a path relative to the scene, as users write them)."""
    src = os.path.join(fe.ARGS.source, "scenes")
    os.makedirs(os.path.join(d, "models"), exist_ok=True)
    j = json.load(open(os.path.join(src, "mesh.json")))
    for s in j["shaders"].values():
        s["path"] = os.path.normpath(os.path.join(src, s["path"]))
    j["camera"]["width"] = j["camera"]["height"] = size
    j["render"]["tile"] = 16
    dst = os.path.join(d, "models", os.path.basename(model))
    if os.path.exists(model):
        shutil.copy(model, dst)
    j["objects"][1]["shape"]["file"] = "models/" + os.path.basename(model)
    path = os.path.join(d, name)
    with open(path, "w") as f:
        json.dump(j, f)
    return path


def case_wuson():
    with Cluster("wuson") as c:
        c.start_coordinator()
        tmps = c.start_workers_with_tmp(2)
        scene = mesh_scene(os.path.join(c.dir, "scene"), os.path.join(MODELS, "PLY", "Wuson.ply"))
        ref = fe.reference(scene, os.path.join(c.dir, "ref.exr"))
        out = os.path.join(c.dir, "farm.exr")
        r = c.relief("submit", scene, "--coordinator", c.url, "--wait", "-o", out, "-q")
        jid = r.stdout.split()[0]
        check(c.job(jid)["state"] == "done", "job not done")
        fe.assert_identical(out, ref)
        # The model shipped once, by hash; each worker that rendered a tile
        # holds it in its blob cache.
        want = sha(open(os.path.join(MODELS, "PLY", "Wuson.ply"), "rb").read())
        stored = os.path.join(c.data, "blobs", want[:2], want)
        check(os.path.exists(stored), "the coordinator has no blob " + want)
        held = 0
        for t in tmps:
            cache = os.path.join(t, "relief-worker-blobs-%d" % os.getuid())
            got = sorted(os.listdir(cache)) if os.path.isdir(cache) else []
            check(got in ([], [want]), "worker blob cache holds %s" % got)
            held += len(got)
        check(held >= 1, "no worker fetched the model")
        # The mesh is in the image: without its displacement it differs.
        j = json.load(open(scene))
        del j["objects"][1]["displacement"]
        plain = os.path.join(c.dir, "scene", "plain.json")
        json.dump(j, open(plain, "w"))
        check(not fe.identical(fe.reference(plain, os.path.join(c.dir, "plain.exr")), ref)[0],
              "the displacement changed nothing")


def bad_models(d):
    """(file, what its error must say) for models relief must refuse."""
    os.makedirs(d, exist_ok=True)
    made = {
        "huge_count.ply": (b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                           b"property float y\nproperty float z\nelement face 100000000\n"
                           b"property list uchar int vertex_indices\nend_header\n"
                           b"0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "declares 100000000 face"),
        # Assimp's triangulation asserts on it: the importer's child aborts.
        "abort.ply": (b"ply\nformat binary_little_endian 1.0\nelement vertex 3\n"
                      b"property float x\nproperty float y\nproperty float z\n"
                      b"element face 100000\nproperty list uchar int vertex_indices\n"
                      b"end_header\n" + b"\0" * 100100, "importer"),
        "nan.obj": (b"v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", "vertex 1 is (nan"),
        "index.obj": (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 99999999\n", "index"),
        "lines.obj": (b"v 0 0 0\nv 1 0 0\nl 1 2\n", "cannot read the model"),
    }
    out = []
    for name, (data, what) in made.items():
        p = os.path.join(d, name)
        open(p, "wb").write(data)
        out.append((p, what))
    for p in sorted(glob.glob(os.path.join(MODELS, "invalid", "*"))):
        if p.endswith(("empty.obj", "empty.ply")):
            out.append((p, "the file is empty"))
        elif p.endswith("malformed.obj"):
            out.append((p, "cannot read the model"))
        elif p.endswith(".obj") or p.endswith(".ply"):
            out.append((p, ""))  # any clear refusal or a render: never a crash
        else:
            out.append((p, "must be OBJ or PLY"))
    out.append((os.path.join(d, "missing.obj"), "cannot read"))
    return out


def case_bad_models():
    with Cluster("bad_models") as c:
        c.start_coordinator()
        # Two workers: the same fault on both is the job's (the coordinator's
        # poison rule fails it), not a worker's.
        c.start_workers_with_tmp(2)
        models = bad_models(os.path.join(c.dir, "bad"))
        refused = accepted = 0
        for i, (model, what) in enumerate(models):
            scene = mesh_scene(os.path.join(c.dir, "s%d" % i), model, size=16)
            r = c.relief("submit", scene, "--coordinator", c.url, "-q", check_rc=False)
            msg = r.stdout + r.stderr
            if what == "" and r.returncode == 0:
                accepted += 1  # a malformed model Assimp reads anyway (malformed2.obj)
                continue
            check(r.returncode != 0 and "objects[1].shape.file" in msg and what in msg,
                  "%s: exit %d, want a refusal naming objects[1].shape.file and %r:\n%s" %
                  (os.path.basename(model), r.returncode, what, msg))
            check("Traceback" not in msg and "terminate" not in msg, "crash text: " + msg)
            refused += 1
        check(refused >= len(models) - 1, "only %d of %d refused" % (refused, len(models)))
        st, _, body = c.api("GET", "/v1/jobs")
        check(st == 200 and len(json.loads(body)["jobs"]) == accepted,
              "a refused model made a job: %s" % body)
        # Around relief submit: a job whose mesh names no blob, or a blob the
        # coordinator lacks, is refused at POST /v1/jobs with the path.
        scene = mesh_scene(os.path.join(c.dir, "raw"), os.path.join(MODELS, "OBJ", "box.obj"))
        j = json.load(open(scene))
        for s in j["shaders"].values():
            s["source"] = open(s.pop("path")).read()
        st, _, body = c.api("POST", "/v1/jobs", json.dumps(j).encode())
        check(st == 400 and error_code(body) == "missing_blob" and b"objects[1].shape" in body,
              "a mesh without its blob: %d %s" % (st, body))
        j["objects"][1]["shape"].update({"blob": sha(b"absent"), "bytes": 6})
        st, _, body = c.api("POST", "/v1/jobs", json.dumps(j).encode())
        check(st == 400 and error_code(body) == "missing_blob", "an absent blob: %d %s" % (st, body))
        # A model the importer aborts on, uploaded by hand: the job fails with
        # the importer's error, the worker lives on.
        data = open(os.path.join(c.dir, "bad", "abort.ply"), "rb").read()
        st, _, _ = c.api("PUT", "/v1/blobs/" + sha(data), data, ctype="application/octet-stream")
        check(st in (200, 201), "PUT: %d" % st)
        j["objects"][1]["shape"].update({"file": "models/abort.ply", "blob": sha(data),
                                         "bytes": len(data)})
        st, _, body = c.api("POST", "/v1/jobs", json.dumps(j).encode())
        check(st == 201, "the job with a bad blob: %d %s" % (st, body))
        jid = json.loads(body)["id"]
        job = c.wait_state(jid)
        check(job["state"] == "failed" and "importer" in json.dumps(job),
              "the bad model's job: %s" % json.dumps(job)[:800])
        check(all(w.poll() is None for w in c.workers), "a worker died")
        # A good mesh job still renders, bit-identical.
        good = mesh_scene(os.path.join(c.dir, "good"), os.path.join(MODELS, "OBJ", "box.obj"),
                          size=32)
        ref = fe.reference(good, os.path.join(c.dir, "ref.exr"))
        out = os.path.join(c.dir, "farm.exr")
        c.relief("submit", good, "--coordinator", c.url, "--wait", "-o", out, "-q")
        fe.assert_identical(out, ref)


def main():
    return fe.run_cases(globals())


if __name__ == "__main__":
    sys.exit(main())
