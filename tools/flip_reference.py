"""Reference FLIP values for the crafted images in src/metrics/flip.rs's tests, computed
with the FLIP authors' own implementation (pip install flip-evaluator numpy pillow).

The images are built the same way in the Rust test: a gradient with a sine band and a
red rectangle, 64x48, then four deterministic distortions, all quantised to 8 bits.
"""
import flip_evaluator as flip
import numpy as np

H, W = 48, 64
y, x = np.mgrid[0:H, 0:W]
ref = np.stack([x / W, y / H, 0.5 + 0.5 * np.sin(x / 5.0)], -1).astype(np.float32)
ref[20:30, 10:40] = [0.9, 0.1, 0.1]
cases = {
    "offset": np.clip(ref + 0.1, 0, 1),
    "shift": np.roll(ref, 2, axis=1),
    "blur": (ref + np.roll(ref, 1, 0) + np.roll(ref, 1, 1) + np.roll(ref, -1, 0)) / 4,
    "dark": ref * 0.1,
}
quantise = lambda a: (np.round(a * 255) / 255).astype(np.float32)
for name, img in cases.items():
    _, mean, _ = flip.evaluate(quantise(ref), quantise(img), "LDR", applyMagma=False)
    print(f"{name} {mean:.6f}")
