#!/usr/bin/python3
"""Textures through the farm: scenes/terrain.json (a 2048 x 2048 16-bit
height map and a colour map, made by terrain_gen) rendered by real
relief-coordinator and relief-worker processes must be bit-identical to a
local `relief render`; and the blob store's attacks (docs/operations.md,
"Limits and hardening"): a wrong hash, an oversized blob, no auth, a job
naming a blob or a texture the coordinator lacks, and a blob damaged on a
worker's disk, each followed by a good job that must still finish.

    texture_e2e.py --bin build/bin --source . --work DIR --case NAME

Cases: terrain, blob_attacks. Standard library only; no timing thresholds."""

import hashlib
import json
import os
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import farm_e2e as fe  # noqa: E402
from farm_e2e import Cluster, check, http  # noqa: E402


def terrain_scene(d, size=96, tile=32, eye=None):
    """scenes/terrain.json and its shaders copied into d, its textures made
    there by terrain_gen (the full 2048 x 2048 height map), the image
    size x size; an entry for a texture no shader reads is added (it must
    not ship)."""
    src = os.path.join(fe.ARGS.source, "scenes")
    os.makedirs(d, exist_ok=True)
    for f in ("terrain.sl", "terrain_color.sl"):
        shutil.copy(os.path.join(src, f), d)
    tex = os.path.join(d, "textures")
    if not os.path.exists(os.path.join(tex, "terrain_height.tif")):
        r = subprocess.run([os.path.join(fe.ARGS.bin, "terrain_gen"), tex], capture_output=True,
                           text=True, timeout=fe.WAIT_S)
        check(r.returncode == 0, "terrain_gen failed: " + r.stderr)
    j = json.load(open(os.path.join(src, "terrain.json")))
    j["camera"]["width"] = j["camera"]["height"] = size
    j["render"]["tile"] = tile
    if eye:
        j["camera"]["eye"] = eye
    j["textures"]["textures/unused.png"] = {"wrap": "black"}
    path = os.path.join(d, "terrain.json")
    with open(path, "w") as f:
        json.dump(j, f)
    return path


def blob_files(d):
    return sorted(f for f in os.listdir(d) if len(f) == 64) if os.path.isdir(d) else []


def sha(b):
    return hashlib.sha256(b).hexdigest()


def error_code(body):
    try:
        return json.loads(body)["error"]["code"]
    except (ValueError, KeyError, TypeError):
        return None


def case_terrain():
    with Cluster("terrain") as c:
        c.start_coordinator()
        blobs = c.start_workers_with_tmp(2)
        scene = terrain_scene(os.path.join(c.dir, "scene"))
        ref = fe.reference(scene, os.path.join(c.dir, "ref.exr"))
        out = os.path.join(c.dir, "farm.exr")
        r = c.relief("submit", scene, "--coordinator", c.url, "--wait", "-o", out)
        jid = r.stdout.split()[0]
        check(c.job(jid)["state"] == "done", "job not done")
        fe.assert_identical(out, ref)
        # Only the two textures the shaders read shipped (unused.png does not
        # even exist), once each, by hash.
        want = sorted(sha(open(os.path.join(c.dir, "scene", "textures", f), "rb").read())
                      for f in ("terrain_height.tif", "terrain_color.png"))
        stored = blob_files(os.path.join(c.data, "blobs", want[0][:2])) + \
            blob_files(os.path.join(c.data, "blobs", want[1][:2]))
        check(sorted(set(stored)) == want, "coordinator blobs %s, want %s" % (stored, want))
        for b in blobs:
            got = blob_files(os.path.join(b, "relief-worker-blobs-%d" % os.getuid()))
            check(got in ([], want), "worker blob cache holds %s" % got)
        # The textures change the image: a render without them differs.
        j = json.load(open(scene))
        j["objects"][0]["surface"]["params"]["colormap"] = ""
        plain = os.path.join(c.dir, "scene", "plain.json")
        json.dump(j, open(plain, "w"))
        check(not fe.identical(fe.reference(plain, os.path.join(c.dir, "plain.exr")), ref)[0],
              "the colour texture changed nothing")


def case_blob_attacks():
    with Cluster("blob_attacks", client_token="ct", worker_token="wt",
                 coord_args=["--max-blob-bytes", "8000000"]) as c:
        c.start_coordinator()
        wtmp = os.path.join(c.dir, "wtmp")
        os.makedirs(wtmp)
        c.start_worker(env={"TMPDIR": wtmp})
        c.wait_workers(1)
        data = b"relief blob " * 100
        good = sha(data)
        # A wrong hash: the body hashes otherwise.
        st, _, body = c.api("PUT", "/v1/blobs/" + sha(b"other"), data, ctype="application/octet-stream")
        check(st == 400 and error_code(body) == "hash_mismatch", "wrong hash: %d %s" % (st, body))
        st, _, body = c.api("PUT", "/v1/blobs/NOTAHASH", data, ctype="application/octet-stream")
        check(st == 400 and error_code(body) == "bad_hash", "bad hash: %d %s" % (st, body))
        # Oversized: past --max-blob-bytes, refused before the body is read.
        big = b"x" * 8000001
        st, _, body = c.api("PUT", "/v1/blobs/" + sha(big), big, ctype="application/octet-stream")
        check(st == 413 and error_code(body) == "too_large" and b"--max-blob-bytes" in body,
              "oversized: %d %s" % (st, body[:200]))
        # No auth: PUT needs the client token, GET the worker token.
        st, _, body = c.api("PUT", "/v1/blobs/" + good, data, token=None,
                            ctype="application/octet-stream")
        check(st == 401, "PUT without a token: %d" % st)
        st, _, _ = c.api("PUT", "/v1/blobs/" + good, data, ctype="application/octet-stream")
        check(st == 201, "good PUT: %d" % st)
        st, _, _ = c.api("PUT", "/v1/blobs/" + good, data, ctype="application/octet-stream")
        check(st == 200, "second PUT of the same blob: %d" % st)
        st, _, _ = c.api("GET", "/v1/blobs/" + good)  # the client token
        check(st == 401, "GET with the client token: %d" % st)
        st, _, got = c.api("GET", "/v1/blobs/" + good, token="wt")
        check(st == 200 and got == data, "GET with the worker token: %d" % st)
        st, _, body = c.api("GET", "/v1/blobs/" + sha(b"never"), token="wt")
        check(st == 404 and error_code(body) == "blob_not_found", "missing blob: %d" % st)
        # A job naming a blob the coordinator lacks, and one naming a texture
        # it does not ship: refused at submission, with the name.
        scene = terrain_scene(os.path.join(c.dir, "scene"), size=64)
        j = json.load(open(scene))
        for s in j["shaders"].values():
            s["source"] = open(os.path.join(c.dir, "scene", s.pop("path"))).read()
        del j["textures"]["textures/unused.png"]
        j["textures"]["textures/terrain_height.tif"].update({"blob": sha(b"absent"), "bytes": 6})
        j["textures"]["textures/terrain_color.png"].update({"blob": good, "bytes": len(data)})
        st, _, body = c.api("POST", "/v1/jobs", json.dumps(j).encode())
        check(st == 400 and error_code(body) == "missing_blob" and
              b"textures/terrain_height.tif" in body, "missing blob: %d %s" % (st, body))
        del j["textures"]["textures/terrain_height.tif"]
        st, _, body = c.api("POST", "/v1/jobs", json.dumps(j).encode())
        check(st == 400 and error_code(body) == "missing_texture" and
              b"textures/terrain_height.tif" in body, "missing texture: %d %s" % (st, body))
        # A good textured job, then the same textures damaged on the worker's
        # disk: the worker finds it, fetches them again, and renders right.
        ref = fe.reference(scene, os.path.join(c.dir, "ref.exr"))
        out = os.path.join(c.dir, "farm.exr")
        c.relief("submit", scene, "--coordinator", c.url, "--wait", "-o", out, "-q")
        fe.assert_identical(out, ref)
        cache = os.path.join(wtmp, "relief-worker-blobs-%d" % os.getuid())
        files = blob_files(cache)
        check(len(files) == 2, "worker blob cache: %s" % files)
        for f in files:
            with open(os.path.join(cache, f), "r+b") as fh:
                fh.seek(100)
                b = fh.read(1)
                fh.seek(100)
                fh.write(bytes([b[0] ^ 0xFF]))
        scene2 = terrain_scene(os.path.join(c.dir, "scene2"), size=64, eye=[0.4, -0.8, 1.0])
        ref2 = fe.reference(scene2, os.path.join(c.dir, "ref2.exr"))
        out2 = os.path.join(c.dir, "farm2.exr")
        c.relief("submit", scene2, "--coordinator", c.url, "--wait", "-o", out2, "-q")
        fe.assert_identical(out2, ref2)
        log = open(c.logs[-1]).read()
        check(log.count("does not match its hash on disk") == 2,
              "the worker did not report the damaged blobs:\n" + log[-2000:])


def main():
    return fe.run_cases(globals())


if __name__ == "__main__":
    sys.exit(main())
