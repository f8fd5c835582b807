"""f32 renders of the paper scenes are the images of the tree before f64 got its own rays
(issue 13, class 4): bench/results/identity_f32.txt holds bench/identity.py's f32 lines
of that tree (main at 2291c27; 80x60, every layout, tables on and off, stats builds), and
some of those builds are rendered here again through the same code
(identity.build_line) and must give the same image and counter digests. The IR text is
left to `bench/identity.py --compare` (a restructuring may rename values; the images and
counters are what must not move); a change that means to move f32 images writes the file
again from its own tree and says why. The full comparison is `python bench/identity.py
--precision f32 -o after.txt` and `--compare bench/results/identity_f32.txt after.txt`."""
from __future__ import annotations

import importlib.util

import pytest

from paths import ROOT, seed_scene

_spec = importlib.util.spec_from_file_location("identity", ROOT / "bench" / "identity.py")
identity = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(identity)

BEFORE = identity.read_lines(ROOT / "bench" / "results" / "identity_f32.txt")

BUILDS = [
    ("easy_scene", "ray", False, True),
    ("example_scene0", "object", False, False),
    ("room_scene_no_reflections", "mixed", False, True),
    ("vec_box_scene", "scalar", True, False),
    ("vec_spheres_scene", "ray", True, False),
]


@pytest.mark.parametrize("scene, layout, tables, stats", BUILDS)
def test_f32_paper_scene_digests_are_unchanged(scene, layout, tables, stats):
    line = identity.build_line(seed_scene(scene), 80, 60, "f32", layout, tables, stats, ir=False)
    parts = line.split()
    now = dict(p.split("=", 1) for p in parts[5:])
    old = {k: v for k, v in BEFORE[tuple(parts[:5])].items() if k != "ir"}
    assert "error" not in now and now == old, (line, old)
