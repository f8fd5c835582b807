"""Normals at box faces, edges and corners, of a box thinner than the tap step, at the
centre of a box (zero gradient) and far from the camera: always finite and of unit
length, pointing the way the faces around the point do (docs/numerics.md, "Normals").

Called on the normal kernel directly (kernel_calls.Kernels.normals), for every
difference scheme and both precisions: the layouts share this one kernel.
"""
import itertools

import numpy as np
import pytest

from kernel_calls import Kernels
from sdfc.compiler.pipeline import plan_for
from sdfc.language import parse_string

E = 0.8  # half size of the test box

BOX = """
render { width 8  height 8  samples 1 }
camera { position (0, 0, 5)  fov 40 }
light { position (4, 6, 5)  emission (3000, 3000, 3000) }
box { extents (0.8, 0.8, 0.8)  rotation (0, 0, {angle})  material { color (1, 1, 1) } }
box { extents (1, 0.000001, 1)  position (0, -3, 0)  material { color (1, 1, 1) } }
"""

METHODS = ("central", "tetra", "forward")
PRECISIONS = ("f32", "f64")


def _kernels(method, precision, angle=0):
    scene = parse_string(BOX.replace("{angle}", str(angle))).with_settings(normal_method=method, precision=precision)
    return scene, Kernels(scene, plan_for(scene, mode="ray"))


def _signs(dims):
    """Points of the unrotated box's surface with the given number of coordinates on
    a face (1: face centres, 2: edge midpoints, 3: corners), and the outward signs."""
    out = []
    for axes in itertools.combinations(range(3), dims):
        for signs in itertools.product((-1.0, 1.0), repeat=dims):
            p = np.zeros(3)
            for a, s in zip(axes, signs):
                p[a] = s * E
            out.append(p)
    return np.array(out)


def _unit_and_finite(n):
    assert np.isfinite(n).all()
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-5)


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("method", METHODS)
def test_face_centres(method, precision):
    _, k = _kernels(method, precision)
    p = _signs(1)
    n = k.normals(p, [0] * len(p))
    _unit_and_finite(n)
    assert np.allclose(n, p / E, atol=1e-4)


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("method", METHODS)
def test_edges_and_corners_are_unit_normals(method, precision):
    """Every scheme gives a finite unit vector on an exact edge or corner. Which one is
    the scheme's own: the forward scheme's taps all lie on the +axis side, so on an
    edge or corner facing -x, -y or -z they may all see distance 0 and the normal is the
    +y fallback; a point any distance inside a face is fine."""
    _, k = _kernels(method, precision)
    for dims in (2, 3):
        p = _signs(dims)
        _unit_and_finite(k.normals(p, [0] * len(p)))


@pytest.mark.parametrize("precision", PRECISIONS)
def test_central_edges_and_corners_lean_to_their_faces(precision):
    """Central differences (the default) at an edge give the mean of its two faces'
    normals, at a corner of its three: the faces a point lies on, and only those."""
    _, k = _kernels("central", precision)
    for dims in (2, 3):
        p = _signs(dims)
        n = k.normals(p, [0] * len(p))
        on_face = p != 0
        assert np.allclose(n[on_face], np.sign(p[on_face]) / np.sqrt(dims), atol=0.01)
        assert np.allclose(n[~on_face], 0.0, atol=0.01)


@pytest.mark.parametrize("angle", [45, 90, 1e6])
@pytest.mark.parametrize("method", METHODS)
def test_rotated_box_corners(method, angle):
    scene, k = _kernels(method, "f32", angle)
    m = np.asarray(scene.objects[0].node.transform.matrix).reshape(3, 3)  # world -> box
    p = _signs(3) @ m  # box corners in world space (m is orthonormal)
    _unit_and_finite(k.normals(p, [0] * len(p)))


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("method", METHODS)
def test_box_thinner_than_the_tap_step(method, precision):
    """A 2e-6 thick box, taps 1e-4 apart: on its top the normal is +y."""
    _, k = _kernels(method, precision)
    p = np.array([[0.0, -3.0 + 1e-6, 0.0], [0.5, -3.0 + 1e-6, -0.3]])
    n = k.normals(p, [1, 1])
    _unit_and_finite(n)
    assert np.allclose(n, (0.0, 1.0, 0.0), atol=1e-3)


@pytest.mark.parametrize("method", ["central", "tetra"])
def test_zero_gradient_falls_back_to_up(method):
    """At the centre of a box every symmetric tap sees the same distance."""
    _, k = _kernels(method, "f32")
    n = k.normals([[0.0, 0.0, 0.0]], [0])
    assert np.array_equal(n, [[0.0, 1.0, 0.0]])


def test_taps_stay_apart_far_from_the_camera():
    """A sphere 1e5 away with the default normal_epsilon 1e-4: f32 spaces floats 0.008
    apart there, so 1e-4 taps would all round to one point and give the +y fallback;
    the tap floor (2^-20 |p|) keeps the normal right."""
    scene = parse_string("""
camera { position (0, 0, 0)  fov 40 }
light { position (0, 0, 0)  emission (1, 1, 1) }
sphere { radius 1000  position (0, 0, -100000)  material { color (1, 1, 1) } }
""")
    k = Kernels(scene, plan_for(scene, mode="ray"))
    c = np.array([0.0, 0.0, -1e5])
    dirs = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [0.0, -0.6, 0.8], [0.48, 0.6, 0.64]])
    n = k.normals(c + 1000.0 * dirs, [0] * len(dirs))
    _unit_and_finite(n)
    assert np.allclose(n, dirs, atol=0.05)
