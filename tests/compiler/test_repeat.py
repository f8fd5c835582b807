"""Domain repetition: its distance is a bound of the true distance to every copy, with
the right sign; cell boundaries are safe; a finite repeat's ball holds every copy, so
culling by it changes nothing; an infinite one has no ball; bad repeats are errors."""
import numpy as np
import pytest

import reference_sdf
from kernels import eval_kernel
from sdfc.language import SdfcError, parse_string
from sdfc.language.bounds import node_ball

HEAD = "material m { color (1, 1, 1) }\ncamera { position (0.3, 1, 9) fov 60 }\n"
REPEATS = {
    "infinite": """repeat { cell (2.5, 0, 2.5) material m
        capsule { a (0, -0.8, 0) b (0.3, 0.8, 0) radius 0.3 }
    }""",
    "finite": """repeat { cell (2, 2, 0) limit (3, 1, 0) translate (0.5, 0, -1) rotate (0, 0, 20) material m
        octahedron { size 0.6 rotation (0, 20, 0) }
        sphere { radius 0.2 position (0, 0.55, 0) }
    }""",
}


def _scene(name):
    return parse_string(HEAD + REPEATS[name] + "\n", f"{name}.sdf")


def _boundary_points(rng):
    """Points on, just inside and just outside cell faces and corners, and random ones."""
    grid = np.stack(np.meshgrid(np.arange(-5, 6) * 1.25, [-1.0, -0.01, 0.0, 0.01, 0.7],
                                np.arange(-3, 4) * 1.0, indexing="ij"), -1).reshape(-1, 3)
    jitter = grid + rng.normal(size=grid.shape) * 1e-3
    return np.concatenate([grid, jitter, rng.uniform(-8, 8, size=(400, 3)), [[0.0, 0.0, 0.0], [-0.0, -0.0, -0.0]]])


@pytest.mark.parametrize("precision", ["f32", "f64"])
@pytest.mark.parametrize("layout,width", [("scalar", 1), ("object", 8), ("ray", 8), ("ray", 16)])
@pytest.mark.parametrize("name", sorted(REPEATS))
def test_repeat_is_a_bound_with_the_right_sign(name, layout, width, precision):
    scene = _scene(name).with_settings(precision=precision)
    pts = _boundary_points(np.random.default_rng(1))
    got = eval_kernel(scene, layout, width)(pts).astype(np.float64)
    node = scene.objects[0].node
    true = reference_sdf.repeat_true_distance(node, pts)
    tol = 2e-5 * (1.0 + np.abs(pts).max(axis=1))
    assert np.all(np.isfinite(got))
    assert np.all(np.abs(got) <= np.abs(true) + tol), float((np.abs(got) - np.abs(true)).max())
    far = np.abs(true) > 1e-3
    assert np.array_equal(np.sign(got[far]), np.sign(true[far]))
    # and it is not uselessly small: the face term only binds near the faces
    assert np.median(np.abs(got[far]) / np.abs(true[far])) > 0.6


def test_finite_repeat_ball_holds_every_copy_and_culling_is_exact():
    scene = _scene("finite")
    node = scene.objects[0].node
    (c, r) = node_ball(node)
    pts = np.random.default_rng(2).uniform(-15, 15, size=(2000, 3))
    true = reference_sdf.repeat_true_distance(node, pts, reach=7)
    assert np.all(true >= np.linalg.norm(pts - np.array(c), axis=1) - r - 1e-9)
    assert node_ball(_scene("infinite").objects[0].node) is None
    # a crowd of finite repeats and spheres: culling by the repeats' balls changes nothing
    text = HEAD + "".join(
        f"repeat {{ cell (1.5, 0, 1.5) limit (1, 0, 1) translate ({x}, 0, {z}) material m  "
        f"cylinder {{ radius 0.3 height 0.5 }} }}\nsphere {{ radius 0.4 position ({x + 0.7}, 1, {z}) material m }}\n"
        for x in (-6, -2, 2, 6) for z in (-4, 0))
    crowd = parse_string(text, "crowd.sdf")
    pts = pts / 2.0
    for layout, width in [("ray", 8), ("object", 8), ("scalar", 1)]:
        a = eval_kernel(crowd, layout, width, cull=True)(pts)
        b = eval_kernel(crowd, layout, width, cull=False)(pts)
        assert np.array_equal(a, b), layout
        want = reference_sdf.scene_distance(crowd, pts)
        assert np.abs(a - want).max() < 2e-5 * (1 + np.abs(pts).max())


@pytest.mark.parametrize("body,message", [
    ("repeat { cell (1, 0, 0) material m  sphere { radius 0.6 } }",
     "the shapes of this repeat reach 0.6 from the centre of their cell along x, which needs a cell larger than 1.2, got 1"),
    ("repeat { cell (0, 0, 0) material m  sphere { radius 0.6 } }",
     "repeat cell sizes must be >= 0 and not all 0, got (0, 0, 0)"),
    ("repeat { cell (2, 0, 0) limit (1.5, 0, 0) material m  sphere { radius 0.6 } }",
     "repeat limit must be whole numbers from 0 to 1000000, got (1.5, 0, 0)"),
    ("repeat { cell (2, 0, 0) material m  plane { normal (0, 1, 0) } }",
     "a repeat cannot hold a plane or another unbounded shape; its copies would overlap"),
])
def test_bad_repeats_are_errors_at_their_place(body, message):
    with pytest.raises(SdfcError) as info:
        parse_string(HEAD + body + "\n", "bad.sdf")
    assert info.value.message == message
    assert info.value.span.line == 3


def test_a_repeat_is_described_and_refused_by_the_writer():
    from sdfc.language import to_sdf
    from sdfc.language.describe import describe_scene
    scene = _scene("finite")
    assert "repeat  cell (2, 2, 0)  limit (3, 1, 0)" in describe_scene(scene)
    with pytest.raises(SdfcError) as info:
        to_sdf(scene)
    assert "repeat block cannot be written back" in info.value.message and info.value.span.line == 3
