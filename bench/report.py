#!/usr/bin/env python3
"""The error-against-time report (docs/results/error-vs-time.md).

Run through bench/report.sh [--quick]. Every number in the report comes from
this one run, on this machine:

1. error against run time: scenes x methods (direct with three range domains
   at six tolerances; tessellation at N = 64 .. 4096), against a reference
   (direct affine at 0.02 px, Newton-refined), cross-checked against the
   finest tessellation; CSV, a markdown table and log-log plots;
2. stability on stiff and extreme cases (scenes/stress/): direct and
   tessellated, no crash or hang, no NaN/Inf, time, error, missed features;
3. the paper's experiments: boxes per ray and per image by range domain
   (Fig. 8), closest hit against all hits (Fig. 7), and the cache table
   (Table 2, from docs/results/cache.md);
4. what a scene does not need: DCE per pass, analytic undisplaced objects,
   shadow rays, shipping only the referenced shaders;
5. the summary: direct with its defaults against the coarsest tessellation
   of no worse mean depth error, time and memory ratios side by side, at
   512 x 512 (and the same summary from section 1's size), and the check of
   the certified error (the `err` channel) on every scene.

`--section mesh` runs the displaced-mesh study instead (scenes/mesh.json in
its own view and a close-up: direct at several tolerances against
tessellation at N = 1 .. 64 per model triangle edge; at the direct render's
error, the tessellation's N and geometry bytes against direct's, and the two
timed side by side), writing docs/results/error-vs-time-mesh.md, .csv, .png.

`--section summary` runs section 5 alone (its 512 x 512 part and the error
check there), writing docs/results/error-vs-time-summary.md instead of the
whole report.
"""
import argparse
import csv
import datetime
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.path.join(ROOT, "build", "bin")
RESULTS = os.path.join(ROOT, "docs", "results")


def load_scene(path):
    """A scene with its shader paths made absolute (so it can be rewritten
    anywhere)."""
    with open(path) as f:
        s = json.load(f)
    base = os.path.dirname(os.path.abspath(path))
    for sh in s.get("shaders", {}).values():
        if "path" in sh:
            sh["path"] = os.path.normpath(os.path.join(base, sh["path"]))
    # Texture names (string parameters naming a file beside the scene, and
    # the "textures" entries) made absolute the same way.
    def absolute(name):
        p = os.path.join(base, name)
        return os.path.normpath(p) if name and not os.path.isabs(name) and os.path.exists(p) else name
    for o in s.get("objects", []):
        for slot in ("displacement", "surface"):
            params = o.get(slot, {}).get("params", {})
            for k, v in params.items():
                if isinstance(v, str):
                    params[k] = absolute(v)
    # Model files (mesh shapes) likewise.
    for o in s.get("objects", []):
        shape = o.get("shape", {})
        if isinstance(shape.get("file"), str):
            shape["file"] = absolute(shape["file"])
    if "textures" in s:
        s["textures"] = {absolute(k): v for k, v in s["textures"].items()}
    return s


class Runner:
    def __init__(self, work, timeout):
        self.work = work
        self.timeout = timeout
        self.n = 0

    def render(self, scene, args, tag):
        """Renders `scene` (a dict) with extra CLI args; returns (exr, stats
        dict, status) where status is ok | error: ... | timeout."""
        self.n += 1
        sp = os.path.join(self.work, f"{tag}-{self.n}.json")
        exr = os.path.join(self.work, f"{tag}-{self.n}.exr")
        st = os.path.join(self.work, f"{tag}-{self.n}.stats.json")
        with open(sp, "w") as f:
            json.dump(scene, f)
        cmd = [os.path.join(BIN, "relief"), "render", sp, "-o", exr, "--stats", st, "-q"] + args
        try:
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=self.timeout)
        except subprocess.TimeoutExpired:
            return None, None, "timeout"
        if p.returncode != 0:
            return None, None, "error: " + (p.stderr.strip().splitlines() or ["?"])[-1][:200]
        with open(st) as f:
            stats = json.load(f)
        stats["stderr"] = p.stderr.strip()
        return exr, stats, "ok"


def footprint(scene):
    cam = scene["camera"]
    return 2 * math.tan(math.radians(cam.get("fov_deg", 40)) / 2) / min(cam["width"], cam["height"])


def camera_arg(scene):
    """The scene's camera for exr_compare --camera (the err check)."""
    cam = scene["camera"]
    vals = (list(cam.get("eye", [0, 0, 0])) + list(cam.get("look_at", [0, 0, -1])) +
            list(cam.get("up", [0, 1, 0])) + [cam.get("fov_deg", 40), cam.get("spp", 1)])
    return ",".join(repr(float(v)) for v in vals)


def compare(exr, ref, fp, scene=None):
    """exr_compare's metrics; with `scene`, the err check too (where both
    images have the err channel)."""
    cmd = [os.path.join(BIN, "exr_compare"), exr, ref, repr(fp), "--json"]
    if scene is not None:
        cmd += ["--camera", camera_arg(scene)]
    p = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return json.loads(p.stdout)


def with_err(scene):
    """The scene asking for the err channel too (the other channels are the
    same with or without it)."""
    outs = list(scene.get("outputs", ["rgba", "z", "n", "cost"]))
    if "err" not in outs:
        outs.append("err")
    scene["outputs"] = outs
    return scene


def median_time(runner, scene, args, tag, reps):
    """Renders `reps` times; the last image, its stats, and the median time."""
    times, exr, stats, status = [], None, None, "ok"
    for _ in range(reps):
        exr, stats, status = runner.render(scene, args, tag)
        if status != "ok":
            print(f"[render] {tag} {' '.join(args)}: {status}", file=sys.stderr, flush=True)
            return None, None, status, None
        times.append(stats["time_s"])
    return exr, stats, status, statistics.median(times)


# ---------------------------------------------------------------- section 1
SECTION1_KEYS = ["scene", "size", "method", "param", "status", "time_s", "peak_rss_bytes",
                 "geometry_bytes", "range_evals", "depth_mean_px", "depth_p99_px",
                 "depth_max_px", "depth_max_interior_px", "normal_mean_deg", "normal_max_deg",
                 "rmse", "psnr_db", "hit_miss_differ", "nonfinite_rgba", "err_max_px",
                 "err_mean_px", "err_checked", "err_violations", "err_max_ratio"]


def sweep(runner, scene, name, cfg, rows):
    """One scene's renders of section 1 (and of the mesh study): a
    reference, direct in every range domain at every tolerance of
    cfg["domains"], then the tessellations of cfg["tess"] upwards while the
    memory allows. Appends a row per render to `rows`; returns the
    reference (exr, stats, time) and the finest tessellation that ran (N,
    peak RSS, metrics), or None for the reference where it failed."""
    fp = footprint(scene)
    ref, ref_stats, status, ref_t = median_time(
        runner, scene, ["--bounds", cfg["ref_bounds"], "--tolerance", str(cfg["ref_tol"])],
        name + "-ref", 1)
    if status != "ok":
        print(f"{name}: reference failed: {status}", file=sys.stderr)
        return None, None
    methods = []
    for dom, tols in cfg["domains"].items():
        for tol in tols:
            methods.append((f"direct-{dom}", tol, ["--bounds", dom, "--tolerance", str(tol)]))
    for n in cfg["tess"]:
        methods.append(("tessellate", n, ["--geometry", "tessellate", "--tessellation", str(n)]))
    finest = None  # the finest tessellation that ran: (N, peak RSS, metrics)
    for method, param, args in methods:
        if method == "tessellate" and finest:
            # "Where memory allows": the mesh grows as N^2; a run whose
            # predicted peak passes the limit is skipped, not swapped.
            need = finest[1] * (param / finest[0]) ** 2
            if need > cfg["mem_limit"]:
                rows.append({"scene": name, "size": cfg["size"], "method": method,
                             "param": param,
                             "status": f"skipped: needs about {need / 2**30:.0f} GiB"})
                print(f"[error-vs-time] {name} {method} {param}: skipped (memory)", flush=True)
                continue
        exr, stats, status, t = median_time(runner, scene, args, f"{name}-{method}", cfg["reps"])
        row = {"scene": name, "size": cfg["size"], "method": method, "param": param,
               "status": status, "args": args, "exr": exr}
        if status == "ok":
            m = compare(exr, ref, fp, scene)
            row.update({"time_s": t, "peak_rss_bytes": stats["peak_rss_bytes"],
                        "geometry_bytes": stats["geometry_bytes"],
                        "range_evals": stats["range_evals"],
                        "cache_peak_bytes": stats.get("cache", {}).get("peak_bytes"),
                        "err_max_px": stats.get("err_max_px"),
                        "err_mean_px": stats.get("err_mean_px"), **m})
            if method == "tessellate":
                finest = (param, stats["peak_rss_bytes"], m)
        rows.append(row)
        print(f"[error-vs-time] {name} {method} {param}: {status} "
              f"{row.get('time_s', 0):.2f} s depth mean {row.get('depth_mean_px', float('nan')):.3f} px",
              flush=True)
    return (ref, ref_stats, ref_t), finest


def write_csv(name, rows, keys):
    with open(os.path.join(RESULTS, name), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow(r)


def method_table(out, sub):
    """Section 1's table of one scene's rows."""
    out.append("| method | tol px / N | time s | peak RSS MiB | geometry KiB | range evals | "
               "depth mean px | p99 | max | max interior | normal deg | PSNR dB | hit/miss |")
    out.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in sub:
        if r["status"] != "ok":
            out.append(f"| {r['method']} | {r['param']} | {r['status']} | | | | | | | | | | |")
            continue
        out.append(
            f"| {r['method']} | {r['param']} | {r['time_s']:.2f} | "
            f"{r['peak_rss_bytes'] / 2**20:.0f} | {r['geometry_bytes'] / 1024:.1f} | "
            f"{r['range_evals']} | {r['depth_mean_px']:.3f} | {r['depth_p99_px']:.3f} | "
            f"{r['depth_max_px']:.2f} | {r['depth_max_interior_px']:.2f} | "
            f"{r['normal_mean_deg']:.2f} | {r['psnr_db']:.1f} | "
            f"{r['hit_miss_differ']:.4f} |")
    out.append("")


def error_vs_time(runner, cfg, out):
    rows = []
    cross = []
    for name in cfg["scenes"]:
        scene = with_err(load_scene(os.path.join(ROOT, "scenes", name + ".json")))
        scene["camera"]["width"] = scene["camera"]["height"] = cfg["size"]
        ref, finest = sweep(runner, scene, name, cfg, rows)
        if finest:
            cross.append((name, finest[0], finest[2]))
    write_csv(cfg.get("csv", "error-vs-time.csv"), rows, SECTION1_KEYS)
    plots = plot(rows, cfg)
    out.append("## 1. Error against run time\n")
    out.append(f"Scenes at {cfg['size']}x{cfg['size']}, one thread per core, "
               f"time the median of {cfg['reps']} (`time_s` of `--stats`: compilation, BVH build, "
               f"any tessellation, the render). Reference: direct {cfg['ref_bounds']} at "
               f"{cfg['ref_tol']} px with Newton refinement. Depth error is |Z - Z_ref| in pixel "
               "footprints over pixels both hit. `max interior` leaves out silhouette pixels "
               "(a miss in the 3 x 3 neighbourhood of either image, or the reference's 1/Z not "
               "smooth there): at a silhouette a ray within the tolerance of an edge may hit it in "
               "one image and the surface far behind in the other, so `max` there measures the "
               "edge's position, not the depth. `hit/miss` is the share of pixels whose coverage "
               "differs from the reference (missed or invented silhouettes); normal error in "
               "degrees; colour by OpenImageIO's compare. A tessellation whose peak memory, "
               f"extrapolated as N^2 from the previous N, would pass {cfg['mem_limit'] / 2**30:.0f} "
               f"GiB is skipped (`--mem-limit-gib`). Raw: `docs/results/{cfg.get('csv', 'error-vs-time.csv')}`.\n")
    out.append("Cross-check of the reference against the finest tessellation:\n")
    out.append("| scene | N | depth mean px | p99 | hit/miss | normal mean deg | PSNR dB |")
    out.append("|---|---|---|---|---|---|---|")
    for name, n, m in cross:
        out.append(f"| {name} | {n} | {m['depth_mean_px']:.3f} | {m['depth_p99_px']:.3f} | "
                   f"{m['hit_miss_differ']:.4f} | {m['normal_mean_deg']:.2f} | {m['psnr_db']:.1f} |")
    out.append("")
    for name in cfg["scenes"]:
        sub = [r for r in rows if r["scene"] == name]
        if not sub:
            continue
        out.append(f"### {name}\n")
        if name in plots:
            out.append(f"![{name}: depth error against time]({plots[name]})\n")
        method_table(out, sub)
    return rows


def plot(rows, cfg):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib missing: no plots", file=sys.stderr)
        return {}
    files = {}
    for name in cfg["scenes"]:
        sub = [r for r in rows if r["scene"] == name and r["status"] == "ok"]
        if not sub:
            continue
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        for method in sorted({r["method"] for r in sub}):
            pts = sorted((r["time_s"], r["depth_mean_px"], r["hit_miss_differ"]) for r in sub
                         if r["method"] == method)
            xs = [p[0] for p in pts]
            # log-log: a zero error is drawn at the floor 1e-4.
            ax[0].plot(xs, [max(p[1], 1e-4) for p in pts], marker="o", label=method)
            ax[1].plot(xs, [max(p[2], 1e-5) for p in pts], marker="o", label=method)
        for a, label in ((ax[0], "mean depth error (px footprints)"),
                         (ax[1], "hit/miss differing pixels (share)")):
            a.set_xscale("log")
            a.set_yscale("log")
            a.set_xlabel("time (s)")
            a.set_ylabel(label)
            a.grid(True, which="both", alpha=0.3)
        ax[0].legend(fontsize=7)
        fig.suptitle(f"{name} at {cfg['size']}x{cfg['size']}: error against time")
        fig.tight_layout()
        fn = f"error-vs-time-{name}.png"
        fig.savefig(os.path.join(RESULTS, fn), dpi=90)
        plt.close(fig)
        files[name] = fn
    return files


# ---------------------------------------------------------------- section 2
def stress(runner, cfg, out):
    d = os.path.join(ROOT, "scenes", "stress")
    names = sorted(f[:-5] for f in os.listdir(d) if f.endswith(".json"))
    out.append("## 2. Stability on stiff and extreme cases\n")
    out.append(f"Each scene of `scenes/stress/` at its own resolution, direct (reduced-affine, "
               f"0.5 px) and tessellated (N = {cfg['stress_tess']}), against direct {cfg['ref_bounds']} at "
               f"{cfg['stress_ref_tol']} px. A render is stopped after {runner.timeout} s "
               "(a hang). `non-finite` counts NaN/Inf values in R G B A; `unresolved` the cells "
               "whose bound stayed unbounded or NaN (left out, with a warning); `hit/miss` the "
               "share of pixels whose coverage differs from the reference (missed features); "
               "`max interior` the depth maximum away from silhouettes (section 1).\n")
    out.append("| case | method | status | time s | non-finite | unresolved | depth mean px | "
               "max | max interior | hit/miss |")
    out.append("|---|---|---|---|---|---|---|---|---|---|")
    rows = []
    for name in names:
        scene = load_scene(os.path.join(d, name + ".json"))
        fp = footprint(scene)
        ref, _, rstatus, _ = median_time(
            runner, scene, ["--bounds", cfg["ref_bounds"], "--tolerance", str(cfg["stress_ref_tol"])],
            f"stress-{name}-ref", 1)
        for method, args in (("direct", []),
                             ("tessellate", ["--geometry", "tessellate", "--tessellation",
                                             str(cfg["stress_tess"])])):
            exr, stats, status, t = median_time(runner, scene, args, f"stress-{name}-{method}", 1)
            row = {"case": name, "method": method, "status": status}
            if status == "ok" and rstatus == "ok":
                m = compare(exr, ref, fp)
                row.update(m)
                row["time_s"] = t
                row["unresolved"] = stats.get("unresolved_cells", 0)
                out.append(f"| {name} | {method} | ok | {t:.2f} | {m['nonfinite_rgba']} | "
                           f"{row['unresolved']} | {m['depth_mean_px']:.3f} | "
                           f"{m['depth_max_px']:.2f} | {m['depth_max_interior_px']:.2f} | "
                           f"{m['hit_miss_differ']:.4f} |")
            else:
                why = status if status != "ok" else "reference: " + rstatus
                out.append(f"| {name} | {method} | {why} | | | | | | | |")
            rows.append(row)
            print(f"[stress] {name} {method}: {status}", flush=True)
    out.append("")
    return rows


# ---------------------------------------------------------------- section 3
def paper(runner, cfg, out):
    out.append("## 3. The paper's experiments\n")
    scene = load_scene(os.path.join(ROOT, "scenes", "ufo.json"))
    scene["camera"]["width"] = scene["camera"]["height"] = cfg["size"]
    scene["render"]["shadows"] = False  # primary rays only: boxes per camera ray
    w = cfg["size"]
    cx = cy = w // 2
    out.append("### Fig. 8: boxes by range domain (ufo)\n")
    out.append(f"ufo at {w}x{w}, primary rays only, tolerance 0.5 px, no box cache. `one ray` is the centre "
               f"pixel ({cx}, {cy}) rendered alone (`--crop`); `image` the whole frame. The paper "
               "found interval arithmetic needed about an order of magnitude more boxes than "
               "affine arithmetic.\n")
    out.append("| domain | boxes, one ray | boxes, image | time s | ns per box | boxes vs affine |")
    out.append("|---|---|---|---|---|---|")
    res = {}
    for dom in ("interval", "affine", "reduced-affine"):
        # No box cache: every box is evaluated, so time per box is the cost
        # of one range evaluation and its slab test.
        _, one, s1, _ = median_time(runner, scene, ["--bounds", dom, "--cache", "0", "--crop",
                                                    f"{cx},{cy},{cx + 1},{cy + 1}"],
                                    f"fig8-{dom}-ray", 1)
        _, img, s2, t = median_time(runner, scene, ["--bounds", dom, "--cache", "0"],
                                    f"fig8-{dom}", cfg["reps"])
        if s1 != "ok" or s2 != "ok":
            out.append(f"| {dom} | {s1} | {s2} | | | |")
            continue
        res[dom] = (one["boxes_tested"], img["boxes_tested"], t)
    for dom, (one, img, t) in res.items():
        ratio = img / res["affine"][1] if "affine" in res and res["affine"][1] else float("nan")
        out.append(f"| {dom} | {one} | {img} | {t:.2f} | {1e9 * t / max(img, 1):.0f} | "
                   f"{ratio:.2f}x |")
    out.append("")
    out.append("### Fig. 7: closest hit against all hits\n")
    out.append("The same ufo view without the box cache (`--cache 0`, so every box is evaluated): "
               "front to back with pruning beyond the closest hit, against visiting every cell "
               "that may hold a hit (`--all-hits`). The paper's Fig. 7 shows the boxes one ray "
               "generates in each mode.\n")
    out.append("| domain | mode | boxes, one ray | boxes, image | time s |")
    out.append("|---|---|---|---|---|")
    for dom in ("reduced-affine", "interval"):
        for mode, extra in (("closest hit", []), ("all hits", ["--all-hits"])):
            base = ["--bounds", dom, "--cache", "0"] + extra
            _, one, s1, _ = median_time(runner, scene, base + ["--crop", f"{cx},{cy},{cx + 1},{cy + 1}"],
                                        f"fig7-{dom}-{mode}-ray", 1)
            _, img, s2, t = median_time(runner, scene, base, f"fig7-{dom}-{mode}", 1)
            if s1 != "ok" or s2 != "ok":
                out.append(f"| {dom} | {mode} | {s1} | {s2} | |")
                continue
            out.append(f"| {dom} | {mode} | {one['boxes_tested']} | {img['boxes_tested']} | {t:.2f} |")
    out.append("")
    out.append("### Table 2: time against cache size\n")
    cache = os.path.join(RESULTS, "cache.csv")
    if os.path.exists(cache):
        out.append("From `docs/results/cache.csv`, produced by `bench/cache_bench.sh` (its own "
                   "run; `docs/results/cache.md` has every policy and ray order). Here: the "
                   "default policy and order (clock, hilbert), ratios to the unlimited cache of "
                   "the same run.\n")
        rows = list(csv.DictReader(open(cache)))
        unl = {(r["set"], r["scene"], r["size"], r["threads"], r["order"]): r for r in rows
               if r["cache_bytes"] == "unlimited"}
        out.append("| scene | size | threads | cache bytes | time x unlimited | "
                   "evaluations x unlimited | hit rate |")
        out.append("|---|---|---|---|---|---|---|")
        for r in rows:
            if r["order"] != "hilbert" or r["policy"] not in ("clock", "-"):
                continue
            u = unl.get((r["set"], r["scene"], r["size"], r["threads"], r["order"]))
            if not u:
                continue
            hits, misses = int(r["hits"]), int(r["misses"])
            out.append(f"| {r['scene']} | {r['size']} | {r['threads']} | {r['cache_bytes']} | "
                       f"{float(r['time_s']) / float(u['time_s']):.2f} | "
                       f"{int(r['range_evals']) / int(u['range_evals']):.2f} | "
                       f"{hits / max(hits + misses, 1):.3f} |")
        out.append("")
    else:
        out.append("Not available: `docs/results/cache.md` does not exist yet.\n")
    return res


# ---------------------------------------------------------------- section 4
def savings(runner, cfg, out):
    out.append("## 4. What a scene does not need\n")
    # DCE per pass.
    p = subprocess.run([os.path.join(BIN, "dce_bench"), str(cfg["dce_iters"])],
                       capture_output=True, text=True, check=True)
    rows = list(csv.DictReader(p.stdout.splitlines()))
    out.append("### Dead-code elimination per pass\n")
    out.append("The bounding pass needs P only; its tape is the full tape with everything else "
               "(N, calculatenormal, its derivative chain) removed. Newton, and the surface "
               "samples of the wall and NaN tests, need P and its parameter derivatives only: "
               "they run the same bounding tape in Dual numbers, not the hit tape (P and N), "
               "which only the shading normal needs. Time of one reduced-affine box evaluation "
               "and of one Newton step's Dual evaluation on each tape, best of 5 runs of "
               f"{cfg['dce_iters']} (`build/bin/dce_bench`).\n")
    out.append("| shader | full tape | bound tape | full ns/box | bound ns/box | saved | "
               "hit tape | hit ns/Newton step | bound ns/Newton step | saved |")
    out.append("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        full, bound = float(r["full_ns"]), float(r["bound_ns"])
        hd, bd = float(r["hit_dual_ns"]), float(r["bound_dual_ns"])
        out.append(f"| {r['shader']} | {r['full_len']} | {r['bound_len']} | {full:.0f} | "
                   f"{bound:.0f} | {100 * (1 - bound / full):.0f}% | {r['hit_len']} | {hd:.0f} | "
                   f"{bd:.0f} | {100 * (1 - bd / hd):.0f}% |")
    out.append("")
    # Analytic intersection of undisplaced objects.
    scene = load_scene(os.path.join(ROOT, "scenes", "multi.json"))
    scene["camera"]["width"] = scene["camera"]["height"] = cfg["size"]
    forced = json.loads(json.dumps(scene))
    forced.setdefault("shaders", {})["__none"] = {"source": "displacement none() { }"}
    n_undisplaced = 0
    for o in forced["objects"]:
        if not o.get("displacement", {}).get("shader"):
            o["displacement"] = {"shader": "__none"}
            n_undisplaced += 1
    out.append("### Analytic intersection of undisplaced objects\n")
    if n_undisplaced == 0:
        out.append("multi.json has no undisplaced object; not measured.\n")
    else:
        _, a, s1, ta = median_time(runner, scene, [], "analytic", cfg["reps"])
        exr_b, b, s2, tb = median_time(runner, forced, [], "forced-range", cfg["reps"])
        if s1 == "ok" and s2 == "ok":
            out.append(f"multi at {cfg['size']}x{cfg['size']}: its {n_undisplaced} undisplaced "
                       "object(s) intersected exactly, against the same objects given an empty "
                       "displacement shader (so they go through range boxes).\n")
            out.append("| variant | time s | range evals |")
            out.append("|---|---|---|")
            out.append(f"| analytic | {ta:.2f} | {a['range_evals']} |")
            out.append(f"| through range boxes | {tb:.2f} | {b['range_evals']} |")
            out.append(f"\nSaved: {100 * (1 - ta / tb):.0f}% of the time, "
                       f"{b['range_evals'] - a['range_evals']} range evaluations.\n")
        else:
            out.append(f"Not measured: analytic {s1}, through range boxes {s2}.\n")
    # Shadow rays.
    scene = load_scene(os.path.join(ROOT, "scenes", "wave.json"))
    scene["camera"]["width"] = scene["camera"]["height"] = cfg["size"]
    on = json.loads(json.dumps(scene))
    on["render"]["shadows"] = True
    off = json.loads(json.dumps(scene))
    off["render"]["shadows"] = False
    # The same scene with a surface shader that reads no light.
    dark = json.loads(json.dumps(on))
    dark["shaders"]["__constant"] = {"source": "surface constant() { Oi = Os; Ci = Os * Cs; }"}
    for o in dark["objects"]:
        o["surface"] = {"shader": "__constant"}
    _, a, s1, ta = median_time(runner, on, [], "shadows-on", cfg["reps"])
    _, b, s2, tb = median_time(runner, off, [], "shadows-off", cfg["reps"])
    _, c, s3, tc = median_time(runner, dark, [], "shadows-unread", cfg["reps"])
    out.append("### Shadow rays\n")
    if s1 == "ok" and s2 == "ok" and s3 == "ok":
        out.append(f"wave at {cfg['size']}x{cfg['size']}: a scene with `shadows: false` traces no "
                   "shadow ray; an ambient light never does; a light behind the surface "
                   "(N.L <= 0) casts none; nor does a light whose `Cl` the surface shader never "
                   "reads (the last row: wave with a constant surface shader, shadows on).\n")
        out.append("| shadows | time s | rays | boxes tested | range evals |")
        out.append("|---|---|---|---|---|")
        out.append(f"| on | {ta:.2f} | {a['rays']} | {a['boxes_tested']} | {a['range_evals']} |")
        out.append(f"| off | {tb:.2f} | {b['rays']} | {b['boxes_tested']} | {b['range_evals']} |")
        out.append(f"| on, light unread | {tc:.2f} | {c['rays']} | {c['boxes_tested']} | "
                   f"{c['range_evals']} |")
        out.append("")
    else:
        out.append(f"Not measured: on {s1}, off {s2}, light unread {s3}.\n")
    # Shipping only the referenced shaders.
    out.append("### Shipping only the referenced shaders\n")
    out.append("What a farm job carries: the scene with only the shaders its objects use "
               "inline (what `relief::job::inline_scene` ships), against shipping the whole stock "
               "library (`shaders/lib`) with it. Computed from the scene and shader files: JSON "
               "bytes.\n")
    out.append("| scene | declared shaders | used | bytes, all inline | bytes, used only |")
    out.append("|---|---|---|---|---|")
    for name in cfg["scenes"]:
        s = load_scene(os.path.join(ROOT, "scenes", name + ".json"))
        used = set()
        for o in s["objects"]:
            for slot in ("displacement", "surface"):
                if o.get(slot, {}).get("shader"):
                    used.add(o[slot]["shader"])
        lib = {}
        for k, sh in s.get("shaders", {}).items():
            src = sh.get("source")
            if src is None:
                with open(sh["path"]) as f:
                    src = f.read()
            lib[k] = src
        # A scene file names only what it might use; the stock library
        # (shaders/lib) is what a job would carry if nothing were left out.
        stock = {}
        libdir = os.path.join(ROOT, "shaders", "lib")
        for f in sorted(os.listdir(libdir)):
            with open(os.path.join(libdir, f)) as fh:
                stock[f] = fh.read()
        all_bytes = len(json.dumps({**s, "shaders": {k: {"source": v} for k, v in stock.items()}}))
        used_bytes = len(json.dumps({**s, "shaders": {k: {"source": lib[k]} for k in used}}))
        out.append(f"| {name} | {len(lib)} | {len(used)} | {all_bytes} | {used_bytes} |")
    out.append("")


# ---------------------------------------------------------------- section 5
def matching(direct, tess_rows):
    """The coarsest tessellation row of no worse mean depth error than
    `direct`, or (None, the finest) when none is as good."""
    ok = sorted((r for r in tess_rows if r.get("status") == "ok"), key=lambda r: r["param"])
    for r in ok:
        if r["depth_mean_px"] <= direct["depth_mean_px"]:
            return r, None
    return None, (ok[-1] if ok else None)


def extrapolated(direct, tess_rows):
    """Where no tessellation matched: the N whose mean depth error would
    equal direct's and its time, each extended as a power of N from the two
    finest tessellations that ran (error ~ N^-p, time ~ N^q). An estimate,
    not a measurement; None when the two do not both fall and rise."""
    ok = sorted((r for r in tess_rows if r.get("status") == "ok"), key=lambda r: r["param"])
    if len(ok) < 2 or direct["depth_mean_px"] <= 0:
        return None
    a, b = ok[-2], ok[-1]
    if min(a["depth_mean_px"], b["depth_mean_px"], a["time_s"], b["time_s"]) <= 0:
        return None
    span = math.log(b["param"] / a["param"])
    p = math.log(a["depth_mean_px"] / b["depth_mean_px"]) / span
    q = math.log(b["time_s"] / a["time_s"]) / span
    if p <= 0 or q <= 0:
        return None
    n = b["param"] * (b["depth_mean_px"] / direct["depth_mean_px"]) ** (1 / p)
    return {"n": n, "time_s": b["time_s"] * (n / b["param"]) ** q, "p": p, "q": q}


def extrapolated_cell(direct, match, tess_rows):
    if match:
        return ""
    e = extrapolated(direct, tess_rows)
    if e is None:
        return "n/a"
    return (f"N ~ {e['n']:,.0f} (error ~ N^-{e['p']:.2f}, time ~ N^{e['q']:.2f}): "
            f"~{direct['time_s'] / e['time_s']:.3f}x")


def extrapolated_fields(direct, match, tess_rows):
    e = None if match else extrapolated(direct, tess_rows)
    if e is None:
        return {}
    return {"extrapolated_n": round(e["n"]), "extrapolated_time_ratio": direct["time_s"] / e["time_s"]}


def ratio_cells(direct, match, finest):
    """Time and memory ratios (direct / tessellation) as table cells: `<=`
    where no tessellation matched and the finest stands in (a matching one
    would be finer, slower and larger)."""
    other = match or finest
    if other is None:
        return "none ran", "", "", ""
    mark = "" if match else "<= "
    n = f"{other['param']}" if match else f"none up to {other['param']}"
    t = f"{mark}{direct['time_s'] / other['time_s']:.2f}x"
    g = f"{mark}{direct['geometry_bytes'] / max(other['geometry_bytes'], 1):.3f}"
    return n, f"{other['time_s']:.3f}", t, g


def err_check_cells(r):
    if "err_checked" not in r:
        return "n/a", "", ""
    return (f"{r['err_checked']}", f"{r['err_violations']}", f"{r['err_max_ratio']:.3g}")


def summary_from_section1(rows, cfg, out):
    """The summary at section 1's size, from its rows (medians of
    `reps`, taken in turn rather than side by side), and the err check of
    every direct render there."""
    size = cfg["size"]
    out.append(f"### At {size} x {size}, from section 1\n")
    out.append(f"Direct with the scenes' defaults (reduced-affine, 0.5 px) against the coarsest "
               f"tessellation of section 1 (N = {', '.join(str(n) for n in cfg['tess'])}) whose "
               "mean depth error is no worse; ratios are direct / tessellation (time below 1 "
               "means direct is faster), geometry is `geometry_bytes`.\n")
    out.append("| scene | direct s | direct depth mean px | tessellation N | tess s | "
               "time ratio | geometry ratio | where none matched: extrapolated |")
    out.append("|---|---|---|---|---|---|---|---|")
    for name in cfg["summary_scenes"]:
        direct = [r for r in rows if r["scene"] == name and r["method"] == "direct-reduced-affine"
                  and r["param"] == 0.5 and r["status"] == "ok"]
        if not direct:
            out.append(f"| {name} | not run | | | | | | |")
            continue
        d = direct[0]
        tess = [r for r in rows if r["scene"] == name and r["method"] == "tessellate"]
        match, finest = matching(d, tess)
        n, tt, t, g = ratio_cells(d, match, finest)
        out.append(f"| {name} | {d['time_s']:.3f} | {d['depth_mean_px']:.4f} | {n} | {tt} | {t} | "
                   f"{g} | {extrapolated_cell(d, match, tess)} |")
    out.append("")
    out.append("### The certified error, checked (section 1's renders)\n")
    out.append("Every direct render of section 1 against its reference, both with the `err` "
               "channel (docs/render.md): on interior pixels the two hits' distance along the "
               "normal, |Z - Z_ref| x |cos(ray, N)| in footprints, must not exceed `err` plus the "
               "reference's own `err` (after the float rounding of both Z values; "
               "`bench/exr_compare --camera`). `violations` must be 0; `max ratio` is the "
               "largest distance / bound. Tessellated renders have no bound (`err` is NaN) and "
               "are not checked.\n")
    out.append("| scene | direct renders | pixels checked | violations | max ratio | at (method, "
               "tol) | err max px | err mean px (default render) |")
    out.append("|---|---|---|---|---|---|---|---|")
    for name in cfg["scenes"]:
        sub = [r for r in rows if r["scene"] == name and r["method"].startswith("direct")
               and r["status"] == "ok" and "err_checked" in r]
        if not sub:
            out.append(f"| {name} | 0 | | | | | | |")
            continue
        worst = max(sub, key=lambda r: r["err_max_ratio"])
        dflt = [r for r in sub if r["method"] == "direct-reduced-affine" and r["param"] == 0.5]
        emax = max((r["err_max_px"] for r in sub if r.get("err_max_px") is not None), default=0)
        emean = f"{dflt[0]['err_mean_px']:.3g}" if dflt and dflt[0].get("err_mean_px") is not None else ""
        out.append(f"| {name} | {len(sub)} | {sum(r['err_checked'] for r in sub)} | "
                   f"{sum(r['err_violations'] for r in sub)} | {worst['err_max_ratio']:.3g} | "
                   f"{worst['method']} {worst['param']} | {emax:.3g} | {emean} |")
    out.append("")


def summary_side_by_side(runner, cfg, out):
    """The summary at cfg["summary_size"] (512): per scene a reference, direct
    with its defaults, the coarsest tessellation of no worse mean depth error
    (searched upwards), then the two timed side by side, in turn."""
    size = cfg["summary_size"]
    rows = []
    out.append(f"### At {size} x {size}, side by side\n")
    out.append(f"Per scene: a reference (direct {cfg['ref_bounds']} at {cfg['summary_ref_tol']} "
               "px), direct with the scene's defaults (reduced-affine, 0.5 px), and tessellations "
               f"at N = {', '.join(str(n) for n in cfg['summary_tess'])} in turn until one's mean "
               "depth error is no worse than direct's (the coarsest such N). The two are then "
               f"rendered {cfg['reps']} time(s) each, alternately, and the median `time_s` of "
               "each gives the ratio (direct / tessellation; below 1, direct is faster; the "
               "tessellation's time includes its sampling and BVH build). Geometry is "
               "`geometry_bytes` (direct: the BVH and the box cache's peak; tessellation: BVH "
               "and mesh). `<=` marks a scene where no N matched: the finest stands in, and a "
               "matching one would be finer, slower and larger. The err columns check the "
               "direct render's certified error against the reference (see below). The last "
               "column, where no N matched, extends the two finest tessellations' error and "
               "time as powers of N to the N that would match, and gives the time ratio "
               "against it: an estimate, not a measurement.\n")
    out.append("| scene | direct s | depth mean px | tessellation N | its depth mean px | tess s | "
               "time ratio | geometry ratio | peak RSS MiB (d / t) | err checked | violations | "
               "max ratio | where none matched: extrapolated |")
    out.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name in cfg["summary_scenes"]:
        scene = with_err(load_scene(os.path.join(ROOT, "scenes", name + ".json")))
        scene["camera"]["width"] = scene["camera"]["height"] = size
        fp = footprint(scene)
        ref, _, rs, _ = median_time(runner, scene, ["--bounds", cfg["ref_bounds"], "--tolerance",
                                                    str(cfg["summary_ref_tol"])],
                                    f"sum-{name}-ref", 1)
        exr, dstats, ds, dt = median_time(runner, scene, [], f"sum-{name}-direct", 1)
        if rs != "ok" or ds != "ok":
            out.append(f"| {name} | reference {rs}, direct {ds} | | | | | | | | | | | |")
            continue
        d = {"scene": name, "method": "direct", "param": "defaults", "status": "ok",
             "time_s": dt, "geometry_bytes": dstats["geometry_bytes"],
             "peak_rss_bytes": dstats["peak_rss_bytes"], "err_max_px": dstats.get("err_max_px"),
             "err_mean_px": dstats.get("err_mean_px"), **compare(exr, ref, fp, scene)}
        tess_rows, finest_rss = [], None
        for n in cfg["summary_tess"]:
            if finest_rss and finest_rss[1] * (n / finest_rss[0]) ** 2 > cfg["mem_limit"]:
                break
            args = ["--geometry", "tessellate", "--tessellation", str(n)]
            texr, tstats, ts, tt = median_time(runner, scene, args, f"sum-{name}-tess", 1)
            if ts != "ok":
                break
            r = {"scene": name, "method": "tessellate", "param": n, "status": "ok", "time_s": tt,
                 "geometry_bytes": tstats["geometry_bytes"],
                 "peak_rss_bytes": tstats["peak_rss_bytes"], "args": args,
                 **compare(texr, ref, fp)}
            tess_rows.append(r)
            finest_rss = (n, tstats["peak_rss_bytes"])
            print(f"[summary] {name} tessellate {n}: {tt:.2f} s depth mean "
                  f"{r['depth_mean_px']:.4f} (direct {d['depth_mean_px']:.4f})", flush=True)
            if r["depth_mean_px"] <= d["depth_mean_px"]:
                break
        match, finest = matching(d, tess_rows)
        other = match or finest
        if other is not None and cfg["reps"] > 1:
            # Side by side: the first render of each is already timed above.
            dts, tts = [d["time_s"]], [other["time_s"]]
            for _ in range(cfg["reps"] - 1):
                _, st1, s1, t1 = median_time(runner, scene, [], f"sum-{name}-direct", 1)
                _, st2, s2, t2 = median_time(runner, scene, other["args"], f"sum-{name}-tess", 1)
                if s1 == "ok" and s2 == "ok":
                    dts.append(t1)
                    tts.append(t2)
            d["time_s"], other["time_s"] = statistics.median(dts), statistics.median(tts)
        n, tt, t, g = ratio_cells(d, match, finest)
        oc, ov, om = err_check_cells(d)
        rss = (f"{d['peak_rss_bytes'] / 2**20:.0f} / {other['peak_rss_bytes'] / 2**20:.0f}"
               if other else "")
        tmean = f"{other['depth_mean_px']:.4f}" if other else ""
        out.append(f"| {name} | {d['time_s']:.3f} | {d['depth_mean_px']:.4f} | {n} | {tmean} | "
                   f"{tt} | {t} | {g} | {rss} | {oc} | {ov} | {om} | "
                   f"{extrapolated_cell(d, match, tess_rows)} |")
        rows.append({"scene": name, "size": size, "direct_s": d["time_s"],
                     "direct_depth_mean_px": d["depth_mean_px"],
                     "tess_n": other["param"] if other else "", "matched": bool(match),
                     "tess_s": other["time_s"] if other else "",
                     "tess_depth_mean_px": other["depth_mean_px"] if other else "",
                     "time_ratio": d["time_s"] / other["time_s"] if other else "",
                     "geometry_ratio": (d["geometry_bytes"] / max(other["geometry_bytes"], 1)
                                        if other else ""),
                     "err_max_px": d.get("err_max_px"), "err_mean_px": d.get("err_mean_px"),
                     "err_checked": d.get("err_checked"), "err_violations": d.get("err_violations"),
                     "err_max_ratio": d.get("err_max_ratio"),
                     **extrapolated_fields(d, match, tess_rows)})
        print(f"[summary] {name}: direct {d['time_s']:.2f} s, tessellation {n}: {t}", flush=True)
    out.append("")
    keys = ["scene", "size", "direct_s", "direct_depth_mean_px", "tess_n", "matched", "tess_s",
            "tess_depth_mean_px", "time_ratio", "geometry_ratio", "err_max_px", "err_mean_px",
            "err_checked", "err_violations", "err_max_ratio", "extrapolated_n",
            "extrapolated_time_ratio"]
    with open(os.path.join(RESULTS, cfg.get("summary_csv", "error-vs-time-summary.csv")), "w",
              newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow(r)
    return rows


def summary(runner, cfg, out, section1_rows=None):
    out.append("## 5. Summary: direct against the matching tessellation\n")
    summary_side_by_side(runner, cfg, out)
    if section1_rows is not None:
        summary_from_section1(section1_rows, cfg, out)


# ---------------------------------------------------------------- the mesh study
# The mesh scene's views: its own camera, and a close-up of the flank where a
# model triangle spans tens of pixels (the case displacement is for: detail
# finer than the model's triangles). Only the camera differs.
MESH_VIEWS = [("mesh", None),
              ("mesh-close", {"eye": [1.6, 1.2, 1.4], "look_at": [0.3, 0.8, 0.2]})]
MESH_KEYS = ["scene", "size", "method", "param", "status", "time_s", "peak_rss_bytes",
             "geometry_bytes", "cache_peak_bytes", "triangles", "range_evals", "depth_mean_px",
             "depth_p99_px", "depth_max_px", "depth_max_interior_px", "normal_mean_deg",
             "normal_max_deg", "rmse", "psnr_db", "hit_miss_differ", "nonfinite_rgba",
             "err_max_px", "err_mean_px", "err_checked", "err_violations", "err_max_ratio"]


def model_triangles(path):
    """The triangle count of an ASCII or binary PLY (its header) or an OBJ
    (its faces, fanned), or None for another format."""
    try:
        if path.lower().endswith(".ply"):
            with open(path, "rb") as f:
                for line in f:
                    w = line.split()
                    if w[:2] == [b"element", b"face"]:
                        return int(w[2])
                    if w[:1] == [b"end_header"]:
                        return None
        if path.lower().endswith(".obj"):
            n = 0
            with open(path) as f:
                for line in f:
                    if line.startswith("f "):
                        n += max(len(line.split()) - 3, 0)
            return n
    except (OSError, ValueError, IndexError):
        pass
    return None


def mesh_plot(rows, cfg, views):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib missing: no plots", file=sys.stderr)
        return None
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    for view in views:
        for method, mark in (("direct-reduced-affine", "o"), ("tessellate", "s")):
            pts = [r for r in rows if r["scene"] == view and r["method"] == method
                   and r["status"] == "ok"]
            if not pts:
                continue
            label = f"{view} {'direct' if method.startswith('direct') else 'tessellate'}"
            for a, key in ((ax[0], "time_s"), (ax[1], "geometry_bytes")):
                # In the order of the setting: tolerance down, N up.
                s = sorted(pts, key=lambda r: r["param"] if method == "tessellate" else -r["param"])
                line, = a.plot([r[key] for r in s], [max(r["depth_mean_px"], 1e-4) for r in s],
                               marker=mark, label=label)
                for r in s:
                    a.annotate(str(r["param"]), (r[key], max(r["depth_mean_px"], 1e-4)),
                               fontsize=6, xytext=(3, 3), textcoords="offset points",
                               color=line.get_color())
    for a, label in ((ax[0], "time (s)"), (ax[1], "geometry_bytes")):
        a.set_xscale("log")
        a.set_yscale("log")
        a.set_xlabel(label)
        a.set_ylabel("mean depth error (px footprints)")
        a.grid(True, which="both", alpha=0.3)
    ax[0].legend(fontsize=7)
    fig.suptitle(f"mesh (Wuson, dented) at {cfg['size']}x{cfg['size']}: error against time and "
                 "geometry memory (labels: tolerance px / N)")
    fig.tight_layout()
    fn = "error-vs-time-mesh.png"
    fig.savefig(os.path.join(RESULTS, fn), dpi=90)
    plt.close(fig)
    return fn


def depth_error_maps(images, ref, fp, name):
    """|Z - Z_ref| in footprints of each image, 0 black to 0.5 px white,
    side by side in docs/results/`name` (oiiotool); the file name or None."""
    tiles = []
    for i, exr in enumerate(images):
        tile = os.path.join(os.path.dirname(ref), f"dz-{i}-{os.path.basename(exr)}.png")
        cmd = ["oiiotool", exr, "--ch", "Z", ref, "--ch", "Z", "--absdiff", ref, "--ch", "Z",
               "--mulc", repr(fp), "--div", "--fixnan", "black", "--mulc", "2",
               "--clamp:min=0:max=1", "-d", "uint8", "-o", tile]
        if subprocess.run(cmd, capture_output=True).returncode != 0:
            return None
        tiles.append(tile)
    cmd = ["oiiotool"] + tiles + ["--mosaic:pad=4", f"{len(tiles)}x1", "-o",
                                  os.path.join(RESULTS, name)]
    return name if subprocess.run(cmd, capture_output=True).returncode == 0 else None


def side_by_side(runner, scene, d, t, reps, tag):
    """Renders direct row `d` and tessellation row `t` alternately, `reps`
    times each; their median times and how many pairs ran."""
    dts, tts = [], []
    for _ in range(reps):
        _, _, s1, t1 = median_time(runner, scene, d["args"], f"{tag}-direct", 1)
        _, _, s2, t2 = median_time(runner, scene, t["args"], f"{tag}-tess", 1)
        if s1 == "ok" and s2 == "ok":
            dts.append(t1)
            tts.append(t2)
    if not dts:
        return float("nan"), float("nan"), 0
    return statistics.median(dts), statistics.median(tts), len(dts)


def mesh_study(runner, cfg, out):
    """Direct against tessellation on the mesh scene, per view: the sweep of
    section 1, then per direct tolerance the coarsest tessellation of no worse
    mean depth error (and of no worse p99), their geometry and time ratios,
    and the default tolerance's pair timed side by side."""
    rows, info = [], {}
    path = os.path.join(ROOT, "scenes", "mesh.json")
    for view, cam in cfg["mesh_views"]:
        scene = with_err(load_scene(path))
        if cam:
            scene["camera"].update(cam)
        scene["camera"]["width"] = scene["camera"]["height"] = cfg["size"]
        models = [o["shape"]["file"] for o in scene["objects"]
                  if o.get("shape", {}).get("type") == "mesh"]
        for m in models:
            if not os.path.exists(m):
                sys.exit(f"report: {m} is missing (deploy/install-deps.sh installs it: "
                         "assimp-testmodels)")
        tris = sum(model_triangles(m) or 0 for m in models)
        start = len(rows)
        ref, finest = sweep(runner, scene, view, cfg, rows)
        sub = rows[start:]
        for r in sub:
            if r["method"] == "tessellate" and tris:
                r["triangles"] = tris * r["param"] ** 2
        info[view] = {"scene": scene, "ref": ref, "tris": tris, "models": models}
        if ref is None:
            continue
        # The default tolerance's pair, timed side by side.
        dflt = [r for r in sub if r["method"] == "direct-reduced-affine"
                and r["param"] == cfg["mesh_default_tol"] and r["status"] == "ok"]
        if dflt:
            match, fin = matching(dflt[0], [r for r in sub if r["method"] == "tessellate"])
            other = match or fin
            if other is not None:
                info[view]["pair"] = (dflt[0], other, bool(match)) + side_by_side(
                    runner, scene, dflt[0], other, cfg["mesh_reps"], view + "-sbs")
                info[view]["dz"] = depth_error_maps(
                    [dflt[0]["exr"], other["exr"]], ref[0], footprint(scene),
                    f"error-vs-time-mesh.dz-{view}.png")
    write_csv("error-vs-time-mesh.csv", rows, MESH_KEYS)
    views = [v for v, _ in cfg["mesh_views"]]
    fn = mesh_plot(rows, cfg, views)

    target = cfg["mesh_target"]
    model_names = ", ".join(os.path.basename(m) for m in info[views[0]]["models"])
    close = dict(cfg["mesh_views"]).get("mesh-close") or {}
    out.append(f"Scene `scenes/mesh.json`: {model_names} "
               f"({info[views[0]]['tris']} triangles) displaced by `shaders/lib/dented.sl`, on an "
               f"undisplaced floor patch, at {cfg['size']} x {cfg['size']}, one thread per core. "
               "Views: `mesh` is the scene's own camera; `mesh-close` the same scene with the "
               "camera moved to " +
               ", ".join(f"{k} {tuple(v)}" for k, v in close.items()) +
               " (a close-up of the flank, where a model "
               "triangle spans tens of pixels). Direct (`--geometry direct`, reduced-affine) at "
               f"tolerances {', '.join(str(t) for t in cfg['domains']['reduced-affine'])} px; "
               "tessellation (`--geometry tessellate --tessellation N`: each model triangle cut "
               "into N x N triangles, the displacement sampled at their corners, the floor an "
               f"N x N grid) at N = {', '.join(str(n) for n in cfg['tess'])}. Reference: direct "
               f"{cfg['ref_bounds']} at {cfg['ref_tol']} px with Newton refinement. Error is "
               "measured on the image against the reference, as in section 1 of "
               "`error-vs-time.md`: depth |Z - Z_ref| in pixel footprints over the pixels both "
               "hit, `max interior` without silhouette pixels, normal error in degrees, "
               "`hit/miss` the share of pixels whose coverage differs. `time_s` is the render's "
               "own (`--stats`: compilation, model loading, BVH build, tessellation, the render); "
               f"in the sweep the median of {cfg['reps']} render(s) per row. "
               "`geometry_bytes`: direct counts the BVH, the "
               "model, the triangles' boxes and the box cache's peak (its budget is 2 MiB by "
               "default; `cache peak` below); tessellation the Embree mesh and BVH and the "
               "shading arrays. `peak RSS` is the whole process (about 140 MiB of it is the "
               "program and its libraries). A tessellation whose peak RSS, extrapolated as N^2 "
               f"from the previous N, would pass {cfg['mem_limit'] / 2**30:.0f} GiB is skipped "
               "(`--mem-limit-gib`). Raw: `docs/results/error-vs-time-mesh.csv`.\n")
    if fn:
        out.append(f"![mesh: mean depth error against time and geometry memory]({fn})\n")
    out.append(f"Summary, per view, at direct's default tolerance ({cfg['mesh_default_tol']} px): "
               "the coarsest tessellation of no worse mean depth error, the geometry ratio "
               f"against the target (direct at most {target} of the tessellation's "
               "`geometry_bytes`) and the time ratio side by side (details below).\n")
    out.append("| view | direct depth mean px | tessellation N | its depth mean px | "
               "direct bytes | tessellation bytes | geometry ratio | target | time ratio (side by side) |")
    out.append("|---|---|---|---|---|---|---|---|---|")
    summary_at = len(out)
    out.append("")
    for view in views:
        sub = [r for r in rows if r["scene"] == view]
        out.append(f"## {view}\n")
        if info[view]["ref"] is None:
            out.append("The reference render failed; nothing measured.\n")
            continue
        ref_exr, ref_stats, ref_t = info[view]["ref"]
        out.append(f"Reference: {ref_t:.2f} s, its certified error (`err`) at most "
                   f"{ref_stats.get('err_max_px', float('nan')):.3g} px, mean "
                   f"{ref_stats.get('err_mean_px', float('nan')):.3g} px.\n")
        method_table(out, sub)
        checked = [r for r in sub if r["method"].startswith("direct") and r["status"] == "ok"
                   and "err_checked" in r]
        if checked:
            out.append("The certified error checked on each direct render against the "
                       "reference (as in section 5 of `error-vs-time.md`: on interior pixels the "
                       "two hits' distance along the normal must not exceed `err` plus the "
                       "reference's `err`; `bench/exr_compare --camera`):\n")
            out.append("| direct tol px | err max px | err mean px | pixels checked | violations | "
                       "max ratio |")
            out.append("|---|---|---|---|---|---|")
            for r in checked:
                out.append(f"| {r['param']} | {r['err_max_px']:.3g} | {r['err_mean_px']:.3g} | "
                           f"{r['err_checked']} | {r['err_violations']} | "
                           f"{r['err_max_ratio']:.3g} |")
            out.append("")
        out.append("At equal error, per direct tolerance: the coarsest N whose mean depth "
                   "error is no worse than direct's (and, as a check that silhouettes do not "
                   "decide it, the coarsest N of no worse p99). Ratios are direct / "
                   "tessellation; `<=` marks a row where no N was as good and the finest stands "
                   "in (a matching one would be finer and larger). Times from the sweep (median "
                   f"of {cfg['reps']}, taken in turn, not side by side).\n")
        out.append("| direct tol px | direct depth mean px | direct geometry KiB (cache peak) | "
                   "N (mean) | its depth mean px | its triangles | its geometry KiB | "
                   "geometry ratio | time ratio | N (p99) | geometry ratio (p99) |")
        out.append("|---|---|---|---|---|---|---|---|---|---|---|")
        tess = [r for r in sub if r["method"] == "tessellate"]
        for d in (r for r in sub if r["method"].startswith("direct") and r["status"] == "ok"):
            match, fin = matching(d, tess)
            n, _, t, g = ratio_cells(d, match, fin)
            other = match or fin
            p99 = [r for r in sorted((r for r in tess if r["status"] == "ok"),
                                     key=lambda r: r["param"])
                   if r["depth_p99_px"] <= d["depth_p99_px"]]
            n99 = str(p99[0]["param"]) if p99 else "none"
            g99 = (f"{d['geometry_bytes'] / max(p99[0]['geometry_bytes'], 1):.3f}" if p99 else "")
            cache = d.get("cache_peak_bytes")
            out.append(
                f"| {d['param']} | {d['depth_mean_px']:.4f} | {d['geometry_bytes'] / 1024:.0f} "
                f"({cache / 1024 if cache is not None else float('nan'):.0f}) | {n} | "
                f"{other['depth_mean_px']:.4f} | {other.get('triangles', '')} | "
                f"{other['geometry_bytes'] / 1024:.0f} | {g} | {t} | {n99} | {g99} |"
                if other else
                f"| {d['param']} | {d['depth_mean_px']:.4f} | | none ran | | | | | | | |")
        out.append("")
        pair = info[view].get("pair")
        if pair:
            d, o, matched, dt, tt, k = pair
            ratio = d["geometry_bytes"] / max(o["geometry_bytes"], 1)
            verdict = ("met" if matched and ratio <= target else
                       "not met" if matched else
                       f"undecided (no N up to {o['param']} was as good; a matching one would be "
                       "larger, so the ratio would be lower)")
            out.insert(summary_at, f"| {view} | {d['depth_mean_px']:.4f} | "
                       f"{o['param'] if matched else '> ' + str(o['param'])} | "
                       f"{o['depth_mean_px']:.4f} | {d['geometry_bytes']} | "
                       f"{o['geometry_bytes']} | "
                       f"{'<= ' if not matched else ''}{ratio:.3f} | {verdict.split(' (')[0]} | "
                       f"{dt / tt:.2f} |")
            summary_at += 1
            out.append(
                f"**At the direct render's error** (tolerance {d['param']} px, the scene's "
                f"default: mean depth error {d['depth_mean_px']:.4f} px), the tessellation needs "
                f"N = {o['param'] if matched else 'more than ' + str(o['param'])} "
                f"({o['depth_mean_px']:.4f} px, {o.get('triangles', '?')} triangles) and "
                f"{o['geometry_bytes']} bytes; direct uses {d['geometry_bytes']} bytes "
                f"(of which the box cache's peak {d.get('cache_peak_bytes')}): ratio "
                f"{'<= ' if not matched else ''}{ratio:.3f}. The target, direct at most "
                f"1/{round(1 / target)} ({target}) of the tessellation's geometry memory at "
                f"equal error, is **{verdict}** in this view.\n")
            if info[view].get("dz"):
                out.append(f"Where the error is: |Z - Z_ref| in footprints, black 0 to white "
                           f"0.5 px and above, direct at {d['param']} px (left) and the "
                           f"tessellation at N = {o['param']} (right):\n")
                out.append(f"![{view}: depth error of direct and of the tessellation]"
                           f"({info[view]['dz']})\n")
            out.append(
                f"Time, side by side (direct and N = {o['param']} rendered alternately, "
                f"{k} each, medians): direct {dt:.2f} s, tessellation {tt:.2f} s, ratio "
                f"{dt / tt:.2f} (below 1: direct is faster). Peak RSS "
                f"{d['peak_rss_bytes'] / 2**20:.0f} MiB against {o['peak_rss_bytes'] / 2**20:.0f} "
                "MiB. The machine was shared with other engineers' builds: only ratios within "
                "this run mean anything.\n")
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--keep", help="keep the renders in this folder")
    ap.add_argument("--size", type=int, help="image width and height (quick: 128, full: 256)")
    ap.add_argument("--mem-limit-gib", type=float, default=8.0,
                    help="skip a tessellation whose predicted peak memory passes this")
    ap.add_argument("--section", choices=["all", "summary", "errors", "mesh"], default="all",
                    help="summary: only section 5's side-by-side part "
                         "(docs/results/error-vs-time-summary.md); mesh: the displaced-mesh "
                         "study (docs/results/error-vs-time-mesh.md)")
    ap.add_argument("--summary-size", type=int,
                    help="section 5's side-by-side size (quick: 128, full: 512)")
    ap.add_argument("--tess", help="comma-separated tessellation sizes for section 1 "
                                   "(e.g. 64,128,256,512,1024,2048) or the mesh study "
                                   "(N per triangle edge, default 1,2,4,8,16,32,64)")
    ap.add_argument("--summary-tess",
                    help="comma-separated tessellation sizes for section 5's side-by-side part "
                         "(full: 64,128,256,512,1024,2048,4096)")
    ap.add_argument("--tols", help="comma-separated direct tolerances for the mesh study "
                                   "(default 2,1,0.5,0.25)")
    ap.add_argument("--ref-bounds", choices=["affine", "reduced-affine", "interval"],
                    help="the reference's range domain (default affine)")
    ap.add_argument("--timeout", type=int, help="seconds one render may take")
    ap.add_argument("--scenes",
                    help="comma-separated scenes: with --section errors (e.g. terrain), section 1 "
                         "alone, written to docs/results/error-vs-time-SCENES.md and .csv; with "
                         "--section summary, section 5 for those scenes, written to "
                         "error-vs-time-summary-SCENES.md")
    a = ap.parse_args()
    if a.quick:
        # Affine16 is 3-10x slower than the reduced form: fewer tolerances
        # of it keep this under 10 minutes.
        tols = [4, 2, 1, 0.5, 0.25, 0.1]
        cfg = dict(scenes=["wave", "nail", "smooth", "ufo", "multi", "spikes"], size=128,
                   reps=1, ref_bounds="affine", ref_tol=0.05,
                   domains={"reduced-affine": tols, "affine": [2, 0.5], "interval": [2, 0.5]},
                   tess=[64, 128, 256, 512, 1024], stress_tess=256,
                   stress_ref_tol=0.1, dce_iters=5000, timeout=120,
                   summary_size=128, summary_ref_tol=0.05,
                   summary_tess=[32, 64, 128, 256, 512, 1024])
    else:
        tols = [4, 2, 1, 0.5, 0.25, 0.1]
        cfg = dict(scenes=["wave", "nail", "smooth", "ufo", "multi", "spikes"], size=256,
                   reps=3, ref_bounds="affine", ref_tol=0.02,
                   domains={"reduced-affine": tols, "affine": tols, "interval": tols},
                   tess=[64, 128, 256, 512, 1024, 2048, 4096], stress_tess=1024,
                   stress_ref_tol=0.05, dce_iters=50000, timeout=600,
                   summary_size=512, summary_ref_tol=0.05,
                   summary_tess=[64, 128, 256, 512, 1024, 2048, 4096])
    cfg["summary_scenes"] = ["wave", "nail", "smooth", "ufo", "multi", "spikes"]
    if a.section == "mesh":
        # Model triangles, not patches: N is per triangle edge, so the
        # ladder starts at 1 (the model itself, displaced at its vertices).
        cfg.update(ref_bounds="reduced-affine", ref_tol=0.02,
                   domains={"reduced-affine": [2, 1, 0.5, 0.25]},
                   tess=[1, 2, 4, 8, 16] if a.quick else [1, 2, 4, 8, 16, 32, 64],
                   reps=1 if a.quick else 3, mesh_reps=1 if a.quick else 3,
                   mesh_views=MESH_VIEWS,
                   mesh_default_tol=0.5, mesh_target=1 / 20)
        if a.tols:
            cfg["domains"] = {"reduced-affine": [float(x) for x in a.tols.split(",")]}
    elif a.tols:
        sys.exit("report: --tols is for --section mesh")
    if a.scenes:
        if a.section in ("all", "mesh"):
            sys.exit("report: --scenes needs --section summary or errors")
        cfg["summary_scenes"] = a.scenes.split(",")
    if a.summary_size:
        cfg["summary_size"] = a.summary_size
    if a.summary_tess:
        cfg["summary_tess"] = [int(x) for x in a.summary_tess.split(",")]
    if a.size:
        cfg["size"] = a.size
    if a.tess:
        cfg["tess"] = [int(x) for x in a.tess.split(",")]
    if a.ref_bounds:
        cfg["ref_bounds"] = a.ref_bounds
    if a.timeout:
        cfg["timeout"] = a.timeout
    cfg["mem_limit"] = a.mem_limit_gib * 2**30
    work = a.keep or tempfile.mkdtemp(prefix="relief-report-")
    os.makedirs(work, exist_ok=True)
    os.makedirs(RESULTS, exist_ok=True)
    runner = Runner(work, cfg["timeout"])
    t0 = datetime.datetime.now()
    out = ["# Error against run time, stability, and the paper's experiments\n",
           f"Produced by `bench/report.sh{''.join(' ' + x for x in sys.argv[1:])}` on "
           f"{datetime.date.today()}: a 2-core shared machine, RelWithDebInfo build. Timings "
           "are comparable only within this run (the machine is noisy); ratios measured side "
           "by side are what count.\n"]
    if a.section == "summary":
        out[0] = "# Direct against the matching tessellation (the report's section 5)\n"
        if a.scenes:  # a partial run keeps the full report's CSV
            cfg["summary_csv"] = "error-vs-time-summary-" + "-".join(cfg["summary_scenes"]) + ".csv"
        summary(runner, cfg, out)
        target = ("error-vs-time-summary-" + "-".join(cfg["summary_scenes"]) + ".md"
                  if a.scenes else "error-vs-time-summary.md")
    elif a.section == "errors":
        names = (a.scenes or "terrain").split(",")
        cfg["scenes"] = names
        tag = "-".join(names)
        cfg["csv"] = f"error-vs-time-{tag}.csv"
        out[0] = f"# Error against run time: {', '.join(names)} (the report's section 1)\n"
        error_vs_time(runner, cfg, out)
        target = f"error-vs-time-{tag}.md"
    elif a.section == "mesh":
        out[0] = "# Error against run time and memory: a displaced triangle mesh\n"
        mesh_study(runner, cfg, out)
        target = "error-vs-time-mesh.md"
    else:
        rows = error_vs_time(runner, cfg, out)
        stress(runner, cfg, out)
        paper(runner, cfg, out)
        savings(runner, cfg, out)
        summary(runner, cfg, out, rows)
        target = "error-vs-time.md"
    out.append(f"---\n{runner.n} renders in {(datetime.datetime.now() - t0).total_seconds():.0f} s.")
    with open(os.path.join(RESULTS, target), "w") as f:
        f.write("\n".join(out) + "\n")
    if not a.keep:
        shutil.rmtree(work, ignore_errors=True)
    print(f"wrote docs/results/{target}")


if __name__ == "__main__":
    main()
