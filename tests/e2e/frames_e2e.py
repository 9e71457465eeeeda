#!/usr/bin/python3
"""Frame sequences through the farm (issue 17): scenes/wave-anim.json (24
frames, keyframed camera and shader parameter, the shader global `time`)
reduced in size, rendered by a coordinator and two workers with
`relief submit --wait -o OUT.exr` (which writes OUT.0001.exr ...), and each
frame compared bit for bit with `relief render --frame N`.

    frames_e2e.py --bin build/bin --source . --work DIR --case NAME

Cases: sequence (the 24 frames), errors (bad frames and keyframes are
refused with their JSON path; a frame the job does not have is a 404).
Standard library only; no timing thresholds."""

import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import farm_e2e as fe  # noqa: E402
from farm_e2e import Cluster, check, error_of, identical  # noqa: E402


def anim_scene(path, size=64, tile=16, frames=None):
    """scenes/wave-anim.json at size x size, shader paths made absolute."""
    src = os.path.join(fe.ARGS.source, "scenes", "wave-anim.json")
    j = json.load(open(src))
    j["camera"]["width"] = j["camera"]["height"] = size
    j["render"]["tile"] = tile
    if frames:
        j["frames"].update(frames)
    for s in j["shaders"].values():
        s["path"] = os.path.normpath(os.path.join(os.path.dirname(src), s["path"]))
    with open(path, "w") as f:
        json.dump(j, f)
    return path, j


def render_frame(scene, frame, out):
    r = fe.subprocess.run([os.path.join(fe.ARGS.bin, "relief"), "render", scene, "--frame",
                           str(frame), "-o", out, "-q", "--threads", "1"],
                          capture_output=True, text=True, timeout=fe.WAIT_S * 2)
    check(r.returncode == 0, "relief render --frame %d failed: %s" % (frame, r.stderr))
    return out


def case_sequence():
    with Cluster("frames") as c:
        scene, j = anim_scene(os.path.join(c.dir, "wave-anim-64.json"))
        frames = list(range(j["frames"]["start"], j["frames"]["end"] + 1, j["frames"]["step"]))
        check(len(frames) == 24, "the scene has %d frames, not 24" % len(frames))
        c.start_coordinator()
        c.start_worker()
        c.start_worker()
        c.wait_workers(2)
        out = os.path.join(c.dir, "farm.exr")
        r = c.relief("submit", scene, "--coordinator", c.url, "--wait", "-o", out, "-q")
        jid = r.stdout.strip().splitlines()[-1]
        st = c.job(jid)
        check(st["state"] == "done", "job ended %s" % st["state"])
        check(st["frames"] == 24 and st["frame_start"] == 1 and st["frame_end"] == 24,
              "status frames: %s" % {k: st.get(k) for k in ("frames", "frame_start", "frame_end")})
        check(st["tiles_total"] == 24 * 16, "tiles_total %d, not 24 x 16" % st["tiles_total"])
        for f in frames:
            farm = os.path.join(c.dir, "farm.%04d.exr" % f)
            check(os.path.exists(farm), "relief submit --wait did not write " + farm)
            ref = render_frame(scene, f, os.path.join(c.dir, "ref.%04d.exr" % f))
            ok, msg = identical(farm, ref)
            check(ok, "frame %d: farm %s differs from relief render --frame %d: %s" %
                  (f, farm, f, msg))
        # The sequence moves: the first and last frames differ, and neither is
        # the unanimated start frame rendered for every tile.
        ok, _ = identical(os.path.join(c.dir, "farm.0001.exr"), os.path.join(c.dir, "farm.0024.exr"))
        check(not ok, "frames 1 and 24 are identical: nothing is animated")
        # The frame route serves the same bytes' image; a frame the job lacks is 404.
        code, _, body = c.api("GET", "/v1/jobs/%s/frames/25/image.exr" % jid)
        check(code == 404, "frame 25: HTTP %d" % code)
        code, _, body = c.api("GET", "/v1/jobs/%s/frames/7/image.png" % jid)
        check(code == 200 and body[:4] == b"\x89PNG", "frame 7 png: HTTP %d" % code)
        # Per frame, which workers rendered its tiles (the scheduler keeps a
        # worker on one frame's tiles where it can): reported, not asserted.
        code, _, body = c.api("GET", "/v1/jobs/%s/tiles" % jid)
        check(code == 200, "tiles: HTTP %d" % code)
        tiles = json.loads(body)["tiles"]
        check(sorted({t["frame"] for t in tiles}) == frames, "tiles' frames are wrong")
        split = sum(1 for f in frames if len({t["done_by"] for t in tiles if t["frame"] == f}) > 1)
        print("  24 frames bit-identical to relief render --frame N; %d of 24 frames were split "
              "between the two workers" % split)


def case_errors():
    with Cluster("frames-errors") as c:
        c.start_coordinator()
        base, j = anim_scene(os.path.join(c.dir, "wave-anim-err.json"), size=32, tile=16)

        def submit(mutate):
            k = json.loads(json.dumps(j))
            mutate(k)
            p = os.path.join(c.dir, "bad.json")
            with open(p, "w") as f:
                json.dump(k, f)
            return c.relief("submit", p, "--coordinator", c.url, "-q", check_rc=False)

        cases = [
            ("frames.end", lambda k: k["frames"].update({"end": 0}), "must be >= start"),
            ("frames.step", lambda k: k["frames"].update({"step": 0}), "must be >= 1"),
            ("camera.eye.keys[1]", lambda k: k["camera"]["eye"]["keys"].__setitem__(1, [0, [1, 2, 3]]),
             "frames must increase"),
            ("camera.eye.keys[1]",
             lambda k: k["camera"]["eye"]["keys"].__setitem__(1, [24, [1, 2]]), "same size"),
            ("objects[0].displacement.params.Km.interp",
             lambda k: k["objects"][0]["displacement"]["params"]["Km"].update({"interp": "cubic"}),
             "must be one of"),
        ]
        for path, mutate, words in cases:
            r = submit(mutate)
            check(r.returncode != 0, "%s: a bad scene was accepted" % path)
            check(path in r.stderr and words in r.stderr,
                  "%s: the error does not name it (%r): %s" % (path, words, r.stderr))
        # A frame the scene does not have, locally.
        r = fe.subprocess.run([os.path.join(fe.ARGS.bin, "relief"), "render", base, "--frame",
                               "30", "-o", os.path.join(c.dir, "x.exr"), "-q"],
                              capture_output=True, text=True, timeout=fe.WAIT_S)
        check(r.returncode != 0 and "frame 30" in r.stderr, "--frame 30: %s" % r.stderr)
        print("  bad frames and keyframes are refused with their JSON path")


def main():
    return fe.run_cases(globals())


if __name__ == "__main__":
    sys.exit(main())
