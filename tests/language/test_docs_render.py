"""Every complete example of docs/language.md and docs/shapes.md renders a picture worth showing: it has a
camera and a light, and at low resolution it is neither mostly background nor mostly
black nor mostly clipped (in the display transform it asks for). And the light-units
rule the reference teaches (emission 2.26 d^2 for a mid-grey) holds."""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from sdfc import api, image_io
from sdfc.language import parse_string

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "language.md"
BLOCKS = [block for doc in (DOC, ROOT / "docs" / "shapes.md")
          for block in re.findall(r"```sdf\n(.*?)```", doc.read_text(encoding="utf-8"), re.S)]


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_doc_example_renders_a_picture(index):
    text = BLOCKS[index]
    scene = parse_string(text, str(DOC))
    assert re.search(r"^\s*camera\s*\{", text, re.M), "no camera"
    assert scene.lights, "no light"
    assert not any("camera" in w for w in scene.warnings), scene.warnings
    small = scene.with_settings(width=64, height=48, samples=1)
    res = api.render_scene(small, threads=1, aov=("object",))
    s = small.settings
    px = image_io.to_8bit(res.rgb, s.display, s.exposure)
    background = float((res.aov["object"] < 0).mean())
    black = float((px.max(axis=2) <= 3).mean())
    clipped = float((px.max(axis=2) == 255).mean())
    assert background < 0.5, f"{background:.0%} background"
    assert black < 0.5, f"{black:.0%} black"
    assert clipped < 0.25, f"{clipped:.0%} clipped"
    assert 40 < px.mean() < 230


@pytest.mark.parametrize("emission,value", [(226.0, 0.18), (1260.0, 1.0)])
def test_light_units_worked_example(emission, value):
    """A light 10 units above a white floor, seen straight down its shadowless beam."""
    scene = parse_string(
        "camera { position (0, 5, 0)  rotation (-90, 0, 0)  fov 10 }\n"
        "render { width 9  height 9  samples 1  display linear }\n"
        f"light {{ position (0, 10, 0)  emission ({emission}, {emission}, {emission})  shadows false }}\n"
        "plane { normal (0, 1, 0)  material { color (1, 1, 1) } }\n")
    rgb = api.render(scene, threads=1)
    assert abs(float(rgb[4, 4, 0]) - value) / value < 0.01
    assert abs(emission - value * 4 * math.pi * 100) / emission < 0.01
