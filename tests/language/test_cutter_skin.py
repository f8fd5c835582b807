"""A box cutter whose face lies on the face of the box it cuts leaves a zero-thickness
skin (the through-hole renders closed): the checker warns, at the subtract, naming the
cutter's line and the face; a longer cutter, a rotated one or a blind hole is quiet."""
import pytest

from sdfc.language import parse_string

HEAD = "camera { position (0, 2, 5)  look_at (0, 0, 0)  fov 50 }\nmaterial m { color (1, 1, 1) }\n"


def warnings(body: str):
    return [w for w in parse_string(HEAD + body, "cut.sdf").warnings if "skin" in w]


@pytest.mark.parametrize("op", ["subtract", "smooth_subtract  radius 0.05"])
def test_a_flush_through_hole_is_warned(op):
    found = warnings(f"""{op.split()[0]} {{ {' '.join(op.split()[1:])}  material m
    box {{ extents (1, 0.5, 1) }}
    box {{ extents (0.3, 0.5, 0.3) }}
}}
""")
    assert len(found) == 1
    assert found[0].startswith("cut.sdf:3:1: warning: a cutter (the box at line 5) has its face at y = 0.5")


@pytest.mark.parametrize("cutter", [
    "box { extents (0.3, 0.6, 0.3) }",                       # longer: a real through-hole
    "box { extents (0.3, 0.3, 0.3)  position (0, 0.1, 0) }",  # a blind pocket, no shared face
    "box { extents (0.3, 0.5, 0.3)  rotation (0, 0, 20) }",   # rotated: not checked
    "box { extents (0.3, 0.5, 0.3)  position (3, 0, 0) }",    # beside the box, not in it
])
def test_other_cutters_are_quiet(cutter):
    assert warnings(f"subtract {{ material m\n    box {{ extents (1, 0.5, 1) }}\n    {cutter}\n}}\n") == []
