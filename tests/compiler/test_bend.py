"""bend: its step is safe (no surface within the distance it returns, checked by
sampling the bent field), near its axis and out at the ends of a long bar; it matches
the oracle in f32 and f64 in every layout; its 1/L step scale is needed; a very loose
bound is warned about; unbounded children are an error."""
import numpy as np
import pytest

import reference_sdf
from deform_checks import assert_no_surface_within, deformed_field, raw_value_overstates
from kernels import eval_kernel
from sdfc.language import SdfcError, parse_string

HEAD = "material m { color (1, 1, 1) }\ncamera { position (0.3, 1, 9) fov 60 }\n"
BENT = """bend { rate 35 translate (0.2, -0.3, 0) material m
    box { extents (1.6, 0.15, 0.3) }
    capsule { a (-1.2, 0.4, 0) b (1.2, 0.4, 0) radius 0.08 }
}"""


def _field(node, p):
    """The bent shapes' own field (deform_checks.deformed_field): xy turned by k x."""
    def turn(q, k):
        t = k * q[:, 0]
        return np.stack([q[:, 0] * np.cos(t) + q[:, 1] * np.sin(t), q[:, 1] * np.cos(t) - q[:, 0] * np.sin(t),
                         q[:, 2]], 1)
    return deformed_field(node, turn)(p)


@pytest.mark.parametrize("precision", ["f32", "f64"])
@pytest.mark.parametrize("layout,width", [("scalar", 1), ("object", 8), ("ray", 8)])
def test_bend_steps_are_safe_near_its_axis_and_at_its_ends(layout, width, precision):
    scene = parse_string(HEAD + BENT + "\n", "bend.sdf").with_settings(precision=precision)
    node = scene.objects[0].node
    rng = np.random.default_rng(4)
    near_axis = np.stack([0.2 + rng.normal(size=200) * 1e-3, -0.3 + rng.normal(size=200) * 1e-3,
                          rng.uniform(-1, 1, 200)], 1)
    ends = np.stack([rng.choice([-1.0, 1.0], 200) * rng.uniform(1.2, 2.2, 200), rng.uniform(-0.5, 1.5, 200),
                     rng.uniform(-0.5, 0.5, 200)], 1)
    pts = np.concatenate([rng.uniform(-3, 3, size=(300, 3)), near_axis, ends, [[0.2, -0.3, 0.0], [0.2, -0.3, -0.0]]])
    got = eval_kernel(scene, layout, width)(pts).astype(np.float64)
    assert np.all(np.isfinite(got))
    want = reference_sdf.scene_distance(scene, pts)
    assert np.abs(got - want).max() < 2e-5 * (1 + np.abs(want).max())
    assert_no_surface_within(lambda q: _field(node, q), pts, got, rng)


def test_the_step_scale_is_needed():
    """The child's raw value at the bent point overstates the distance somewhere: without
    the 1/L step a sphere of that radius would reach the surface."""
    scene = parse_string(HEAD + BENT + "\n", "bend.sdf")
    node = scene.objects[0].node
    rng = np.random.default_rng(6)
    pts = rng.uniform(-2.5, 2.5, size=(3000, 3))
    assert raw_value_overstates(lambda q: _field(node, q), pts, rng)


def test_a_bar_bends_towards_plus_y_at_both_ends():
    scene = parse_string(HEAD + "bend { rate 30 material m  box { extents (2, 0.05, 0.05) } }\n", "b.sdf")
    node = scene.objects[0].node
    d = reference_sdf.scene_distance(scene, np.array([[0.0, 0.0, 0.0], [1.5, 0.0, 0.0], [-1.5, 0.0, 0.0]]))
    assert d[0] < 0  # the middle stays put
    assert d[1] > 0 and d[2] > 0  # the ends have left the x axis
    ys = np.linspace(-2, 2, 4001)
    for x in (1.0, -1.0):  # the centre line u_y = 0 crosses x at y = x tan(k x) = 0.577
        f = _field(node, np.stack([np.full_like(ys, x), ys, np.zeros_like(ys)], 1))
        assert f.min() < 0 and abs(ys[np.argmin(f)] - np.tan(np.radians(30))) < 0.01


def test_a_loose_bend_is_warned_and_unbounded_children_are_an_error():
    scene = parse_string(HEAD + "bend { rate 300  material m  box { extents (3, 0.2, 0.2) } }\n", "b.sdf")
    assert any("bend" in w and "loose bound" in w and "b.sdf:3" in w for w in scene.warnings), scene.warnings
    calm = parse_string(HEAD + "bend { rate 5  material m  box { extents (1, 0.2, 0.2) } }\n", "b.sdf")
    assert not [w for w in calm.warnings if "bend" in w]
    with pytest.raises(SdfcError) as info:
        parse_string(HEAD + "bend { rate 10  material m  plane { normal (0, 1, 0) } }\n", "b.sdf")
    assert "bend cannot hold a plane" in info.value.message and info.value.span.line == 3
