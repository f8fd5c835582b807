"""Property test: any mutation of a valid script (tokens and characters deleted,
duplicated, swapped, replaced; the text truncated) evaluates to a scene or fails with a
positioned SdfcError, quickly. Never another exception, never a hang."""
from __future__ import annotations

import re
from datetime import timedelta

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sdfc.language import SdfcError, parse_string
from sdfc.language.model import SceneObject

SEEDS = [
    """# seed 1
camera { position (0, 2, 8)  look_at (0, 1, 0)  fov 50 }
render { width 64  height 48  samples 1  precision f64  pattern rotated }
light { position (5, 10, 5)  emission (4000, 4000, 4000)  shadows false }
material red { color (0.8, 0.1, 0.1)  reflection 0.3  shininess 40 }
plane { normal (0, 1, 0)  position (0, -1, 0)  material { color (1, 1, 1) } }
sphere ball { radius 1  position (0, 1, 0)  material red }
""",
    """let n = 3
let s = 2.5
material m { color (0.7, 0, 0) }
for i in 0..n {
    for j in 0..2 {
        box { extents (0.5, 0.5, 0.5)  position (-5 + i * s, 1, j * s)  rotation (0, i * 40, 0)  material m }
    }
}
torus { major 1  minor 0.25  position (0, 3, 0)  rotation (90, 0, 0)  material m }
""",
    """material a { color (1, 0.5, 0) }
group g { translate (1, 0, 0)  rotate (0, 30, 0)  scale 2  material a
    smooth_union { radius 0.2
        sphere { radius 0.5 }
        subtract { box { extents (1, 1, 1) }  sphere { radius sqrt(2) * 0.7 } }
        for k in 0..3 { sphere { radius 0.3  position (cos(k * pi / 2), sin(k), 0) } }
    }
    intersect { boxframe { extents (1, 1, 1)  thickness 0.1 }  sphere { radius 1.2 } }
    union { torus { major 2  minor min(0.1, 0.2) } }
    light { position (0, 4, 0)  emission (100, 100, 100) }
}
let v = (1, 2, 3) * 2 - abs((-1, 0, 1))
box { extents v / 4  position (v.x, max(v.y, 0), -v.z)  material a }
""",
]

TOKEN = re.compile(r"\s+|[A-Za-z_]\w*|\d+(?:\.\d+)?(?:e-?\d+)?|\.\.|\S")
VOCAB = ["{", "}", "(", ")", ",", "..", "-", "*", "/", "0", "1e400", "-1", "for", "let", "in", "x", "i",
         "sphere", "group", "union", "material", "radius", "position", "camera", "render", "include",
         '"', '"x.sdf"', "#", "\n", "true", "(1, 2)", "1 / 0", "sqrt(-1)"]


@st.composite
def mutated(draw):
    text = draw(st.sampled_from(SEEDS))
    for _ in range(draw(st.integers(1, 3))):
        pieces = TOKEN.findall(text)
        if not pieces:
            break
        action = draw(st.sampled_from(["del_tok", "dup_tok", "swap_tok", "ins_tok",
                                       "del_chr", "dup_chr", "swap_chr", "set_chr", "truncate"]))
        if action.endswith("_tok"):
            i = draw(st.integers(0, len(pieces) - 1))
            if action == "del_tok":
                del pieces[i]
            elif action == "dup_tok":
                pieces.insert(i, pieces[i])
            elif action == "swap_tok" and i + 2 < len(pieces):
                pieces[i], pieces[i + 2] = pieces[i + 2], pieces[i]
            elif action == "ins_tok":
                pieces.insert(i, " " + draw(st.sampled_from(VOCAB)) + " ")
            text = "".join(pieces)
        else:
            if not text:
                break
            i = draw(st.integers(0, len(text) - 1))
            if action == "del_chr":
                text = text[:i] + text[i + 1:]
            elif action == "dup_chr":
                text = text[:i] + text[i] + text[i:]
            elif action == "swap_chr" and i + 1 < len(text):
                text = text[:i] + text[i + 1] + text[i] + text[i + 2:]
            elif action == "set_chr":
                text = text[:i] + draw(st.characters(min_codepoint=1, max_codepoint=0x2FF)) + text[i + 1:]
            elif action == "truncate":
                text = text[:i]
    return text


def test_seeds_are_valid():
    for seed in SEEDS:
        assert parse_string(seed).objects


@settings(max_examples=300, deadline=timedelta(milliseconds=1500),
          suppress_health_check=[HealthCheck.too_slow])
@given(mutated())
def test_mutated_scripts_fail_cleanly(text):
    try:
        scene = parse_string(text, "fuzz.sdf")
    except SdfcError as err:
        assert err.span is not None, f"error without a span: {err.message}"
        assert err.span.file == "fuzz.sdf" and err.span.line >= 1 and err.span.col >= 1
        assert str(err).startswith(f"fuzz.sdf:{err.span.line}:{err.span.col}: error: ")
    else:
        assert all(isinstance(o, SceneObject) for o in scene.objects) and len(tuple(scene.objects)) == len(scene.objects)
