#!/usr/bin/env python3
"""Adaptive against uniform sobol at equal render time, on every scene in scenes/ and
scenes/bench/.

For each scene (at --size², default 64) it renders a sobol reference (--reference-spp,
another seed), uniform sobol at 4 … 128 spp and the adaptive sampler at a ladder of
thresholds, and takes each image's RMSE (linear) against the reference with `prism diff`.
For every adaptive render it interpolates uniform's RMSE at the same render seconds
(log-log between the two uniform renders around it) and reports the ratio adaptive /
uniform: below 1, adaptive wins at equal time. Scenes whose assets are missing (the
generated 1M-triangle mesh) are skipped with a note.

usage: python3 bench/adaptive_vs_uniform.py [--size 64] [--reference-spp 512] [--json OUT]
Run from the repository root after `cargo build --release`.
"""
import argparse, glob, json, math, os, re, subprocess, sys, tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
UNIFORM_SPP = (4, 8, 16, 32, 64, 128)
THRESHOLDS = (0.02, 0.01, 0.005, 0.0025, 0.00125)


def render(prism, scene, out, size, extra):
    stats = out + ".json"
    cmd = [prism, "render", scene, "-o", out, "--width", str(size), "--height", str(size),
           "--stats", stats] + extra
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(p.stderr.strip().splitlines()[-1])
    with open(stats) as f:
        s = json.load(f)
    return s["seconds"], s["mean_spp"]


def rmse(prism, a, b):
    p = subprocess.run([prism, "diff", a, b, "--metric", "rmse"], cwd=ROOT,
                       capture_output=True, text=True, check=True)
    return float(re.search(r"RMSE ([\d.e+-]+)", p.stdout + p.stderr).group(1))


def uniform_at(points, seconds):
    """log-log interpolation of (seconds, rmse) points at `seconds`; None outside them."""
    points = sorted(points)
    for (t0, e0), (t1, e1) in zip(points, points[1:]):
        if t0 <= seconds <= t1 and t1 > t0:
            f = (math.log(seconds) - math.log(t0)) / (math.log(t1) - math.log(t0))
            return math.exp(math.log(e0) + f * (math.log(e1) - math.log(e0)))
    return None


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=int, default=64)
    ap.add_argument("--reference-spp", type=int, default=512)
    ap.add_argument("--prism", default=os.path.join(
        os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target")), "release", "prism"))
    ap.add_argument("--json")
    args = ap.parse_args()
    work = tempfile.mkdtemp(prefix="prism-adaptive-")
    scenes = sorted(glob.glob(os.path.join(ROOT, "scenes", "*.toml"))) + \
        sorted(glob.glob(os.path.join(ROOT, "scenes", "bench", "*.toml")))
    results = {}
    print("| scene | adaptive threshold | mean spp | adaptive s | adaptive RMSE | "
          "uniform RMSE at equal s | adaptive / uniform |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for scene in scenes:
        name = os.path.relpath(scene, ROOT)
        ref = os.path.join(work, "ref.exr")
        try:
            render(args.prism, scene, ref, args.size,
                   ["--spp", str(args.reference_spp), "--seed", "7777", "--sampler", "sobol"])
        except RuntimeError as e:
            print(f"{name}: skipped ({e})", file=sys.stderr)
            continue
        uniform = []
        for spp in UNIFORM_SPP:
            out = os.path.join(work, f"u{spp}.exr")
            t, _ = render(args.prism, scene, out, args.size, ["--spp", str(spp), "--sampler", "sobol"])
            uniform.append((t, rmse(args.prism, ref, out)))
        rows = []
        for th in THRESHOLDS:
            out = os.path.join(work, f"a{th}.exr")
            t, spp = render(args.prism, scene, out, args.size,
                            ["--spp", "1024", "--sampler", "adaptive", "--adaptive-threshold", str(th)])
            e = rmse(args.prism, ref, out)
            u = uniform_at(uniform, t)
            ratio = e / u if u else None
            rows.append({"threshold": th, "mean_spp": spp, "seconds": t, "rmse": e,
                         "uniform_rmse_at_equal_seconds": u, "ratio": ratio})
            print(f"| {name} | {th} | {spp:.1f} | {t:.3f} | {e:.5f} | "
                  f"{'–' if u is None else f'{u:.5f}'} | {'–' if ratio is None else f'{ratio:.2f}'} |",
                  flush=True)
        results[name] = {"uniform": uniform, "adaptive": rows}
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
