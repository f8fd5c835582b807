"""Issue 14: the Python API gets the CLI's checks: one validation path for CLI, API and
model (settings by name with "did you mean", options, and scenes built by hand)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import sdfc
from sdfc import api
from sdfc.language import SdfcError, checks, parse_string
from sdfc.language.model import Csg, Light, Material, Primitive, Scene, SceneObject, Transform

SCRIPT = ("camera { position (0, 0, 4) }\nlight { position (0, 5, 5) emission (100, 100, 100) }\n"
          "sphere { radius 1 material { color (1, 0.5, 0.2) } }\n")


@pytest.fixture(scope="module")
def scene():
    return parse_string(SCRIPT)


def message(fn, *args, **kw) -> str:
    with pytest.raises(SdfcError) as info:
        fn(*args, **kw)
    return info.value.message


@pytest.mark.parametrize("kw, expected", [
    ({"width": 100000}, "width must be at most 16384, got 100000"),
    ({"width": 0}, "width must be at least 1, got 0"),
    ({"hit_epsilon": -1}, "hit_epsilon must be > 0, got -1"),
    ({"hit_epsilon": float("nan")}, "hit_epsilon must be a finite number, got nan"),
    ({"samples": "4"}, "samples must be a whole number, got '4'"),
    ({"threads": -3}, "threads must be between 0 and 1024, got -3"),
    ({"threads": 2.5}, "threads must be a whole number, got 2.5"),
    ({"widht": 10}, "unknown option 'widht'; did you mean 'width'?"),
    ({"mode": "rays"}, "mode must be one of scalar, object, ray, mixed, auto, got 'rays'; did you mean 'ray'?"),
    ({"stats": "yes"}, "stats must be True or False, got 'yes'"),
    ({"tile": 0}, "tile must be between 1 and 256, got 0"),
    ({"max_steps": 10 ** 8, "samples": 64, "width": 4096, "height": 4096},
     "the worst case of this frame is"),
])
def test_render_rejects_what_the_cli_rejects(scene, kw, expected):
    assert message(sdfc.render, scene, **kw).startswith(expected)


def test_with_settings_is_checked(scene):
    assert message(scene.with_settings, width=0) == "width must be at least 1, got 0"
    assert message(scene.with_settings, widht=3) == "unknown setting 'widht'; did you mean 'width'?"
    assert message(scene.with_settings, precision="f16") == "unknown precision 'f16'; expected f32 or f64"
    assert scene.with_settings(width=9).settings.width == 9


def _with_objects(scene, *objects):
    return dataclasses.replace(scene, objects=tuple(objects))


@pytest.mark.parametrize("node, expected", [
    (Primitive("sphere", (-1.0,)), "sphere radius must be > 0, got -1"),
    (Primitive("sphere", (float("inf"),)), "sphere parameter must be a finite number, got inf"),
    (Primitive("sphere", (1.0, 2.0)), "a sphere has 1 number (radius), got (1.0, 2.0)"),
    (Primitive("blob", (1.0,)), "unknown shape kind 'blob'"),
    (Primitive("box", (1e200, 1.0, 1.0)), "box parameter 1e+200 is too large"),
    (Primitive("sphere", (1.0,), Transform(offset=(float("nan"), 0.0, 0.0))), "position must be a finite number"),
    (Primitive("sphere", (1.0,), Transform(scale=0.0)), "scale must be > 0, got 0"),
    (Csg("smooth_union", (Primitive("sphere", (1.0,)),), radius=-1.0), "smooth_union radius must be > 0"),
    (Csg("union", ()), "a union needs a tuple of at least one shape"),
    ("sphere", "expected a Primitive or a Csg, got str"),
])
def test_hand_built_models_are_validated(scene, node, expected):
    mat = scene.materials[0]
    bad = _with_objects(scene, SceneObject(node, mat))
    assert message(sdfc.render, bad, width=8, height=6).startswith(expected)


def test_hand_built_lights_materials_and_camera_are_validated(scene):
    bad = dataclasses.replace(scene, lights=(Light((0.0, 0.0, 0.0), (-1.0, 1.0, 1.0)),))
    assert message(sdfc.render, bad, width=8, height=6).startswith("emission components must be >= 0")
    obj = scene.objects[0]
    bad = _with_objects(scene, dataclasses.replace(obj, material=Material("m", (1.0, 1.0, 1.0), reflection=2.0)))
    assert message(sdfc.render, bad, width=8, height=6) == "reflection must be between 0 and 1, got 2"
    bad = dataclasses.replace(scene, camera=dataclasses.replace(scene.camera, fov=0.0))
    assert "fov must be between 0 and 180" in message(sdfc.render, bad, width=8, height=6)
    assert message(sdfc.render, "scene.sdf") == "expected a Scene (from sdfc.load), got str"


def test_a_deep_hand_built_csg_tree_is_checked_without_recursion(scene):
    node = Primitive("sphere", (1.0,))
    for _ in range(5000):
        node = Csg("union", (node,))
    checks.scene_problems(_with_objects(scene, SceneObject(node, scene.materials[0])))  # no RecursionError


def test_a_valid_scene_renders_through_the_checks(scene):
    rgb = sdfc.render(scene, width=8, height=6, threads=1)
    assert rgb.shape == (6, 8, 3) and np.isfinite(rgb).all() and rgb.max() > 0
    assert api.check_scene_model(scene) is None
