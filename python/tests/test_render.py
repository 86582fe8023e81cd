"""Scene.render against the CLI: the same scene, samples and seed give the same image,
bit for bit, and the same statistics."""

import json

import numpy as np
import pytest

import prism
from conftest import SCENES, run_cli

SCENE = SCENES / "minimal.toml"
SETTINGS = dict(spp=8, seed=7, width=48, height=32)


def test_render_equals_the_cli_bit_for_bit(gpu, prism_cli, tmp_path):
    out, stats_file = tmp_path / "out.exr", tmp_path / "stats.json"
    flags = [f"--{k}={v}" for k, v in SETTINGS.items()]
    run_cli(prism_cli, "render", SCENE, "-o", out, "--stats", stats_file, *flags)
    cli_image = prism.read_image(out)
    cli_stats = json.loads(stats_file.read_text())

    image, stats = prism.load(SCENE).render(**SETTINGS)

    assert image.dtype == np.float32 and image.shape == (32, 48, 3)
    assert np.array_equal(image, cli_image)
    # read_image shares the conversion to NumPy, so the layout is checked on its own too,
    # from the scene file: the top row is sky (background [0.1, 0.1, 0.15]); the red
    # sphere is left of the green one (x -0.9 and 0.9, camera on the z axis).
    np.testing.assert_allclose(image[0], np.tile([0.1, 0.1, 0.15], (48, 1)), rtol=1e-5)
    redness = image[..., 0] - image[..., 1]
    assert redness[:, :24].max() > 0.3 and redness[:, 24:].min() < -0.3
    for key in ("width", "height", "spp", "seed", "sampler", "mean_spp", "estimated_rmse",
                "stopped_by", "rays", "rays_by_kind", "features", "shader_features"):
        assert stats[key] == cli_stats[key], key
    assert stats["samples_done"] == 8 and stats["passes"] >= 1
    assert stats["adapter"] == gpu


def test_a_scene_renders_again_the_same_and_a_new_seed_differs(gpu):
    scene = prism.load(SCENE)
    a, _ = scene.render(**SETTINGS)
    b, _ = scene.render(**SETTINGS)
    c, _ = scene.render(**{**SETTINGS, "seed": 8})
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_scene_text_renders_as_its_file(gpu):
    text = SCENE.read_text()
    from_text, _ = prism.load(text).render(**SETTINGS)
    from_file, _ = prism.load(str(SCENE)).render(**SETTINGS)
    assert np.array_equal(from_text, from_file)
    assert prism.loads(text).source == "<string>"


def test_every_cli_sampler_name_renders(gpu):
    scene = prism.load(SCENE)
    for name in ("sobol", "center", "grid", "random", "jittered", "poisson", "adaptive"):
        image, stats = scene.render(spp=4, width=8, height=8, sampler=name)
        assert stats["sampler"] == name and image.shape == (8, 8, 3)


def test_a_stop_rule_without_spp_is_capped_as_in_the_cli(gpu):
    _, stats = prism.load(SCENE).render(width=16, height=16, target_error=0.05)
    assert stats["spp"] == 65536
    assert stats["stopped_by"] == "target_error"
    assert stats["estimated_rmse"] <= 0.05


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(sampler="bogus"), 'sampler "bogus": expected one of: center, grid'),
        (dict(spp=0), "spp and tile size must be at least 1"),
        (dict(sampler="grid", spp=8), "grid"),
        (dict(target_error=0.0), "--target-error 0: expected a positive number"),
        (dict(time_limit=-1.0), "--time-limit must be a positive number of seconds"),
        (dict(sampler="jittered", time_limit=1.0), "the jittered sampler lays its pattern"),
        (dict(width=0), "width"),
    ],
)
def test_bad_options_raise_value_errors_with_the_cli_message(kwargs, message):
    # Checked before the device opens: no GPU needed.
    with pytest.raises(ValueError, match=None) as raised:
        prism.load(SCENE).render(**kwargs)
    assert message in str(raised.value)


def test_output_layers_equal_the_clis_layered_exr(gpu, prism_cli, tmp_path):
    out = tmp_path / "layers.exr"
    flags = [f"--{k}={v}" for k, v in SETTINGS.items()]
    run_cli(prism_cli, "render", SCENE, "-o", out, "--aov", "albedo,depth,primitive,spp", *flags)
    image, _, layers = prism.load(SCENE).render(**SETTINGS, aovs="albedo,depth,primitive,spp")
    cli = prism.read_channels(out)
    assert np.array_equal(image, prism.read_image(out))
    for c, name in enumerate("RGB"):
        assert np.array_equal(layers["albedo"][..., c], cli[f"albedo.{name}"])
    assert np.array_equal(layers["depth"], cli["depth.Z"])
    assert np.array_equal(layers["primitive"], cli["primitive.id"])
    assert np.array_equal(layers["spp"], cli["spp.count"])
    assert sorted(layers) == ["albedo", "depth", "primitive", "spp"]
    assert layers["albedo"].shape == (32, 48, 3) and layers["albedo"].dtype == np.float32
    assert layers["depth"].shape == (32, 48) and layers["primitive"].dtype == np.uint32
    assert (layers["spp"] == 8).all()
    # From the scene file: the top row is sky (no hit: depth inf, no id); the floor
    # sphere (id 2, diffuse the default) fills the bottom row; the red sphere (id 0,
    # diffuse [0.8, 0.15, 0.1]) is on the left.
    assert np.isinf(layers["depth"][0]).all() and (layers["primitive"][0] == 2**32 - 1).all()
    assert (layers["primitive"][-1] == 2).all()
    red = layers["primitive"] == 0
    assert red[:, :24].sum() > 50 and red[:, 24:].sum() == 0
    # Inside the red outline (the pixel and its 4 neighbours red) every sample hit red.
    inside = red.copy()
    inside[1:-1, 1:-1] &= red[:-2, 1:-1] & red[2:, 1:-1] & red[1:-1, :-2] & red[1:-1, 2:]
    inside[[0, -1], :] = inside[:, [0, -1]] = False
    assert inside.sum() > 20
    np.testing.assert_allclose(layers["albedo"][inside], np.tile([0.8, 0.15, 0.1], (inside.sum(), 1)), rtol=1e-6)
    with pytest.raises(ValueError, match="unknown output layer \"colour\""):
        prism.load(SCENE).render(**SETTINGS, aovs=["albedo", "colour"])
