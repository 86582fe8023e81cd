#!/usr/bin/env python3
"""Render a prism scene on a Ray cluster: one task per shard of sample indices, each running
`prism render --samples A..B --partial`, gathered and combined with `prism merge`.

Ray (https://docs.ray.io, `pip install ray`) schedules the tasks, retries failed ones and
spreads them over the cluster; prism's counter-based sampling makes the merged image equal
the single-machine render (to float summation order). Workers need the prism binary and the
scene (with its assets) at the same paths, e.g. on a shared filesystem.

    tools/ray_render.py SCENE --shards K [--spp N] -o OUT.png [--address HOST:PORT]
                        [--prism PATH] [--workers W] [-- EXTRA prism render ARGS]
    tools/ray_render.py SCENE --frames A..B -o OUT_####.png ...   (one task per frame)

Without --address a local single-machine cluster is started on 127.0.0.1. The prism binary
is --prism, else $PRISM, else `prism` on PATH (e.g. target/release/prism after
`cargo build --release`). Without --spp the scene's render.spp is split. The scene and the
options are checked once (`prism render --dry-run`) before any task starts, and a shard
that fails on bad input (exit status 2) is not retried.
"""

import argparse
import json
import os
import shutil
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


class ShardFailed(RuntimeError):
    """A task failed in a way another try may not (a crash, a lost device): retried."""


class BadInput(RuntimeError):
    """prism refused its input (exit status 2): every retry would fail alike."""


def task_failure(what, done):
    """The exception for a failed prism run, with its stderr."""
    kind = BadInput if done.returncode == 2 else ShardFailed
    return kind(f"{what} failed (exit status {done.returncode}): {done.stderr.strip()}")


def find_prism(name):
    """The prism binary as an absolute path, or exit with a one-line hint."""
    if os.sep in name or os.path.exists(name):
        path = os.path.abspath(name)
        found = path if os.path.isfile(path) and os.access(path, os.X_OK) else None
    else:
        found = shutil.which(name)
    if found is None:
        sys.exit(
            f"ray_render.py: no prism binary at {name!r}: build it (cargo build --release) and "
            "pass --prism target/release/prism or set PRISM=target/release/prism"
        )
    return found


def check_render(prism, scene, options):
    """`prism render --dry-run`: the settings the render will use, or exit with prism's
    own message (file:line:column for a scene error) before any task starts."""
    done = subprocess.run([prism, "render", scene, "--dry-run", *options], capture_output=True, text=True)
    if done.returncode != 0:
        sys.stderr.write(done.stderr)
        sys.exit(done.returncode)
    return json.loads(done.stdout)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scene")
    parser.add_argument("--shards", type=int, default=4)
    parser.add_argument("--spp", type=int, help="samples per pixel of the whole render (sample shards)")
    parser.add_argument("--frames", help="A..B: render these frames of the camera path, one task each")
    parser.add_argument("-o", "--output", required=True)
    parser.add_argument("--address", help="Ray cluster address; default: start a local one")
    parser.add_argument(
        "--prism", default=os.environ.get("PRISM", "prism"), help="the prism binary (default: $PRISM, else prism on PATH)"
    )
    parser.add_argument("--retries", type=int, default=2, help="retries of a failed shard")
    parser.add_argument("--workers", type=int, default=os.cpu_count(), help="local cluster: tasks at once")
    parser.add_argument("--stats", help="merge statistics JSON")
    argv = sys.argv[1:]
    # Everything after `--` goes to `prism render` unchanged.
    extra = argv[argv.index("--") + 1 :] if "--" in argv else []
    args = parser.parse_args(argv[: argv.index("--")] if "--" in argv else argv)
    prism = find_prism(args.prism)
    scene = os.path.abspath(args.scene)
    spp_option = ["--spp", str(args.spp)] if args.spp else []
    frames_option = ["--frames", args.frames] if args.frames else []
    settings = check_render(prism, scene, [*spp_option, *frames_option, *extra])
    if args.spp is None and not args.frames:
        args.spp = settings["spp"]

    # Stay on loopback and report nothing anywhere.
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    import ray

    if args.address:
        ray.init(address=args.address, log_to_driver=False)
    else:
        ray.init(_node_ip_address="127.0.0.1", include_dashboard=False, log_to_driver=False, num_cpus=args.workers)
    gpus = ray.cluster_resources().get("GPU", 0)

    @ray.remote(max_retries=args.retries, retry_exceptions=[ShardFailed])
    def render_shard(a, b):
        with tempfile.TemporaryDirectory() as tmp:
            part = os.path.join(tmp, "part.prism")
            cmd = [prism, "render", scene, "--spp", str(args.spp), "--samples", f"{a}..{b}", "--partial", part, *extra]
            done = subprocess.run(cmd, capture_output=True, text=True)
            if done.returncode != 0:
                raise task_failure(f"shard {a}..{b}", done)
            with open(part, "rb") as f:
                return a, b, f.read()

    resources = {"num_gpus": 1} if gpus >= 1 else {"num_cpus": 1}
    if args.frames:
        render_frames(args, ray, prism, scene, extra, resources)
        return
    task = render_shard.options(**resources)
    ranges = shard_ranges(args.spp, args.shards)
    start = time.time()
    pending = [task.remote(a, b) for a, b in ranges]
    results = []
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        a, b, data = finished(ray, ready[0])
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


def finished(ray, task):
    """A finished task's result, or exit with its failure in one line (not Ray's traceback)."""
    try:
        return ray.get(task)
    except ray.exceptions.RayTaskError as e:
        cause = e.as_instanceof_cause()
        ray.shutdown()
        sys.exit(f"ray_render.py: {cause.args[0] if cause.args else cause}")


def render_frames(args, ray, prism, scene, extra, resources):
    """One task per frame; each writes its image, which the driver saves under its name."""
    a, b = (int(x) for x in args.frames.split(".."))
    ext = os.path.splitext(args.output)[1] or ".png"
    spp = ["--spp", str(args.spp)] if args.spp else []

    @ray.remote(max_retries=args.retries, retry_exceptions=[ShardFailed])
    def render_frame(frame):
        with tempfile.TemporaryDirectory() as tmp:
            out = os.path.join(tmp, "frame" + ext)
            cmd = [prism, "render", scene, "--frames", f"{frame}..{frame + 1}", "-o", out, *spp, *extra]
            done = subprocess.run(cmd, capture_output=True, text=True)
            if done.returncode != 0:
                raise task_failure(f"frame {frame}", done)
            with open(frame_path(out, frame), "rb") as f:
                return frame, f.read()

    start = time.time()
    pending = [render_frame.options(**resources).remote(f) for f in range(a, b)]
    count = 0
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        frame, data = finished(ray, ready[0])
        with open(frame_path(args.output, frame), "wb") as f:
            f.write(data)
        count += 1
        print(f"frame {frame} done ({count}/{b - a}, {time.time() - start:.1f} s)", file=sys.stderr, flush=True)
    ray.shutdown()
    print(f"{b - a} frames in {time.time() - start:.1f} s", file=sys.stderr)


if __name__ == "__main__":
    main()
