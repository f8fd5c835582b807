"""twist: its step is safe (no surface within the distance it returns, checked by
sampling the twisted field), near the axis too; it matches the oracle in f32 and f64;
a very loose bound is warned about; unbounded children are an error."""
import numpy as np
import pytest

import reference_sdf
from deform_checks import assert_no_surface_within, deformed_field, raw_value_overstates
from kernels import eval_kernel
from sdfc.language import SdfcError, parse_string

HEAD = "material m { color (1, 1, 1) }\ncamera { position (0.3, 1, 9) fov 60 }\n"
TWISTED = """twist { rate 60 translate (0.2, 0, 0) material m
    box { extents (0.8, 2, 0.2) }
    capsule { a (0.6, -2, 0.3) b (0.6, 2, 0.3) radius 0.1 }
}"""


def _field(node, p):
    """The twisted shapes' own field (deform_checks.deformed_field): xz turned by k y."""
    def turn(q, k):
        t = k * q[:, 1]
        return np.stack([q[:, 0] * np.cos(t) - q[:, 2] * np.sin(t), q[:, 1],
                         q[:, 0] * np.sin(t) + q[:, 2] * np.cos(t)], 1)
    return deformed_field(node, turn)(p)


@pytest.mark.parametrize("precision", ["f32", "f64"])
@pytest.mark.parametrize("layout,width", [("scalar", 1), ("object", 8), ("ray", 8)])
def test_twist_steps_are_safe_near_and_far_from_its_axis(layout, width, precision):
    scene = parse_string(HEAD + TWISTED + "\n", "twist.sdf").with_settings(precision=precision)
    node = scene.objects[0].node
    rng = np.random.default_rng(3)
    near_axis = np.stack([0.2 + rng.normal(size=300) * 1e-3, rng.uniform(-3, 3, 300), rng.normal(size=300) * 1e-3], 1)
    pts = np.concatenate([rng.uniform(-4, 4, size=(300, 3)), near_axis, [[0.2, 0.0, 0.0], [0.2, -0.0, -0.0]]])
    got = eval_kernel(scene, layout, width)(pts).astype(np.float64)
    assert np.all(np.isfinite(got))
    want = reference_sdf.scene_distance(scene, pts)
    assert np.abs(got - want).max() < 2e-5 * (1 + np.abs(want).max())
    # no sign change of the field within the returned distance (shrunk by the tolerance)
    assert_no_surface_within(lambda q: _field(node, q), pts, got, rng)


def test_the_step_scale_is_needed():
    """Without the 1/L step the child's value would overstate the distance: the check
    above would fail (here: some point has a surface closer than the raw value)."""
    scene = parse_string(HEAD + TWISTED + "\n", "twist.sdf")
    node = scene.objects[0].node
    rng = np.random.default_rng(5)
    pts = rng.uniform(-2.5, 2.5, size=(3000, 3))
    assert raw_value_overstates(lambda q: _field(node, q), pts, rng)


def test_a_loose_twist_is_warned_and_unbounded_children_are_an_error():
    scene = parse_string(HEAD + "twist { rate 400  material m  box { extents (1, 3, 0.2) } }\n", "t.sdf")
    assert any("loose bound" in w and "t.sdf:3" in w for w in scene.warnings), scene.warnings
    calm = parse_string(HEAD + "twist { rate 10  material m  box { extents (1, 3, 0.2) } }\n", "t.sdf")
    assert not [w for w in calm.warnings if "twist" in w]
    with pytest.raises(SdfcError) as info:
        parse_string(HEAD + "twist { rate 10  material m  plane { normal (0, 1, 0) } }\n", "t.sdf")
    assert "twist cannot hold a plane" in info.value.message and info.value.span.line == 3
