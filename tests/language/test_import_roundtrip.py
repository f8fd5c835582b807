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
