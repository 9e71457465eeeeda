#!/usr/bin/env python3
"""Renders every corpus shader that compiles (expected.tsv: ok) on a plane and
on a sphere, directly (range bounds, reduced affine) and as a fine
tessellation, and checks that the direct image has no NaN and that every
pixel's coverage (alpha) matches the tessellation's within 0.001.

render_expected.tsv records the shaders (FILE or FILE:plane / FILE:sphere) that
do not meet this, each with
what is checked instead: `message TEXT` (the direct render must print TEXT:
unbounded bounds leave the surface out), `max_differing_pixels N` (at most N
pixels per shape may differ: a regression guard, not a pass; README.md says
why they differ), or `skip REASON` (not rendered: bounds so loose that a
direct render takes minutes). --time-limit is a safety net only: running
past it is a failure, never an expected outcome.

A direct render that runs past --time-limit seconds fails too (or matches a
recorded "timed out" row): shaders with very loose bounds subdivide for long.

Usage: render_check.py --bin build/bin --work DIR [--only NAME] [--size 64] [--tess 512]
                       [--time-limit 120]
"""
import argparse
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))

CAMERAS = {
    # The unit patch seen at an angle, its four edges inside the frame.
    "plane": {"eye": [0.5, -1.0, 1.1], "look_at": [0.5, 0.45, 0.0], "up": [0, 0, 1],
              "fov_deg": 55},
    # The unit sphere, whole, with room around it.
    "sphere": {"eye": [0.0, -4.0, 1.5], "look_at": [0, 0, 0], "up": [0, 0, 1], "fov_deg": 40},
}
SHAPES = {
    "plane": {"type": "patch", "P": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]},
    "sphere": {"type": "sphere", "radius": 1, "zmin": -1, "zmax": 1, "thetamax": 360},
}


def table(name):
    rows = {}
    with open(os.path.join(HERE, name)) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            parts = line.rstrip("\n").split("\t")
            rows[parts[0]] = parts[1:]
    return rows


def scene(shader, shape, size):
    cam = dict(CAMERAS[shape], width=size, height=size, spp=1)
    return {
        "camera": cam,
        "render": {"tolerance_px": 0.05, "bounds": "reduced-affine", "geometry": "direct",
                   "shadows": False},
        "shaders": {"d": {"path": os.path.join(HERE, shader)}},
        "lights": [{"type": "distant", "from": [1, -1, 2], "to": [0, 0, 0], "intensity": 1},
                   {"type": "ambient", "intensity": 0.1}],
        "objects": [{"name": "o", "shape": SHAPES[shape], "displacement": {"shader": "d"}}],
        "outputs": ["rgba", "z"],
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--only", default="")
    ap.add_argument("--size", type=int, default=64)
    ap.add_argument("--tess", type=int, default=512)
    ap.add_argument("--time-limit", type=int, default=120, help="seconds per direct render")
    args = ap.parse_args()
    os.makedirs(args.work, exist_ok=True)
    relief = os.path.join(args.bin, "relief")
    diff = os.path.join(args.bin, "coverage_diff")
    compiles = [f for f, (status, *_rest) in table("expected.tsv").items() if status == "ok"]
    recorded = table("render_expected.tsv")
    failures, skipped = [], []
    for shader in sorted(compiles):
        if args.only and args.only not in shader:
            continue
        for shape in ("plane", "sphere"):
            tag = shader.replace("/", "_").replace(".sl", "") + "_" + shape
            path = os.path.join(args.work, tag + ".json")
            with open(path, "w") as f:
                json.dump(scene(shader, shape, args.size), f)
            direct, tess = (os.path.join(args.work, tag + s) for s in ("_direct.exr", "_tess.exr"))
            want = recorded.get(shader + ":" + shape, recorded.get(shader))
            if want is not None and want[0] == "skip":
                print(f"{tag}: skipped: {want[1]}", flush=True)
                skipped.append(tag)
                continue
            allowed = 0
            if want is not None and want[0] == "max_differing_pixels":
                allowed = int(want[1])
                want = None
            try:
                r = subprocess.run([relief, "render", path, "-o", direct], capture_output=True,
                                   text=True, timeout=args.time_limit)
                out = r.stdout + r.stderr
            except subprocess.TimeoutExpired:
                out = f"timed out after {args.time_limit} s"
                r = None
            if want is None and r is None:
                failures.append(f"{tag}: direct render {out}")
                print(f"{tag}: {out}", flush=True)
                continue
            if want is not None:
                ok = want[0] == "message" and want[1] in out
                print(f"{tag}: recorded failure {'seen' if ok else 'NOT seen'}: {want[1]!r}",
                      flush=True)
                if not ok:
                    failures.append(f"{tag}: expected {want[1]!r} in: {out.strip()[-300:]}")
                continue
            if r.returncode != 0:
                failures.append(f"{tag}: direct render failed: {out.strip()[-300:]}")
                continue
            r2 = subprocess.run([relief, "render", path, "-o", tess, "--geometry", "tessellate",
                                 "--tessellation", str(args.tess)], capture_output=True,
                                text=True, timeout=600)
            if r2.returncode != 0:
                failures.append(f"{tag}: tessellated render failed: {r2.stderr.strip()[-300:]}")
                continue
            d = subprocess.run([diff, direct, tess], capture_output=True, text=True)
            if d.returncode != 0:
                failures.append(f"{tag}: coverage_diff: {d.stderr.strip()}")
                continue
            stats = json.loads(d.stdout)
            print(f"{tag}: {json.dumps(stats)}", flush=True)
            if stats["nan_pixels"]:
                failures.append(f"{tag}: {stats['nan_pixels']} pixels with NaN")
            if stats["alpha_differs"] > allowed:
                failures.append(f"{tag}: {stats['alpha_differs']} of {stats['pixels']} pixels' "
                                f"coverage differs from the tessellation's by more than 0.001 "
                                f"(max {stats['max_alpha_diff']})")
            if stats["coverage"] == 0:
                failures.append(f"{tag}: nothing rendered")
    for f in failures:
        print("FAIL " + f)
    print(f"render_check: {len(failures)} failures, {len(skipped)} renders skipped as recorded")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
