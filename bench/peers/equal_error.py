#!/usr/bin/env python3
"""Time to equal error, prism vs POV-Ray 3.7, on the soft-shadow, glass and depth-of-field scenes.

Each renderer renders its scene (prism: scenes/soft_shadows_r1.toml,
scenes/glass_sphere.toml and scenes/depth_of_field.toml; POV-Ray: their twins
soft_shadows_r1.pov, glass_sphere.pov and depth_of_field.pov here: same geometry, lights,
camera and resolution) at a ladder of quality settings, and
each image's error is the RMSE over 8-bit sRGB channels in [0, 1] against that renderer's
own converged reference. For a target error E, a renderer's time is the least time of any
setting whose RMSE is at most E (no interpolation: the setting must reach E). Times are
the whole process's wall-clock seconds (what a user waits, start-up included) and, beside
them, each renderer's own render seconds (prism's --stats `seconds`, POV-Ray's Trace Time).
Renders alternate between the renderers, each ladder spread evenly over the other's
(ladders differ in length), and the whole interleaved ladder runs --repeats times (default
2); a setting's seconds are its fastest repeat, so a moment of load elsewhere on the
machine does not decide a row. Both renderers are deterministic per setting, so the
repeats' images are the same.

prism renders with its default sampler (sobol) at fixed samples per pixel, and with its
adaptive sampler (`--sampler adaptive`) at a ladder of thresholds, minimum sample counts
(`render.adaptive_min_spp`) and shadow rays, capped at 256 spp: POV-Ray's ladder is adaptive
too (anti-aliasing, area lights, focal blur). Before the ladder each prism variant renders a
64x48 image once, so its pipelines are in the driver's cache as they are for a user who
renders a scene more than once; POV-Ray has nothing to compile.

usage: python3 bench/peers/equal_error.py [--targets 0.01,0.005,0.002,0.001] [--json out.json]
Run from the repository root after `cargo build --release`; needs povray (apt) and Pillow.
"""
import argparse, json, os, re, subprocess, sys, tempfile, time

import numpy as np
from PIL import Image

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PEERS = os.path.join(ROOT, "bench", "peers")

SCENES = {
    "soft_shadows_r1": {
        "prism": "scenes/soft_shadows_r1.toml", "pov": "soft_shadows_r1.pov", "size": (512, 384),
        # prism: shadow rays per light sample x samples per pixel (uniform sobol), then
        # adaptive: shadow rays, cap, threshold, minimum spp.
        "prism_ladder": [(r, s) for r in (1, 4, 20) for s in (1, 2, 4, 8, 16, 32, 64)]
        + [(r, 256, t, m) for r in (1, 4) for m in (2, 4)
           for t in (0.01, 0.005, 0.0025, 0.00125, 0.0006)],
        "prism_reference": (20, 256),
        # POV-Ray: area-light samples per axis, adaptive level, anti-aliasing options.
        "pov_ladder": [(an, ad, aa) for an in (3, 4, 6, 8, 12, 16) for ad in (-1, 1)
                       for aa in ("", "+A0.3 +AM2 +R3", "+A0.1 +AM2 +R4")],
        "pov_reference": (24, -1, "+A0.02 +AM2 +R3"),
    },
    "glass_sphere": {
        "prism": "scenes/glass_sphere.toml", "pov": "glass_sphere.pov", "size": (512, 320),
        "prism_ladder": [(None, s) for s in (1, 2, 4, 8, 16, 32, 64, 128)]
        + [(None, 256, t, m) for m in (2, 4)
           for t in (0.02, 0.01, 0.005, 0.0025, 0.00125, 0.0006)],
        "prism_reference": (None, 512),
        "pov_ladder": [(0, -1, aa) for aa in ("", "+A0.3 +AM2 +R1", "+A0.3 +AM2 +R2",
                                               "+A0.3 +AM2 +R3", "+A0.1 +AM2 +R3",
                                               "+A0.1 +AM2 +R4", "+A0.05 +AM2 +R4",
                                               "+A0.03 +AM2 +R5")],
        "pov_reference": (0, -1, "+A0.01 +AM2 +R5"),
    },
    "depth_of_field": {
        "prism": "scenes/depth_of_field.toml", "pov": "depth_of_field.pov", "size": (512, 320),
        "prism_ladder": [(None, s) for s in (1, 2, 4, 8, 16, 32, 64, 128, 256)]
        + [(None, 256, t, m) for m in (2, 4) for t in (0.02, 0.01, 0.005, 0.0025, 0.00125)],
        "prism_reference": (None, 1024),
        # POV-Ray: focal-blur samples (maximum), adaptive variance 1/2^k, no anti-aliasing.
        "pov_ladder": [(n, k, "") for n in (8, 12, 16, 24, 32, 48, 64, 128, 256)
                       for k in (7, 8, 10)],
        "pov_reference": (1024, 14, ""),
    },
}


def target_dir():
    return os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target"))


def load(path):
    return np.asarray(Image.open(path).convert("RGB"), dtype=np.float64) / 255.0


def rmse(a, b):
    return float(np.sqrt(np.mean((a - b) ** 2)))


def render_prism(prism, scene, rays, spp, out, work, threshold=None, min_spp=None, size=()):
    """Renders `scene` with `rays` shadow rays per light sample (None: as written), `spp`
    samples per pixel, or with a `threshold` the adaptive sampler up to `spp` from `min_spp`."""
    path = os.path.join(ROOT, scene)
    if rays is not None or min_spp is not None:
        with open(path) as f:
            text = f.read()
        if rays is not None:
            text = re.sub(r"(?m)^rays = \d+", f"rays = {rays}", text)
        if min_spp is not None:
            text = re.sub(r"(?m)^\[render\]$", f"[render]\nadaptive_min_spp = {min_spp}", text)
        # Beside the scene, so its assets resolve.
        path = os.path.join(os.path.dirname(path), f".equal-error-{rays}-{min_spp}.toml")
        with open(path, "w") as f:
            f.write(text)
    stats = out + ".json"
    extra = [] if threshold is None else ["--sampler", "adaptive",
                                           "--adaptive-threshold", str(threshold)]
    extra += [] if not size else ["--width", str(size[0]), "--height", str(size[1])]
    t0 = time.perf_counter()
    try:
        subprocess.run([prism, "render", path, "-o", out, "--spp", str(spp),
                        "--stats", stats] + extra, check=True, cwd=ROOT, capture_output=True)
    finally:
        if path != os.path.join(ROOT, scene):
            os.remove(path)
    wall = time.perf_counter() - t0
    with open(stats) as f:
        own = json.load(f)["seconds"]
    return wall, own


def render_pov(pov, size, an, adapt, aa, out):
    cmd = ["povray", f"+I{os.path.join(PEERS, pov)}", f"+O{out}", f"+W{size[0]}", f"+H{size[1]}",
           "+FN", "-D", "+WT2", f"Declare=AN={an}", f"Declare=ADAPT={adapt}"] + aa.split()
    t0 = time.perf_counter()
    p = subprocess.run(cmd, check=True, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    m = re.search(r"Trace Time:.*\(([\d.]+) seconds\)", p.stderr)
    return wall, float(m.group(1)) if m else float("nan")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--targets", default="0.01,0.005,0.002,0.001")
    ap.add_argument("--scenes", default=",".join(SCENES))
    ap.add_argument("--prism", default=os.path.join(target_dir(), "release", "prism"))
    ap.add_argument("--json", help="write every render and the ratios here")
    ap.add_argument("--repeats", type=int, default=2,
                    help="times the whole ladder runs; each setting keeps its fastest")
    args = ap.parse_args()
    targets = [float(t) for t in args.targets.split(",")]
    work = tempfile.mkdtemp(prefix="prism-equal-error-")
    result = {}
    for name in args.scenes.split(","):
        s = SCENES[name]
        print(f"{name}: references", file=sys.stderr)
        ref_p = os.path.join(work, f"{name}_prism_ref.png")
        ref_v = os.path.join(work, f"{name}_pov_ref.png")
        render_prism(args.prism, s["prism"], *s["prism_reference"], ref_p, work)
        for rays, adaptive, min_spp in sorted({(x[0], len(x) > 2, x[3] if len(x) > 3 else None)
                                               for x in s["prism_ladder"]}, key=str):
            render_prism(args.prism, s["prism"], rays, 2, os.path.join(work, "warm.png"), work,
                         0.01 if adaptive else None, min_spp, size=(64, 48))
        render_pov(s["pov"], s["size"], *s["pov_reference"], ref_v)
        ref_p, ref_v = load(ref_p), load(ref_v)
        ladder = [("prism", x) for x in s["prism_ladder"]] + [("povray", x) for x in s["pov_ladder"]]
        # Alternate the renderers, each ladder spread evenly over its length: entry k of a
        # ladder of n runs at (k + 0.5) / n of the way through.
        counts = {"prism": len(s["prism_ladder"]), "povray": len(s["pov_ladder"])}
        first = {"prism": 0, "povray": len(s["prism_ladder"])}
        order = sorted(range(len(ladder)), key=lambda i: (
            (i - first[ladder[i][0]] + 0.5) / counts[ladder[i][0]], ladder[i][0] == "povray"))
        runs = [None] * len(ladder)
        for repeat in range(args.repeats):
            for i in order:
                who, setting = ladder[i]
                out = os.path.join(work, f"{name}_{i}.png")
                if who == "prism":
                    rays, spp, *adaptive = setting
                    wall, own = render_prism(args.prism, s["prism"], rays, spp, out, work,
                                             *adaptive)
                    err = rmse(load(out), ref_p)
                else:
                    wall, own = render_pov(s["pov"], s["size"], *setting, out)
                    err = rmse(load(out), ref_v)
                print(f"  {repeat + 1}/{args.repeats} {who:6} {str(setting):28} wall {wall:7.2f} s"
                      f"  own {own:7.2f} s  RMSE {err:.5f}", file=sys.stderr)
                if runs[i] is None or wall < runs[i]["wall_seconds"]:
                    runs[i] = {"renderer": who, "setting": setting, "wall_seconds": wall,
                               "own_seconds": own, "rmse": err}
        best = []
        for e in targets:
            row = {"target_rmse": e}
            for who in ("prism", "povray"):
                ok = [r for r in runs if r["renderer"] == who and r["rmse"] <= e]
                for kind in ("wall_seconds", "own_seconds"):
                    pick = min(ok, key=lambda r: r[kind]) if ok else None
                    row[f"{who}_{kind}"] = pick[kind] if pick else None
                    row[f"{who}_{kind}_setting"] = pick["setting"] if pick else None
            for kind in ("wall_seconds", "own_seconds"):
                p, v = row[f"prism_{kind}"], row[f"povray_{kind}"]
                row[f"ratio_{kind}"] = p / v if p and v else None
            best.append(row)
        result[name] = {"runs": runs, "at_equal_error": best}
        print(f"\n{name}: time to reach the target RMSE (each against its own reference)")
        print("| target RMSE | prism s (setting) | POV-Ray s (setting) | prism / POV-Ray | "
              "own render s: prism / POV-Ray |")
        print("|---:|---:|---:|---:|---:|")
        for row in best:
            def cell(who, kind="wall_seconds"):
                t = row[f"{who}_{kind}"]
                return "not reached" if t is None else f"{t:.2f} {row[f'{who}_{kind}_setting']}"
            def ratio(kind):
                r = row[f"ratio_{kind}"]
                return "–" if r is None else f"{r:.2f}"
            print(f"| {row['target_rmse']} | {cell('prism')} | {cell('povray')} | "
                  f"{ratio('wall_seconds')} | {ratio('own_seconds')} |")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2)


if __name__ == "__main__":
    main()
