#!/usr/bin/env python3
"""Writes scenes/assets/sky.hdr: a small procedural sky (a blue gradient to a pale
horizon, a dim ground, a sun 2.5 degrees across) as an equirectangular Radiance HDR
image in prism's convention (row 0 looks up +y; column 0 looks along -z, columns run
towards +x). Standard library and NumPy only; the file is RLE-encoded RGBE."""

import math
import sys

import numpy as np

WIDTH, HEIGHT = 256, 128
SUN_ELEVATION_DEG, SUN_AZIMUTH_DEG, SUN_RADIUS_DEG = 35.0, 60.0, 1.25
SUN_RADIANCE = np.array([1500.0, 1380.0, 1200.0])


def sky() -> np.ndarray:
    v = (np.arange(HEIGHT) + 0.5) / HEIGHT
    u = (np.arange(WIDTH) + 0.5) / WIDTH
    theta = math.pi * v[:, None]
    phi = 2 * math.pi * u[None, :]
    d = np.stack(
        [np.sin(theta) * np.sin(phi), np.cos(theta) + 0 * phi, -np.sin(theta) * np.cos(phi)],
        axis=-1,
    )
    elevation = np.arcsin(np.clip(d[..., 1], -1, 1))
    zenith = np.array([0.12, 0.28, 0.75])
    horizon = np.array([0.85, 0.9, 1.0])
    ground = np.array([0.16, 0.14, 0.12])
    t = np.clip(elevation / (math.pi / 2), 0, 1)[..., None] ** 0.5
    img = np.where(elevation[..., None] >= 0, horizon * (1 - t) + zenith * t, ground)
    e, a = math.radians(SUN_ELEVATION_DEG), math.radians(SUN_AZIMUTH_DEG)
    sun = np.array([math.cos(e) * math.sin(a), math.sin(e), -math.cos(e) * math.cos(a)])
    cos_angle = d @ sun
    # A glow around the sun, and the disk itself.
    img = img + np.clip(cos_angle, 0, 1)[..., None] ** 64 * np.array([0.6, 0.5, 0.3])
    disk = cos_angle >= math.cos(math.radians(SUN_RADIUS_DEG))
    img[disk] = SUN_RADIANCE
    return img.astype(np.float32)


def rgbe(img: np.ndarray) -> np.ndarray:
    m = img.max(axis=-1)
    out = np.zeros(img.shape[:-1] + (4,), np.uint8)
    ok = m > 1e-32
    mant, exp = np.frexp(m[ok])
    scale = mant * 256.0 / m[ok]
    out[ok, :3] = np.clip(img[ok] * scale[:, None], 0, 255).astype(np.uint8)
    out[ok, 3] = (exp + 128).astype(np.uint8)
    return out


def rle_channel(values: bytes) -> bytes:
    """Radiance's new-style run-length code of one channel of one scanline."""
    out, i, n = bytearray(), 0, len(values)
    while i < n:
        run = 1
        while i + run < n and run < 127 and values[i + run] == values[i]:
            run += 1
        if run >= 3:
            out += bytes([128 + run, values[i]])
            i += run
            continue
        start = i
        while i < n and i - start < 128:
            if i + 2 < n and values[i] == values[i + 1] == values[i + 2]:
                break
            i += 1
        out += bytes([i - start]) + values[start:i]
    return bytes(out)


def main() -> None:
    path = sys.argv[1] if len(sys.argv) > 1 else "scenes/assets/sky.hdr"
    pixels = rgbe(sky())
    with open(path, "wb") as f:
        f.write(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n")
        f.write(f"-Y {HEIGHT} +X {WIDTH}\n".encode())
        for row in pixels:
            f.write(bytes([2, 2, WIDTH >> 8, WIDTH & 255]))
            for c in range(4):
                f.write(rle_channel(row[:, c].tobytes()))
    print(f"wrote {path}: {WIDTH}x{HEIGHT}")


if __name__ == "__main__":
    main()
