#!/usr/bin/env python3
"""Render a prism scene on a Ray cluster: one task per shard of sample indices, each running
`prism render --samples A..B --partial`, gathered and combined with `prism merge`.

Ray (https://docs.ray.io, `pip install ray`) schedules the tasks, retries failed ones and
spreads them over the cluster; prism's counter-based sampling makes the merged image equal
the single-machine render (to float summation order). Workers need the prism binary and the
scene (with its assets) at the same paths, e.g. on a shared filesystem.

    tools/ray_render.py SCENE --shards K --spp N -o OUT.png [--address HOST:PORT]
                        [--prism PATH] [--workers W] [-- EXTRA prism render ARGS]
    tools/ray_render.py SCENE --frames A..B -o OUT_####.png ...   (one task per frame)

Without --address a local single-machine cluster is started on 127.0.0.1.
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time


def shard_ranges(spp, shards):
    """Split 0..spp into `shards` contiguous, non-empty ranges."""
    shards = max(1, min(shards, spp))
    bounds = [spp * k // shards for k in range(shards + 1)]
    return [(a, b) for a, b in zip(bounds, bounds[1:]) if a < b]


def frame_path(path, frame):
    """`out_####.png` -> `out_0042.png`, as prism names frames."""
    start = path.find("#")
    if start >= 0:
        end = start
        while end < len(path) and path[end] == "#":
            end += 1
        return f"{path[:start]}{frame:0{end - start}d}{path[end:]}"
    stem, ext = os.path.splitext(path)
    return f"{stem}_{frame:04d}{ext}"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scene")
    parser.add_argument("--shards", type=int, default=4)
    parser.add_argument("--spp", type=int, help="samples per pixel of the whole render (sample shards)")
    parser.add_argument("--frames", help="A..B: render these frames of the camera path, one task each")
    parser.add_argument("-o", "--output", required=True)
    parser.add_argument("--address", help="Ray cluster address; default: start a local one")
    parser.add_argument("--prism", default=os.environ.get("PRISM", "prism"))
    parser.add_argument("--retries", type=int, default=2, help="retries of a failed shard")
    parser.add_argument("--workers", type=int, default=os.cpu_count(), help="local cluster: tasks at once")
    parser.add_argument("--stats", help="merge statistics JSON")
    argv = sys.argv[1:]
    # Everything after `--` goes to `prism render` unchanged.
    extra = argv[argv.index("--") + 1 :] if "--" in argv else []
    args = parser.parse_args(argv[: argv.index("--")] if "--" in argv else argv)

    # Stay on loopback and report nothing anywhere.
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    import ray

    if args.address:
        ray.init(address=args.address, log_to_driver=False)
    else:
        ray.init(_node_ip_address="127.0.0.1", include_dashboard=False, log_to_driver=False, num_cpus=args.workers)
    gpus = ray.cluster_resources().get("GPU", 0)
    prism = os.path.abspath(args.prism) if os.path.exists(args.prism) else args.prism
    scene = os.path.abspath(args.scene)

    @ray.remote(max_retries=args.retries, retry_exceptions=True)
    def render_shard(a, b):
        with tempfile.TemporaryDirectory() as tmp:
            part = os.path.join(tmp, "part.prism")
            cmd = [prism, "render", scene, "--spp", str(args.spp), "--samples", f"{a}..{b}", "--partial", part, *extra]
            done = subprocess.run(cmd, capture_output=True, text=True)
            if done.returncode != 0:
                raise RuntimeError(f"shard {a}..{b} failed ({done.returncode}): {done.stderr.strip()}")
            with open(part, "rb") as f:
                return a, b, f.read()

    resources = {"num_gpus": 1} if gpus >= 1 else {"num_cpus": 1}
    if args.frames:
        render_frames(args, ray, prism, scene, extra, resources)
        return
    if args.spp is None:
        parser.error("--spp is needed to shard samples (or use --frames)")
    task = render_shard.options(**resources)
    ranges = shard_ranges(args.spp, args.shards)
    start = time.time()
    pending = [task.remote(a, b) for a, b in ranges]
    results = []
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        a, b, data = ray.get(ready[0])
        results.append((a, b, data))
        print(f"shard {a}..{b} done ({len(results)}/{len(ranges)}, {time.time() - start:.1f} s)", file=sys.stderr, flush=True)
    ray.shutdown()

    with tempfile.TemporaryDirectory() as tmp:
        parts = []
        for a, b, data in sorted(results):
            path = os.path.join(tmp, f"part-{a}-{b}.prism")
            with open(path, "wb") as f:
                f.write(data)
            parts.append(path)
        cmd = [prism, "merge", *parts, "-o", args.output]
        if args.stats:
            cmd += ["--stats", args.stats]
        subprocess.run(cmd, check=True)
    print(f"{len(ranges)} shards in {time.time() - start:.1f} s -> {args.output}", file=sys.stderr)


def render_frames(args, ray, prism, scene, extra, resources):
    """One task per frame; each writes its image, which the driver saves under its name."""
    a, b = (int(x) for x in args.frames.split(".."))
    ext = os.path.splitext(args.output)[1] or ".png"
    spp = ["--spp", str(args.spp)] if args.spp else []

    @ray.remote(max_retries=args.retries, retry_exceptions=True)
    def render_frame(frame):
        with tempfile.TemporaryDirectory() as tmp:
            out = os.path.join(tmp, "frame" + ext)
            cmd = [prism, "render", scene, "--frames", f"{frame}..{frame + 1}", "-o", out, *spp, *extra]
            done = subprocess.run(cmd, capture_output=True, text=True)
            if done.returncode != 0:
                raise RuntimeError(f"frame {frame} failed ({done.returncode}): {done.stderr.strip()}")
            with open(frame_path(out, frame), "rb") as f:
                return frame, f.read()

    start = time.time()
    pending = [render_frame.options(**resources).remote(f) for f in range(a, b)]
    count = 0
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        frame, data = ray.get(ready[0])
        with open(frame_path(args.output, frame), "wb") as f:
            f.write(data)
        count += 1
        print(f"frame {frame} done ({count}/{b - a}, {time.time() - start:.1f} s)", file=sys.stderr, flush=True)
    ray.shutdown()
    print(f"{b - a} frames in {time.time() - start:.1f} s", file=sys.stderr)


if __name__ == "__main__":
    main()
