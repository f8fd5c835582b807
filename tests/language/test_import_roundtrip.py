"""The paper's JSON scenes: json -> sdf -> model equals json -> model, exactly; and the
hand-tidied examples/ (loops for the grids) still evaluate to the same model."""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from sdfc.language import load, parse_string, scene_difference, strip_spans, to_sdf
from sdfc.language.paper_json import load_paper_json

ROOT = Path(__file__).resolve().parents[2]
SCENES = ROOT / ".." / "shared" / "seed-scenes" / "scenes"
EXAMPLES = ROOT / "examples"
NAMES = sorted(p.stem for p in SCENES.glob("*.json")) if SCENES.is_dir() else []

needs_scenes = pytest.mark.skipif(not NAMES, reason=f"paper scenes not found at {SCENES}")


def json_scene(name):
    return load_paper_json(str(SCENES / f"{name}.json"))


@needs_scenes
@pytest.mark.parametrize("name", NAMES)
def test_json_to_sdf_round_trip_is_exact(name):
    scene = json_scene(name)
    back = parse_string(to_sdf(scene), f"{name}.sdf")
    assert strip_spans(back) == strip_spans(scene)
    assert scene_difference(scene, back) is None


@needs_scenes
@pytest.mark.parametrize("name", NAMES)
def test_tidied_example_evaluates_to_the_json_model(name):
    tidied = load(EXAMPLES / f"{name}.sdf")
    assert scene_difference(json_scene(name), tidied, tol=1e-12, ignore_names=True) is None


@needs_scenes
@pytest.mark.parametrize("name", ["massive_scene", "vec_box_scene", "vec_spheres_scene"])
def test_grid_examples_use_loops(name):
    text = (EXAMPLES / f"{name}.sdf").read_text()
    assert "for " in text
    assert text.count("\n") < 60


@needs_scenes
def test_imported_script_is_readable():
    text = to_sdf(json_scene("room_scene"))
    lines = text.splitlines()
    # Each shared material is declared once and then used by name.
    assert sum(line.startswith("material m0 ") for line in lines) == 1
    assert text.count("material m0") == 3
    assert "{" not in text.split("material m0 {", 1)[1].split("}", 1)[1].split("\n", 1)[0]
    assert all(len(line) <= 120 for line in lines)
    assert "plane { normal (-0.8479, 0, 0.5299)  position (10, 0, -40)  material m0 }" in lines


def test_floats_round_trip_exactly():
    awkward = [0.1, 1 / 3, -2.5e-7, 123456789.123, 1e12, -987654321098.5, 5e-324, math.pi, -0.0]  # |x| <= MAX_MAGNITUDE
    for x in awkward:
        text = f"sphere {{ radius 1  position ({x!r}, 0, 0)  material {{ color (1, 1, 1) }} }}"
        written = to_sdf(parse_string(text))
        assert parse_string(written).objects[0].node.transform.offset[0] == x


NEW_SHAPES = """material m { color (1, 0.5, 0.25) }
capsule { a (-1, 0.5, 0) b (1, -0.5, 0.3) radius 0.4 position (0.5, 0, 1) rotation (20, 0, 40) material m }
cylinder { radius 0.7 height 1.2 position (0, 0.5, 1) material m }
cone { height 1 bottom 1.2 top 0 position (0.5, 0, 0) rotation (0, 0, 25) material m }
roundbox { extents (1, 0.6, 1.4) radius 0.25 material m }
ellipsoid { radii (1.5, 0.5, 1) position (0, 0, 1) rotation (0, 20, 0) material m }
octahedron { size 1.3 position (1, 0, 0) rotation (0, 45, 10) material m }
hexprism { radius 0.8 height 1.1 position (-0.5, 0, 0.5) rotation (15, 0, 0) material m }
group { translate (1, 2, 3) rotate (0, 30, 0) scale 2
    link { length 0.6 major 0.7 minor 0.2 rotation (0, 30, 0) material m }
}
subtract { material m
    cylinder { radius 1 height 0.2 }
    capsule { a (0, -1, 0) b (0, 1, 0) radius 0.3 }
}
"""


def test_new_shapes_export_and_read_back_exactly():
    """sdfc import's writer (to_sdf) spells every kind of language/shapes.py: each one,
    rotated, scaled in a group and inside CSG, reads back as the same model."""
    scene = parse_string(NEW_SHAPES, "new.sdf")
    text = to_sdf(scene)
    for kind in ("capsule", "cylinder", "cone", "roundbox", "ellipsoid", "octahedron", "hexprism", "link"):
        assert kind + " {" in text, kind
    back = parse_string(text, "back.sdf")
    assert strip_spans(back) == strip_spans(scene)
    assert scene_difference(scene, back) is None


def test_new_operators_export_and_read_back_exactly():
    text = """material m { color (1, 1, 1) }
smooth_subtract { radius 0.2  material m  box { extents (1, 1, 1) }  sphere { radius 1.2 } }
group { scale 2  smooth_intersect { radius 0.1  material m  box { extents (1, 1, 1) }  sphere { radius 1.3 } } }
round { radius 0.1  material m  cylinder { radius 1  height 1 } }
onion { thickness 0.05  material m  onion { thickness 0.1  sphere { radius 1 } } }
"""
    scene = parse_string(text, "ops.sdf")
    out = to_sdf(scene)
    for op in ("smooth_subtract", "smooth_intersect", "round", "onion", "thickness 0.05"):
        assert op in out, op
    assert strip_spans(parse_string(out, "back.sdf")) == strip_spans(scene)
