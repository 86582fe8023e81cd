"""An image-diff test to copy: render a scene, compare it with a reference image under a
stated FLIP threshold. Renders are stochastic, so the threshold comes from measurement:
with a fixed seed lavapipe renders the same image every time, and the threshold covers
what other seeds (and so other devices' rounding) give.

In a project of your own, the reference is a file you commit, rendered once at high spp
(here it is rendered into a temporary folder at the start of the session).
"""

import numpy as np
import pytest

import prism
from conftest import SCENES

SCENE = SCENES / "minimal.toml"
SIZE = dict(width=64, height=64)
# Mean FLIP of a 16-spp render against the 1024-spp reference, measured over seeds 1..20
# on lavapipe: mean 0.00523, standard deviation 0.00031, largest 0.00582. The threshold
# is the mean + 5.7 sd; the image with red and blue swapped scores 0.18.
FLIP_THRESHOLD = 0.007


@pytest.fixture(scope="module")
def reference(gpu, tmp_path_factory):
    path = tmp_path_factory.mktemp("reference") / "minimal-1024spp.exr"
    image, stats = prism.load(SCENE).render(spp=1024, seed=1000, **SIZE)
    # Its own noise (estimated RMSE 1.6e-4) is small beside a 16-spp render's (~4e-3).
    assert stats["estimated_rmse"] < 2e-4
    prism.write_image(path, image)
    return prism.read_image(path)


def test_render_matches_the_reference(reference):
    image, _ = prism.load(SCENE).render(spp=16, seed=1, **SIZE)
    assert prism.diff(reference, image, "flip") < FLIP_THRESHOLD
    # The threshold would catch a wrong image.
    assert prism.diff(reference, image[..., ::-1], "flip") > 10 * FLIP_THRESHOLD


def test_the_error_estimate_predicts_the_error_against_the_reference(reference):
    """Convergence: each render's measured RMSE against the reference is what the samples
    estimated themselves, and 4x the samples cut it at least as 1/sqrt(n) would. Measured
    over 40 renders (seeds 1..20 at 16 and 64 spp): measured / estimated from 0.79 to 1.21;
    mean RMSE 0.00416 at 16 spp, 0.00142 at 64 (sobol converges faster than 1/sqrt(n))."""
    scene = prism.load(SCENE)
    mean_rmse = {}
    for spp in (16, 64):
        errors = []
        for seed in range(1, 9):
            image, stats = scene.render(spp=spp, seed=seed, **SIZE)
            rmse = prism.diff(reference, image, "rmse")
            assert 0.65 < rmse / stats["estimated_rmse"] < 1.5, (spp, seed)
            errors.append(rmse)
        mean_rmse[spp] = np.mean(errors)
    assert mean_rmse[64] < mean_rmse[16] / 2


def test_diff_metrics_on_known_images():
    a = np.full((8, 8, 3), 0.25, dtype=np.float32)
    b = a + 0.1
    assert prism.diff(a, a, "flip") == 0.0
    assert prism.diff(a, b, "rmse") == pytest.approx(0.1, abs=1e-6)
    # As `prism diff --metric psnr`: peak 1.0, so 20 log10(1 / 0.1) = 20 dB.
    assert prism.diff(a, b, "psnr") == pytest.approx(20.0, abs=1e-4)
    assert prism.diff(a, a, "psnr") == float("inf")
    assert prism.diff(a, b.astype(np.float64).tolist(), "rmse") == pytest.approx(0.1, abs=1e-6)


def test_write_and_read_image_round_trip(tmp_path):
    rng = np.random.default_rng(2)
    image = rng.uniform(0, 4, size=(5, 7, 3)).astype(np.float32)
    prism.write_image(tmp_path / "x.exr", image)
    assert np.array_equal(prism.read_image(tmp_path / "x.exr"), image)
    # PNG stores 8-bit sRGB: values come back within half a step of the encoding.
    prism.write_image(tmp_path / "x.png", image / 4)
    back = prism.read_image(tmp_path / "x.png")
    assert back.shape == (5, 7, 3) and back.dtype == np.float32
    np.testing.assert_allclose(back, image / 4, atol=0.01)
