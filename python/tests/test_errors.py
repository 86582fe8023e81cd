"""prism's errors as Python exceptions, with the CLI's message text."""

from pathlib import Path

import numpy as np
import pytest

import prism
from conftest import run_cli

# The value of fov_deg is a string: line 4, column 11 (after `fov_deg = `).
BAD = """[camera]
position = [0.0, 1.0, 6.0]
look_at = [0.0, 0.0, 0.0]
fov_deg = "wide"
"""


def test_bad_scene_text_names_line_and_column():
    with pytest.raises(prism.SceneError) as raised:
        prism.load(BAD)
    assert isinstance(raised.value, prism.PrismError)
    assert str(raised.value).startswith("<string>:4:11: ")


def test_the_message_is_the_clis(prism_cli, tmp_path):
    scene = tmp_path / "bad.toml"
    scene.write_text(BAD)
    cli = run_cli(prism_cli, "render", scene, "-o", tmp_path / "x.png", check=False)
    assert cli.returncode == 2
    with pytest.raises(prism.SceneError) as raised:
        prism.load(scene)
    assert f"error: {raised.value}" in cli.stderr
    with pytest.raises(prism.SceneError) as from_text:
        prism.loads(BAD)
    assert str(from_text.value) == str(raised.value).replace(str(scene), "<string>")


def test_a_missing_file_raises_file_error(tmp_path):
    missing = tmp_path / "missing.toml"
    for source in (missing, str(missing)):
        with pytest.raises(prism.FileError) as raised:
            prism.load(source)
        assert isinstance(raised.value, OSError)
        assert str(raised.value).startswith(f"{missing}: ")


def test_a_path_is_never_read_as_text(tmp_path):
    # A pathlib.Path holding `=` is a file name, however it looks.
    with pytest.raises(prism.FileError):
        prism.load(Path(tmp_path / "spp=16.toml"))
    # ...and a str naming an existing file with `=` in its name is that file.
    named = tmp_path / "spp=16.toml"
    named.write_text(BAD)
    with pytest.raises(prism.SceneError, match=r"spp=16\.toml:4:11: "):
        prism.load(str(named))


def test_load_refuses_other_types():
    with pytest.raises(TypeError, match="expected a str or os.PathLike, got int"):
        prism.load(3)


def test_relative_assets_in_text_resolve_against_base_dir(tmp_path):
    text = BAD.replace('"wide"', "40") + (
        '[[objects]]\ntype = "mesh"\nfile = "assets/nope.obj"\n'
    )
    with pytest.raises(prism.PrismError, match=r"assets/nope\.obj") as raised:
        prism.loads(text, base_dir=tmp_path)
    assert str(tmp_path) in str(raised.value)


@pytest.mark.parametrize(
    "a, b, message",
    [
        (np.zeros((4, 4, 3)), np.zeros((4, 5, 3)), "images differ in size: a is 4x4, b is 5x4"),
        (np.zeros((4, 4)), np.zeros((4, 4)), r"a: expected an image of shape \(height, width, 3\)"),
        (np.zeros((4, 4, 3)), np.full((4, 4, 3), np.nan), "b: 16 pixels hold NaN or Inf"),
    ],
)
def test_diff_refuses_bad_images(a, b, message):
    with pytest.raises(ValueError, match=message):
        prism.diff(a, b)


def test_diff_refuses_an_unknown_metric():
    with pytest.raises(ValueError, match='metric "ssim": expected rmse, psnr or flip'):
        prism.diff(np.zeros((2, 2, 3)), np.zeros((2, 2, 3)), "ssim")
