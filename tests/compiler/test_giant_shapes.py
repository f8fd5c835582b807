"""Shapes far larger than their distance from the camera (issue 13, class 1) are
evaluated in forms that do not cancel in f32, chosen by the compiler: only for such
shapes (an ordinary scene's code is unchanged), in every layout, and equal in value to
the plain forms (checked against the f64 oracle at points near the camera)."""
import numpy as np
import pytest

import reference_sdf
from kernels import eval_kernel
from sdfc.compiler import decider, pipeline
from sdfc.language import parse_string

HEAD = "material m { color (1, 1, 1) }\ncamera { position (0, 1.5, 4)  look_at (0, 0.5, 0)  fov 50 }\n"
GIANT = HEAD + """sphere { radius 10000  position (0, -10000, 0)  material m }
box { extents (5000, 5000, 5000)  position (-5003, 5000, 0)  rotation (0, 0.01, 0)  material m }
boxframe { extents (4000, 4000, 4000)  thickness 1  position (0, 4002, -4010)  material m }
torus { major 8000  minor 0.5  position (8003, 0.4, 0)  rotation (0, 0, 0.001)  material m }
"""
ORDINARY = HEAD + """sphere { radius 1  position (0, 1, 0)  material m }
box { extents (0.5, 0.5, 0.5)  position (2, 0.5, 0)  material m }
"""


def ir(text):
    sc = parse_string(text, "g.sdf")
    return pipeline.build_ir(sc, decider.plan_layout(sc)).text


def test_the_far_forms_are_chosen_only_for_giant_shapes():
    assert "far.sphere" in ir(GIANT) and "far.num" in ir(GIANT) and "far.ring" in ir(GIANT)
    assert "far." not in ir(ORDINARY)


@pytest.mark.parametrize("layout,width", [("scalar", 1), ("object", 8), ("ray", 8)])
def test_the_far_forms_match_the_f64_oracle_near_the_camera(layout, width):
    sc = parse_string(GIANT, "g.sdf")
    rng = np.random.default_rng(11)
    pts = np.array(sc.camera.position) + rng.uniform(-3, 3, size=(500, 3))
    got = eval_kernel(sc, layout, width)(pts).astype(np.float64)
    want = reference_sdf.scene_distance(sc, pts)
    # the plain f32 forms are off by ~6e-4 here (2^-24 of 1e4); these by ~|p| 2^-24
    assert np.abs(got - want).max() < 2e-6


def test_a_giant_ring_alone_matches_the_oracle():
    """The torus alone (its ring 8000 in radius, its tube 0.5, passing 3 m from the
    camera): the far ring form holds its distance to ~1e-6 where the plain one is ~1e-3
    off."""
    sc = parse_string(HEAD + "torus { major 8000  minor 0.5  position (8003, 0.4, 0)  rotation (0, 0, 0.001)  "
                             "material m }\n", "ring.sdf")
    rng = np.random.default_rng(12)
    pts = np.array([3.0, 0.4, 0.0]) + rng.uniform(-1.5, 1.5, size=(400, 3))
    got = eval_kernel(sc, "ray", 8)(pts).astype(np.float64)
    want = reference_sdf.scene_distance(sc, pts)
    assert np.abs(got - want).max() < 2e-6
