#!/usr/bin/env python3
"""prism's path integrator against Mitsuba 3's `path` on twin scenes: the Cornell box
lit by its panel light (`--scene cornell`, the default), the same box lit by a point light
(`--scene cornell_point`), and a sky (`--scene sky`).

The Cornell twin is scenes/cornell_box.toml: diffuse walls and blocks (the same [-1, 1]³
cubes under scale, rotate about y, translate; the ceiling in four strips around the
light's opening), a pinhole camera, the box pixel filter, and the panel light, a quad of
emission L (prism) and a `rectangle` area emitter of radiance L (Mitsuba) facing down.
prism's quad also emits upwards, out of the opening into nothing, which Mitsuba's
one-sided emitter leaves out to the same effect. An emitter, like the environment, lights
paths of at most max_depth + 1 segments, so Mitsuba's max_depth is prism's + 1 there.

The point-light twin puts a point light in the room instead of the panel (Mitsuba's point
light is the same delta light): prism's point light of intensity I with attenuation
[0, 0, 1] gives irradiance π·I/d² (docs/scene-format.md), Mitsuba's of intensity J gives
J/d², so J = π·I; it lights paths of max_depth + 2 segments, so Mitsuba's max_depth is
prism's + 2.

The sky twin is a diffuse sphere and a diffuse slab under tools/make_sky.py's sky, turned
about +y, seen by the camera above the horizon: prism's [environment] image against
Mitsuba's `envmap` of the same file (the same lat-long convention, to_world a rotation
about y), so the check covers the image's lookup, its turn, and its importance sampling
with MIS, which both renderers use. The image (like prism's constant background) lights
paths of at most max_depth + 1 segments, a point light max_depth + 2, so Mitsuba's
max_depth is prism's + 1 here.

Each renderer's per-pixel mean and its variance of the mean come from K independent
renders (other seeds; prism through its Python module, `pip install .`). A
Z-test per pixel channel (z = Δ / √(var₁ + var₂), as Mitsuba's own render tests do)
then says whether the images agree within both renderers' noise. The variances are
estimated from K runs, so z has heavier tails than a normal variable: the fraction past
|z| = 3 that agreement gives is simulated with Gaussian data and the same K.

Needs `pip install mitsuba` (its LLVM backend wants libLLVM ≥ 16 on AVX-512 CPUs:
`apt-get install libllvm19`) and a built prism.

    python3 bench/peers/mitsuba_path.py [--scene cornell|cornell_point|sky] [--size 96]
        [--prism-spp 128] [--mitsuba-spp 128] [--runs 8] [--max-depth 6]
"""

import argparse
import math
import tempfile
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
INTENSITY = 20.0
# Lower than the scene's spot light: a point light just under the ceiling would light it
# with a near-singular 1/d² and make both renderers' noise needlessly large.
LIGHT = (2.78, 4.5, 2.8)

# The panel light: centre, half sizes in x and z, emission, diffuse reflectance (the scene
# file's).
PANEL = ((2.78, 5.4885, 2.795), (0.65, 0.525), (18.4, 14.0, 6.75), (0.78, 0.78, 0.78))

# (translate, rotate about y in degrees, scale, material) of every cube: the scene file's.
CUBES = [
    ((2.78, -0.05, 2.796), 0, (2.83, 0.05, 2.85), "white"),
    ((2.78, 5.538, 1.108), 0, (2.83, 0.05, 1.162), "white"),
    ((2.78, 5.538, 4.483), 0, (2.83, 0.05, 1.163), "white"),
    ((1.04, 5.538, 2.795), 0, (1.09, 0.05, 0.525), "white"),
    ((4.52, 5.538, 2.795), 0, (1.09, 0.05, 0.525), "white"),
    ((2.78, 2.744, 5.642), 0, (2.83, 2.8, 0.05), "white"),
    ((5.61, 2.744, 2.796), 0, (0.05, 2.8, 2.85), "red"),
    ((-0.05, 2.744, 2.796), 0, (0.05, 2.8, 2.85), "green"),
    ((1.86, 0.825, 1.69), -17, (0.825, 0.825, 0.825), "white"),
    ((3.68, 1.65, 3.51), 17, (0.825, 1.65, 0.825), "white"),
]
COLOURS = {"white": (0.73, 0.73, 0.73), "red": (0.63, 0.065, 0.05), "green": (0.14, 0.45, 0.091)}
CAMERA = dict(origin=(2.78, 2.73, -8.0), target=(2.78, 2.73, 0.0), up=(0, 1, 0), fov=39.3)


def prism_scene(max_depth, panel):
    lines = [
        "[camera]",
        f"position = {list(CAMERA['origin'])}",
        f"look_at = {list(CAMERA['target'])}",
        f"up = {list(CAMERA['up'])}",
        f"fov_deg = {CAMERA['fov']}",
        "[render]",
        'integrator = "path"',
        'sampler = "random"',
        f"max_depth = {max_depth}",
    ]
    for name, c in COLOURS.items():
        lines += [f"[materials.{name}]", f"diffuse = {list(c)}", "ambient = [0, 0, 0]"]
    for t, ry, s, m in CUBES:
        lines += ["[[objects]]", 'type = "box"', f"rotate = [0, {ry}, 0]", f"translate = {list(t)}",
                  f"scale = {list(s)}", f'material = "{m}"']
    if panel:
        centre, (hx, hz), emission, diffuse = PANEL
        lines += ["[materials.light]", f"diffuse = {list(diffuse)}", f"emission = {list(emission)}",
                  "[[objects]]", 'type = "quad"', f"translate = {list(centre)}", f"scale = [{hx}, 1, {hz}]",
                  'material = "light"']
    else:
        lines += ["[[lights]]", 'type = "point"', f"position = {list(LIGHT)}", f"intensity = {INTENSITY}",
                  "attenuation = [0, 0, 1]"]
    return "\n".join(lines) + "\n"


# tools/make_sky.py's sky, written as a float EXR (write_sky) rather than read from
# scenes/assets/sky.hdr: RGBE decoders differ (the image crate decodes m·2^(e−136), Mitsuba
# (m + 0.5)·2^(e−136)), which alone moved the sky seen by the camera by 0.2 %.
SKY = Path(tempfile.gettempdir()) / "prism-mitsuba-sky.exr"
MITSUBA_SKY = Path(tempfile.gettempdir()) / "prism-mitsuba-sky-rows.exr"
SKY_ROTATION = 150.0
SKY_CAMERA = dict(origin=(0.0, 1.6, 5.0), target=(0.0, 0.7, 0.0), up=(0, 1, 0), fov=45.0)
# (centre, radius, colour) of the sphere; (translate, scale, colour) of the slab.
SKY_SPHERE = ((0.0, 0.8, 0.0), 0.8, (0.7, 0.45, 0.3))
SKY_SLAB = ((0.0, -0.05, 0.0), (4.0, 0.05, 4.0), (0.6, 0.6, 0.6))


def write_sky(mi):
    sys.path.insert(0, str(ROOT / "tools"))
    import make_sky

    sky = make_sky.sky()
    mi.Bitmap(sky, pixel_format=mi.Bitmap.PixelFormat.RGB).write(str(SKY))
    # Mitsuba's envmap places row j of an H-row image at θ = π·j/(H − 1) (measured: rows
    # from pole to pole), prism at θ = π·(j + ½)/H, texel centres (columns agree). Rows
    # 0, ½, 1, ..., H − 1 of prism's image, 2H + 1 of them, put Mitsuba's row breakpoints
    # exactly on prism's, so both blend the same radiance function.
    half = 0.5 * (sky[:-1] + sky[1:])
    rows = [sky[0]]
    for j in range(sky.shape[0]):
        rows.append(sky[j])
        rows.append(half[j] if j + 1 < sky.shape[0] else sky[-1])
    mi.Bitmap(np.stack(rows).astype(np.float32), pixel_format=mi.Bitmap.PixelFormat.RGB).write(str(MITSUBA_SKY))


def prism_sky_scene(max_depth):
    (c, r, sphere_colour), (t, s, slab_colour) = SKY_SPHERE, SKY_SLAB
    return "\n".join([
        "[camera]",
        f"position = {list(SKY_CAMERA['origin'])}",
        f"look_at = {list(SKY_CAMERA['target'])}",
        f"up = {list(SKY_CAMERA['up'])}",
        f"fov_deg = {SKY_CAMERA['fov']}",
        "[render]",
        'integrator = "path"',
        'sampler = "random"',
        f"max_depth = {max_depth}",
        "[environment]",
        f'image = "{SKY}"',
        f"rotation_deg = {SKY_ROTATION}",
        "[materials.ball]", f"diffuse = {list(sphere_colour)}",
        "[materials.slab]", f"diffuse = {list(slab_colour)}",
        "[[objects]]", 'type = "sphere"', f"center = {list(c)}", f"radius = {r}", 'material = "ball"',
        "[[objects]]", 'type = "box"', f"translate = {list(t)}", f"scale = {list(s)}", 'material = "slab"',
    ]) + "\n"


def sensor(mi, camera, size, spp, seed):
    """Mitsuba's pinhole camera of prism's vertical fov, with the box pixel filter."""
    T = mi.ScalarTransform4f
    return {
        "type": "perspective",
        "fov": camera["fov"],
        "fov_axis": "y",
        "to_world": T().look_at(origin=camera["origin"], target=camera["target"], up=camera["up"]),
        "sampler": {"type": "independent", "sample_count": spp, "seed": seed},
        "film": {"type": "hdrfilm", "width": size, "height": size, "rfilter": {"type": "box"},
                 "pixel_format": "rgb"},
    }


def mitsuba_sky_scene(mi, size, spp, max_depth, seed):
    T = mi.ScalarTransform4f
    (c, r, sphere_colour), (t, s, slab_colour) = SKY_SPHERE, SKY_SLAB
    diffuse = lambda rgb: {"type": "diffuse", "reflectance": {"type": "rgb", "value": list(rgb)}}
    return {
        "type": "scene",
        # The image, like render.background, is found by bounced rays and by shadow rays
        # cast only where a path may bounce on: paths of at most max_depth + 1 segments.
        "integrator": {"type": "path", "max_depth": max_depth + 1},
        "sensor": sensor(mi, SKY_CAMERA, size, spp, seed),
        "sky": {"type": "envmap", "filename": str(MITSUBA_SKY),
                "to_world": T().rotate(axis=[0, 1, 0], angle=SKY_ROTATION)},
        "ball": {"type": "sphere", "center": c, "radius": r, "bsdf": diffuse(sphere_colour)},
        "slab": {"type": "cube", "to_world": T().translate(t) @ T().scale(s), "bsdf": diffuse(slab_colour)},
    }


def mitsuba_scene(mi, size, spp, max_depth, seed, panel):
    T = mi.ScalarTransform4f
    scene = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": max_depth + (1 if panel else 2)},
        "sensor": sensor(mi, CAMERA, size, spp, seed),
    }
    if panel:
        # Mitsuba's rectangle is [-1, 1]² of z = 0 facing +z: turned about x by 90° it faces
        # -y, its local y along +z.
        centre, (hx, hz), emission, diffuse = PANEL
        scene["light"] = {
            "type": "rectangle",
            "to_world": T().translate(centre) @ T().rotate(axis=[1, 0, 0], angle=90) @ T().scale([hx, hz, 1]),
            "emitter": {"type": "area", "radiance": {"type": "rgb", "value": list(emission)}},
            "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": list(diffuse)}},
        }
    else:
        scene["light"] = {"type": "point", "position": LIGHT,
                          "intensity": {"type": "rgb", "value": [math.pi * INTENSITY] * 3}}
    for i, (t, ry, s, m) in enumerate(CUBES):
        scene[f"cube{i}"] = {
            "type": "cube",
            "to_world": T().translate(t) @ T().rotate(axis=[0, 1, 0], angle=ry) @ T().scale(s),
            "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": list(COLOURS[m])}},
        }
    return scene


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", choices=["cornell", "cornell_point", "sky"], default="cornell")
    ap.add_argument("--size", type=int, default=96)
    ap.add_argument("--prism-spp", type=int, default=128)
    ap.add_argument("--mitsuba-spp", type=int, default=128)
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--max-depth", type=int, default=6)
    args = ap.parse_args()
    try:
        import mitsuba as mi
    except ImportError:
        sys.exit("needs Mitsuba 3: pip install mitsuba (and apt-get install libllvm19 on AVX-512 CPUs)")
    mi.set_variant("llvm_ad_rgb")
    import prism

    def mean_and_variance(images):
        images = np.stack(images)
        return images.mean(axis=0), images.var(axis=0, ddof=1) / len(images)

    sky = args.scene == "sky"
    if sky:
        write_sky(mi)
    panel = args.scene == "cornell"
    scene = prism.loads(prism_sky_scene(args.max_depth) if sky else prism_scene(args.max_depth, panel))

    def twin(mi, size, spp, max_depth, seed):
        if sky:
            return mitsuba_sky_scene(mi, size, spp, max_depth, seed)
        return mitsuba_scene(mi, size, spp, max_depth, seed, panel)
    start = time.time()
    p_mean, p_var = mean_and_variance(
        [scene.render(spp=args.prism_spp, seed=k + 1, width=args.size, height=args.size)[0]
         for k in range(args.runs)])
    prism_seconds = time.time() - start
    start = time.time()
    m_mean, m_var = mean_and_variance(
        [np.array(mi.render(mi.load_dict(twin(mi, args.size, args.mitsuba_spp, args.max_depth, k + 1))))
         for k in range(args.runs)])
    mitsuba_seconds = time.time() - start

    z = (p_mean - m_mean) / np.sqrt(np.maximum(p_var + m_var, 1e-12))
    past3 = float(np.mean(np.abs(z) > 3))
    # The same statistic for two renderers that agree: Gaussian runs of equal variance.
    rng = np.random.default_rng(0)
    a, b = rng.standard_normal((2, args.runs, 200_000))
    z_agree = (a.mean(0) - b.mean(0)) / np.sqrt((a.var(0, ddof=1) + b.var(0, ddof=1)) / args.runs)
    expected = float(np.mean(np.abs(z_agree) > 3))
    rel = float(np.abs(p_mean.mean() - m_mean.mean()) / m_mean.mean())
    print(f"prism {args.runs}×{args.prism_spp} spp: {prism_seconds:.1f} s; Mitsuba {args.runs}×{args.mitsuba_spp} spp: "
          f"{mitsuba_seconds:.1f} s ({args.size}², max_depth {args.max_depth} bounces)")
    print(f"image means: prism {p_mean.mean():.5f}, Mitsuba {m_mean.mean():.5f} (relative difference {rel:.2e})")
    print(f"pixel channels past |z| = 3: {100 * past3:.2f} % ({100 * expected:.2f} % where the images agree); "
          f"median |z| {float(np.median(np.abs(z))):.3f} ({float(np.median(np.abs(z_agree))):.3f} for agreement)")
    if past3 > 2 * expected + 0.001:
        sys.exit(1)


if __name__ == "__main__":
    main()
