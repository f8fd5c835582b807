"""Rows (language/batch.py, language/objects.py): runs of top-level shape lines read as
columns must give the scene the ordinary path gives, spans and warnings included, and
every diagnostic must be the ordinary one."""
from __future__ import annotations

import math
import pickle
from collections import Counter

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sdfc.language import SdfcError, batch, load, parse_string
from sdfc.language.model import object_matrix
from sdfc.language.model import KINDS
from sdfc.language.objects import Objects, distinct_rows
from sdfc.language.transforms import object_matrices

HEAD = ["camera { position (0, 2, 30) }", "light { position (5, 9, 5) emission (900, 900, 900) }",
        "material m { color (0.8, 0.2, 0.2) }", "material m2 { color (0.1, 0.9, 0.2) reflection 0.3 }"]


def read(text: str, rows: bool, monkeypatch, path="s.sdf", **kw):
    """The scene, or the error's text, with rows from the first line on (or never)."""
    monkeypatch.setattr(batch, "MIN_LINES", 1 if rows else 10 ** 9)
    try:
        return parse_string(text, path, **kw)
    except SdfcError as err:
        return f"error: {err}"


def same(text: str, monkeypatch, **kw):
    a, b = read(text, True, monkeypatch, **kw), read(text, False, monkeypatch, **kw)
    if isinstance(b, str):
        assert a == b
    else:
        assert not isinstance(a, str), a
        assert a == b  # spans, materials, names: the whole model
        assert a.warnings == b.warnings and a.materials == b.materials
        assert [o.name for o in a.objects] == [o.name for o in b.objects]
    return a


def test_object_matrices_are_object_matrix_to_the_bit():
    rng = np.random.default_rng(5)
    r = np.round(rng.uniform(-720, 720, (4000, 3)), 2)
    r[::7] = 0.0
    r[::5, 1] = -0.0
    r[::11] = rng.uniform(-1e9, 1e9, (len(r[::11]), 3))
    got = object_matrices(r)
    for row, m in zip(r.tolist(), got.tolist()):
        want = object_matrix(tuple(row))
        assert tuple(m) == want and [math.copysign(1, x) for x in m] == [math.copysign(1, x) for x in want]


def test_a_generated_scene_is_read_as_rows_and_equals_the_ordinary_read(monkeypatch):
    lines = list(HEAD)
    rng = np.random.default_rng(1)
    for i in range(400):
        x, y, z = rng.uniform(-9, 9, 3)
        a, b, c = rng.uniform(-180, 180, 3)
        lines.append([
            f"sphere {{ radius {rng.uniform(0.1, 1):.3f} position ({x:.3f}, {y:.3f}, {z:.3f}) material m }}",
            f"  box b{i} {{ extents (0.2, .3, 4e-1) position ({x:.2f}, {y:.2f}, {z:.2f}) rotation ({a:.1f}, {b:.1f}, {c:.1f}) material m2 }}",
            f"\ttorus {{ major 0.5 minor 0.1 rotation ({a:.1f}, 0, -0) position (-{abs(x):.1f}, 1, 2) material m }}  ",
            f"boxframe {{ extents (0.4, 0.3, 0.35) thickness 0.05 material m position ({x:.3f}, {y:.3f}, {z:.3f}) }}",
            f"capsule {{ a (0, 0, 0) b (0, 1, 0) radius 0.2 position ({x:.3f}, 0, 0) material m }}",
        ][i % 5])
    scene = same("\n".join(lines) + "\n", monkeypatch)
    assert scene.objects.n_written == 400
    assert scene.objects.kind_counts() == Counter(o.kind for o in scene.objects)
    back = pickle.loads(pickle.dumps(scene))
    assert back == scene and back.objects.n_written == 400


def test_lines_rows_cannot_take_are_read_the_ordinary_way(monkeypatch):
    """Not top level, an operator continuing onto the line, a warning or an error of its
    own, a plane, no material: the ordinary path, with its messages."""
    body = HEAD + [
        "sphere { radius 1 position (0, 0, 0) material m }",
        "group { material m",
        "sphere { radius 1 position (1, 0, 0) material m }",
        "}",
        "let k = 2 *",
        "3",
        "sphere { radius 0.5 rotation (10, 0, 0) material m }",  # the warning: rotation on a sphere
        "torus { major 0.1 minor 0.5 material m }",  # minor above major: the kind's warning
        "plane { normal (0, 1, 0) material m }",
        "group { material m2",
        "  sphere { radius 2 }",
        "}",
        "box { extents (1, 1, 1) position (2, 0, 0) material m }  # a comment",
        "sphere { radius 1 position (3, 0, 0) material m }",
    ]
    scene = same("\n".join(body) + "\n", monkeypatch)
    assert 0 < scene.objects.n_written < len(scene.objects)
    assert any("rotation has no effect on a sphere" in w for w in scene.warnings)


@pytest.mark.parametrize("bad, needle", [
    ("sphere { radius 1 material nope }", "unknown material 'nope'"),
    ("sphere { radius 1 material late }\nmaterial late { color (1, 1, 1) }", "declared later"),
    ("sphere { radius -1 material m }", "radius"),
    ("sphere { radius 1e400 material m }", "too large"),
    ("sphere { radius 1 material m", "cannot go inside a sphere"),
    ("sphere { radius 1 material m }\n}", "no open block"),
    ("group {\nsphere { radius 1 material m }", "expected"),
    ("sphere { radius \u0661 material m }", "unexpected character"),  # an Arabic-Indic one: float() takes it
    ("sphere { radius 1 material m }\x00", "unexpected character"),
    ("sphere { radius 1_0 material m }", "error"), ("sphere { radius inf material m }", "error"),
    ("sphere { radius nan material m }", "error"), ("sphere { radius +1 material m }", "error"),
])
def test_errors_near_rows_are_the_ordinary_ones(bad, needle, monkeypatch):
    rows = [f"sphere {{ radius 0.5 position ({i}, 0, 0) material m }}" for i in range(5)]
    text = "\n".join(HEAD + rows + [bad] + rows) + "\n"
    got = same(text, monkeypatch)
    assert isinstance(got, str) and needle in got, got


def test_crlf_lines_are_rows_too(monkeypatch):
    lines = HEAD + [f"box {{ extents (0.2, 0.3, 0.4) position ({i}, 0, 0) rotation (0, {i}, 0) material m }}"
                    for i in range(300)]
    scene = same("\r\n".join(lines) + "\r\n", monkeypatch)
    assert scene.objects.n_written == 300


def test_the_work_budget_error_is_the_ordinary_one_when_rows_come_first(monkeypatch):
    from sdfc.language import evaluate

    monkeypatch.setattr(evaluate, "MAX_WORK", 100)
    rows = [f"box {{ extents (1, 1, 1) position ({i}, 0, 0) material m }}" for i in range(30)]
    got = same("\n".join(rows + HEAD) + "\n", monkeypatch)  # the error is placed at the first statement
    assert "too much work" in got and "| ^^^\n" in got + "\n"


def test_a_name_is_never_cut_short_to_fit_a_template(monkeypatch):
    """``material mposition (..)`` is one word to the lexer: after lines of the structure
    (radius, material, position), it must not be read as material m at that position."""
    rows = [f"sphere {{ radius 0.5 material m position ({i}, 0, 0) }}" for i in range(20)]
    bad = "sphere { radius 0.5 material mposition (150, 0, 0) }"
    got = same("\n".join(HEAD + rows + [bad] + rows) + "\n", monkeypatch)
    assert isinstance(got, str) and "expected a property" in got


def test_kernel_objects_refuse_an_index_out_of_range(monkeypatch):
    from sdfc.compiler.kernel_objects import prepare_objects

    scene = read("\n".join(HEAD + ["sphere { radius 1 material m }"] * 3) + "\n", True, monkeypatch)
    objs = prepare_objects(scene)
    assert objs[-3].index == 0 and objs[2].index == 2
    for k in (3, -4):
        with pytest.raises(IndexError):
            objs[k]


def test_included_rows_and_an_include_inside_a_group(monkeypatch, tmp_path):
    """An included file's rows are rows too; included inside a group (whose transform
    they would need), the whole script is read the ordinary way: the same scene."""
    rows = "\n".join(f"sphere {{ radius 0.5 position ({i}, 0, 0) material m }}" for i in range(20)) + "\n"
    (tmp_path / "part.sdf").write_text(rows)
    top = HEAD + ['include "part.sdf"', 'for i in 0..2 { include "part.sdf" }']
    for lines, written in ((top, 60), (top + ['group { translate (0, 5, 0) include "part.sdf" }'], 0)):
        (tmp_path / "main.sdf").write_text("\n".join(lines) + "\n")
        got = {}
        for rows_on in (True, False):
            monkeypatch.setattr(batch, "MIN_LINES", 1 if rows_on else 10 ** 9)
            got[rows_on] = load(str(tmp_path / "main.sdf"))
        assert got[True] == got[False] and got[True].objects.n_written == written
    assert got[True].objects[65].node.transform.offset == (5.0, 5.0, 0.0)


def test_the_object_limit_is_the_ordinary_error_at_its_line(monkeypatch):
    from sdfc.language import checks

    monkeypatch.setattr(checks, "MAX_OBJECTS", 30)
    from sdfc.language import evaluate

    monkeypatch.setattr(evaluate, "MAX_OBJECTS", 30)
    rows = [f"sphere {{ radius 0.5 position ({i}, 0, 0) material m }}" for i in range(40)]
    got = same("\n".join(HEAD + rows) + "\n", monkeypatch)
    assert "more than 30 objects" in got and f"s.sdf:{len(HEAD) + 30}:" in got  # the light is an object too


_NUM = st.one_of(st.integers(-50, 50).map(str), st.floats(-1e3, 1e3, allow_nan=False).map(lambda v: f"{v:.3f}"),
                 st.sampled_from(["0", "-0", ".5", "5.", "1e-3", "2E+1", "-0.0", "1e400", "-3",
                                  # what float() takes and the lexer does not, and worse
                                  "1_0", "inf", "nan", "\u0661", "+1", "1.2.3", "--1", "1e", "0x1", "1 2"]))
_VEC = st.tuples(_NUM, _NUM, _NUM).map(lambda v: "(" + ", ".join(v) + ")")


@st.composite
def _line(draw):
    kind = draw(st.sampled_from(["sphere", "box", "torus", "boxframe", "plane", "octahedron"]))
    own = {"sphere": [("radius", _NUM)], "box": [("extents", _VEC)], "torus": [("major", _NUM), ("minor", _NUM)],
           "boxframe": [("extents", _VEC), ("thickness", _NUM)], "plane": [("normal", _VEC)],
           "octahedron": [("size", _NUM)]}[kind]
    props = [(p, draw(s)) for p, s in own]
    if draw(st.booleans()):
        props.append(("position", draw(_VEC)))
    if draw(st.booleans()):
        props.append(("rotation", draw(_VEC)))
    props.append(("material", draw(st.sampled_from(["m", "m2", "m", "nope"]))))
    props = draw(st.permutations(props))
    name = draw(st.sampled_from(["", " s1", " box_2"]))
    pad = draw(st.sampled_from(["", "  ", "\t"]))
    return f"{pad}{kind}{name} {{ " + " ".join(f"{p} {v}" for p, v in props) + " }"


_OTHER = st.sampled_from(["", "# a comment", "let a = 1", "let b = 2 +", "group { material m", "}",
                          "sphere { radius a material m }", "for i in 0..1 {", "material m3 { color (1, 1, 1) }",
                          "sphere { radius 1 material m }\x0b", "\u00a0sphere { radius 1 material m }",
                          "sphere { radius 1 material m } # }", 'include "nowhere.sdf"'])


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(st.lists(st.one_of(_line(), _line(), _line(), _OTHER), min_size=1, max_size=25))
def test_random_scripts_read_the_same_with_rows_and_without(monkeypatch, lines):
    same("\n".join(HEAD + lines) + "\n", monkeypatch)


def test_objects_as_a_sequence(monkeypatch):
    rows = [f"box {{ extents (1, 1, 1) position ({i}, 0, 0) rotation (0, {i}, 0) material m }}" for i in range(6)]
    text = "\n".join(HEAD + rows[:3] + ["union { material m2 sphere { radius 1 } box { extents (1, 1, 1) } }"]
                     + rows[3:]) + "\n"
    scene = same(text, monkeypatch)
    objs = scene.objects
    assert isinstance(objs, Objects) and objs.n_written == 6 and len(objs) == 7
    assert objs[-1] == objs[6] and objs[1:3] == (objs[1], objs[2]) and objs[3].kind == "csg"
    assert [m.name for m, _ in objs.material_users()] == ["m", "m2"]
    assert [i for _, i in objs.material_users()] == [0, 3]
    assert objs.material_list() == [o.material for o in objs]
    rows_ = objs.rows
    assert rows_.index.tolist() == [0, 1, 2, 4, 5, 6]
    assert rows_.params[:, :3].tolist() == [[1.0, 1.0, 1.0]] * 6
    assert objs.kind_codes.tolist()[3] == len(KINDS)
    back = pickle.loads(pickle.dumps(scene))  # as a scene travels to Dask workers
    assert back == scene and back.objects.n_written == 6 and back.objects[3].kind == "csg"


def test_distinct_rows_keep_signed_zeros_apart():
    a = np.array([[0.0, 1.0], [-0.0, 1.0], [0.0, 1.0], [2.0, 3.0]])
    uniq, inverse = distinct_rows(a)
    assert len(uniq) == 3 and (uniq[inverse] == a).all()
    assert (np.signbit(uniq[inverse]) == np.signbit(a)).all()
    one, inv = distinct_rows(np.ones((5, 2)))
    assert one.tolist() == [[1.0, 1.0]] and inv.tolist() == [0] * 5


def test_the_kernel_key_of_rows_follows_their_numbers(monkeypatch):
    from sdfc.compiler import codegen, pipeline

    def key(text):
        monkeypatch.setattr(batch, "MIN_LINES", 1)
        scene = parse_string(text, "k.sdf")
        assert scene.objects.n_written
        return codegen.kernel_inputs(scene, pipeline.plan_for(scene, target="avx2")).key_text()

    rows = [f"sphere {{ radius 0.5 position ({i}, 0, 0) material m }}" for i in range(12)]
    text = "\n".join(HEAD + rows) + "\n"
    assert key(text) == key("# moved down a line\n" + text)
    assert key(text) != key(text.replace("radius 0.5 position (3,", "radius 0.5 position (3.001,"))


def test_what_an_edit_changed_is_counted_from_the_rows(monkeypatch):
    """``sdfc watch``'s line: the rows' count of changed objects is the object-by-object one."""
    from sdfc.language import scene_changes

    rows = [f"sphere s{i} {{ radius 0.5 position ({i}, 0, 0) material m }}" for i in range(30)]
    edited = list(rows)
    edited[3] = edited[3].replace("radius 0.5", "radius 0.6")
    edited[7] = edited[7].replace("material m", "material m2")
    edited[9] = edited[9].replace("sphere s9", "sphere t9")
    edited[12] = "  " + edited[12]  # moved, not changed
    a_text, b_text = ("\n".join(HEAD + r + ["union { sphere { radius 1 } material m }"]) + "\n" for r in (rows, edited))
    counts = []
    for rows_on in (True, False):
        a, b = read(a_text, rows_on, monkeypatch), read(b_text, rows_on, monkeypatch)
        assert bool(a.objects.n_written) == rows_on
        counts.append(scene_changes(a, b))
    assert counts[0] == counts[1] == ["materials (1 -> 2)", "objects (3 changed)"]


def test_passes_over_every_object_are_the_same_from_columns(monkeypatch):
    """A columnar scene (rows written, or a loop's many objects) and the same scene
    passed over object by object: the same effect report, decider features, kind order,
    materials in order of use, plan and kernel cache key determinism."""
    from sdfc.compiler import codegen, decider, effects, pipeline
    from sdfc.compiler.kernel_objects import prepare_objects
    from sdfc.language import objects as objects_module

    text = "\n".join(HEAD + [
        "for i in 0..30 { for j in 0..4 {",
        "  box { extents (0.3, 0.2, 0.1) position (i, j, 0) rotation (0, i * 7, 0) material m }",
        "  sphere { radius 0.2 position (i, j, 2) material m2 }",
        "} }",
        "group { scale 2 torus { major 1 minor 0.2 material m } }",
        "union { material m2 sphere { radius 1 } box { extents (1, 1, 1) position (1, 0, 0) } }",
    ]) + "\n"
    seen = []
    for limit in (1, 10 ** 9):
        monkeypatch.setattr(objects_module, "COLUMNAR_MIN", limit)
        scene = read(text, False, monkeypatch)
        assert scene.objects.columnar == (limit == 1)
        # the evaluator's rows: every top-level primitive after the first (the group's torus
        # too), not the union
        assert scene.objects.n_written == (240 if limit == 1 else 0)
        eff = effects.analyze(scene)
        feats = decider.scene_features(scene)
        order = [o.index for o in prepare_objects(scene)]
        users = [(m.name, i) for m, i in scene.objects.material_users()]
        plan = pipeline.plan_for(scene, target="avx2")
        key = codegen.kernel_inputs(scene, plan).key_text()
        assert key == codegen.kernel_inputs(read(text, False, monkeypatch), plan).key_text()
        seen.append((eff.report, eff.generic_report, feats, order, users, plan.key(), scene.objects.kind_counts()))
    assert seen[0] == seen[1]


@pytest.mark.parametrize("family", ["grid", "cloud", "tori", "loop"])
def test_the_scale_benchs_scenes_are_columns_and_the_ordinary_scene(family, monkeypatch):
    """bench/scale.py's families at 2,500 objects: every shape a row (read from its line,
    or, for the loop, written by the evaluator from the 2,000th object), and the scene
    the ordinary path reads."""
    import sys

    from paths import ROOT

    monkeypatch.syspath_prepend(str(ROOT / "bench"))
    sys.modules.pop("scale", None)
    import scale

    text = scale.FAMILIES[family](2500)
    monkeypatch.setattr(batch, "MIN_LINES", 256)
    scene = parse_string(text, "bench.sdf")
    shapes = sum(1 for o in scene.objects if o.kind != "plane")
    assert scene.objects.columnar
    assert scene.objects.n_written == (shapes - 1999 if family == "loop" else shapes)
    from sdfc.language import objects as objects_module

    monkeypatch.setattr(objects_module, "COLUMNAR_MIN", 10 ** 9)
    assert read(text, False, monkeypatch, path="bench.sdf") == scene
