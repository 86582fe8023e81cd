"""prism.trace against a sphere whose hits are known in closed form."""

import numpy as np
import pytest

import prism

CENTRE = np.array([1.0, 2.0, -3.0])
RADIUS = 1.5
SCENE = f"""
[camera]
position = [0.0, 0.0, 10.0]
look_at = [0.0, 0.0, 0.0]

[[objects]]
type = "sphere"
center = {CENTRE.tolist()}
radius = {RADIUS}

[[lights]]
type = "point"
position = [0.0, 10.0, 10.0]
"""


def test_closest_hits_on_a_sphere_match_the_formula(gpu):
    scene = prism.loads(SCENE)
    rng = np.random.default_rng(1)
    n = 1000
    # Rays along -z from a plane z = 7 above the sphere, offsets up to 1.2 r from its
    # axis: inside r they hit at t = (7 - z_c) - sqrt(r^2 - d^2), outside they miss.
    offsets = rng.uniform(-1.2 * RADIUS, 1.2 * RADIUS, size=(n, 2))
    origins = np.column_stack([CENTRE[0] + offsets[:, 0], CENTRE[1] + offsets[:, 1],
                               np.full(n, 7.0)])
    directions = np.tile([0.0, 0.0, -2.0], (n, 1))  # not unit: t in units of it
    d2 = (offsets**2).sum(axis=1)
    inside = d2 < RADIUS**2
    # Grazing rays are left out of the hit/miss comparison (f32 rounding decides them).
    clear = np.abs(np.sqrt(d2) - RADIUS) > 1e-4

    hits = prism.trace(scene, origins, directions)

    assert hits["t"].dtype == np.float32 and hits["prim"].dtype == np.uint32
    assert hits["uv"].shape == (n, 2) and hits["normal"].shape == (n, 3)
    assert np.array_equal(hits["hit"][clear], inside[clear])
    miss = ~hits["hit"]
    assert np.all(hits["t"][miss] == -1.0)
    assert np.all(hits["prim"][miss] == 0xFFFFFFFF)
    assert np.all(hits["prim"][hits["hit"]] == 0)
    on = inside & clear
    expected_t = ((7.0 - CENTRE[2]) - np.sqrt(RADIUS**2 - d2[on])) / 2.0
    np.testing.assert_allclose(hits["t"][on], expected_t, rtol=0, atol=3e-5)
    points = origins[on] + hits["t"][on, None] * directions[on]
    np.testing.assert_allclose(hits["normal"][on], (points - CENTRE) / RADIUS, atol=1e-4)


def test_any_hit_and_t_max(gpu):
    scene = prism.loads(SCENE)
    origins = [[CENTRE[0], CENTRE[1], 7.0]] * 2
    directions = [[0.0, 0.0, -1.0]] * 2
    near = 7.0 - CENTRE[2] - RADIUS  # 8.5
    closest = prism.trace(scene, origins, directions)
    assert list(closest["t"]) == pytest.approx([near] * 2, abs=3e-5)
    shadow = prism.trace(scene, origins, directions, any_hit=True, t_max=near - 0.01)
    assert not shadow["hit"].any()
    shadow = prism.trace(scene, origins, directions, any_hit=True, t_max=near + 0.01)
    assert shadow["hit"].all()


def test_float64_input_and_no_rays(gpu):
    scene = prism.loads(SCENE)
    empty = prism.trace(scene, np.zeros((0, 3)), np.zeros((0, 3)))
    assert empty["t"].shape == (0,) and empty["normal"].shape == (0, 3)


@pytest.mark.parametrize(
    "origins, directions, message",
    [
        (np.zeros((4, 2)), np.zeros((4, 3)), r"origins: expected shape \(N, 3\)"),
        (np.zeros((4, 3)), np.zeros(3), r"directions: expected shape \(N, 3\)"),
        (np.zeros((4, 3)), np.zeros((5, 3)), "differ in length: 4 and 5"),
    ],
)
def test_wrong_shapes_raise_value_error(origins, directions, message):
    with pytest.raises(ValueError, match=message):
        prism.trace(prism.loads(SCENE), origins, directions)
