"""twist: its step is safe (no surface within the distance it returns, checked by
sampling the twisted field), near the axis too; it matches the oracle in f32 and f64;
a very loose bound is warned about; unbounded children are an error."""
import numpy as np
import pytest

import reference_sdf
from kernels import eval_kernel
from sdfc.language import SdfcError, parse_string

HEAD = "material m { color (1, 1, 1) }\ncamera { position (0.3, 1, 9) fov 60 }\n"
TWISTED = """twist { rate 60 translate (0.2, 0, 0) material m
    box { extents (0.8, 2, 0.2) }
    capsule { a (0.6, -2, 0.3) b (0.6, 2, 0.3) radius 0.1 }
}"""


def _field(node, p):
    """The twisted shapes' own field: the children at the turned-back point (its zero
    set is the surface; its values are not distances)."""
    o, m, s, k = (np.array(node.params[0:3]), np.array(node.params[3:12]).reshape(3, 3),
                  node.params[12], node.params[13])
    q = (p - o) @ m / s
    t = k * q[:, 1]
    u = np.stack([q[:, 0] * np.cos(t) - q[:, 2] * np.sin(t), q[:, 1], q[:, 0] * np.sin(t) + q[:, 2] * np.cos(t)], 1)
    return reference_sdf._children(node, o + (u @ m.T) * s)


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
    f0 = _field(node, pts)
    for _ in range(40):
        u = rng.normal(size=pts.shape)
        u *= (rng.uniform(size=(len(pts), 1)) ** (1 / 3)) / np.linalg.norm(u, axis=1, keepdims=True)
        f = _field(node, pts + u * np.maximum(np.abs(got) - 1e-5, 0.0)[:, None])
        crossed = (np.sign(f) != np.sign(f0)) & (np.abs(f0) > 1e-5) & (np.abs(f) > 1e-5)
        assert not crossed.any(), pts[crossed][:3]


def test_the_step_scale_is_needed():
    """Without the 1/L step the child's value would overstate the distance: the check
    above would fail (here: some point has a surface closer than the raw value)."""
    scene = parse_string(HEAD + TWISTED + "\n", "twist.sdf")
    node = scene.objects[0].node
    rng = np.random.default_rng(5)
    pts = rng.uniform(-2.5, 2.5, size=(3000, 3))
    raw = _field(node, pts)
    crossed = np.zeros(len(pts), bool)
    for _ in range(40):
        u = rng.normal(size=pts.shape)
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        crossed |= (np.sign(_field(node, pts + u * np.abs(raw)[:, None] * 0.999)) != np.sign(raw)) & (np.abs(raw) > 1e-3)
    assert crossed.any()


def test_a_loose_twist_is_warned_and_unbounded_children_are_an_error():
    scene = parse_string(HEAD + "twist { rate 400  material m  box { extents (1, 3, 0.2) } }\n", "t.sdf")
    assert any("loose bound" in w and "t.sdf:3" in w for w in scene.warnings), scene.warnings
    calm = parse_string(HEAD + "twist { rate 10  material m  box { extents (1, 3, 0.2) } }\n", "t.sdf")
    assert not [w for w in calm.warnings if "twist" in w]
    with pytest.raises(SdfcError) as info:
        parse_string(HEAD + "twist { rate 10  material m  plane { normal (0, 1, 0) } }\n", "t.sdf")
    assert "twist cannot hold a plane" in info.value.message and info.value.span.line == 3
