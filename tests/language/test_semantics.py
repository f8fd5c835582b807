"""Evaluation: what scripts mean in the scene model (transforms, groups, CSG, materials,
loops, scopes, includes, overrides), checked against the model's documented contract."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sdfc.language import SdfcError, check_settings, load, parse_string, scene_difference, to_sdf
from sdfc.language.model import Csg, Primitive, Settings, camera_matrix, object_matrix

MAT = "material { color (1, 1, 1) }"


def scene(text):
    return parse_string(text, "t.sdf")


def prims(s):
    return [o.node for o in s.objects]


def local(t, p):
    return np.array(t.matrix).reshape(3, 3) @ (np.asarray(p) - np.array(t.offset))


def test_top_level_box_uses_the_paper_matrix_exactly():
    (box,) = prims(scene(f"box {{ extents (1, 2, 3)  position (4, 5, 6)  rotation (17, -30, 45)  {MAT} }}"))
    assert box.params == (1.0, 2.0, 3.0)
    assert box.transform.offset == (4.0, 5.0, 6.0)
    assert box.transform.matrix == object_matrix((17.0, -30.0, 45.0))
    assert box.transform.scale == 1.0


def test_group_transforms_compose_into_each_primitive():
    s = scene(f"""
    group {{ translate (1, 2, 3)  rotate (10, 20, 30)  scale 2
        group {{ translate (0, 1, 0)  rotate (0, 45, 0)  scale 0.5
            torus {{ major 1  minor 0.25  position (0.5, 0, 0)  rotation (90, 0, 0)  {MAT} }}
        }}
    }}""")
    (torus,) = prims(s)
    rng = np.random.default_rng(1)
    for p in rng.normal(size=(5, 3)) * 3:
        # Undo each level by hand: outer group, inner group, then the shape itself.
        q = np.array(object_matrix((10, 20, 30))).reshape(3, 3) @ (p - (1, 2, 3)) / 2
        q = np.array(object_matrix((0, 45, 0))).reshape(3, 3) @ (q - (0, 1, 0)) / 0.5
        q = np.array(object_matrix((90, 0, 0))).reshape(3, 3) @ (q - (0.5, 0, 0))
        assert np.allclose(local(torus.transform, p), q, atol=1e-12)
    assert torus.transform.scale == pytest.approx(1.0)


def test_scaled_sphere_distance_is_in_world_units():
    (sphere,) = prims(scene(f"group {{ translate (1, 0, 0)  scale 3  sphere {{ radius 1  position (0, 1, 0)  {MAT} }} }}"))
    p = np.array([5.0, 3.0, 0.0])
    d = sphere.transform.scale * (np.linalg.norm(local(sphere.transform, p)) - sphere.params[0])
    assert d == pytest.approx(np.linalg.norm(p - (1, 3, 0)) - 3)


def test_sphere_rotation_is_dropped_with_a_warning():
    s = scene(f"camera {{ }} light {{ position (0, 5, 0)  emission (1, 1, 1) }}\n"
              f"group {{ rotate (0, 30, 0)  sphere {{ radius 1  rotation (10, 0, 0)  {MAT} }} }}")
    (sphere,) = prims(s)
    assert sphere.transform.matrix == (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    assert any("rotation has no effect on a sphere" in w for w in s.warnings)


def test_plane_rotation_turns_the_normal_into_world_space():
    (plane,) = prims(scene(f"plane {{ normal (0, 1, 0)  position (0, -1, 0)  rotation (90, 0, 0)  {MAT} }}"))
    assert np.allclose(plane.params, (0, 0, 1), atol=1e-9)
    assert plane.transform.matrix == (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    assert plane.transform.offset == (0.0, -1.0, 0.0)


def test_plain_group_flattens_and_group_in_csg_is_a_union():
    s = scene(f"""
    group {{ {MAT}  sphere {{ radius 1 }}  box {{ extents (1, 1, 1) }} }}
    subtract {{ {MAT}
        box {{ extents (2, 2, 2) }}
        group {{ sphere {{ radius 1 }}  sphere {{ radius 1  position (1, 0, 0) }} }}
        group {{ torus {{ major 1  minor 0.1 }} }}
    }}""")
    assert [o.kind for o in s.objects] == ["sphere", "box", "csg"]
    csg = s.objects[2].node
    assert csg.op == "subtract"
    assert [type(c) for c in csg.children] == [Primitive, Csg, Primitive]
    assert csg.children[1].op == "union" and len(csg.children[1].children) == 2


def test_smooth_union_radius_is_scaled_to_world_units():
    s = scene(f"group {{ scale 2  smooth_union {{ radius 0.25  scale 3  {MAT}  sphere {{ radius 1 }} }} }}")
    assert s.objects[0].node.radius == pytest.approx(1.5)


def test_csg_material_is_its_own_else_its_first_shapes():
    s = scene("""
    material a { color (1, 0, 0) }
    material b { color (0, 1, 0) }
    material c { color (0, 0, 1) }
    union { material c  sphere { radius 1  material a } }
    union { sphere { radius 1  material b }  sphere { radius 1  material a } }
    group { material a  union { sphere { radius 1 }  box { extents (1, 1, 1)  material b } } }
    """)
    assert [o.material.name for o in s.objects] == ["c", "b", "a"]


def test_ignored_materials_in_csg_are_warned_about():
    s = scene("""
    material a { color (1, 0, 0) }
    material b { color (0, 1, 0) }
    union { sphere { radius 1  material a }  box { extents (1, 1, 1)  material b }
            group { material a  sphere { radius 2 } } }""")
    ignored = [w for w in s.warnings if "this material is ignored" in w]
    assert len(ignored) == 1 and ignored[0].startswith("t.sdf:4:80: warning: this material is ignored: a union")
    assert not any("never used" in w for w in s.warnings)


def test_group_material_is_inherited_and_overridden():
    s = scene("""
    material a { color (1, 0, 0) }
    material b { color (0, 1, 0) }
    group { material a
        sphere { radius 1 }
        group { sphere { radius 1 }  sphere { radius 1  material b } }
    }""")
    assert [o.material.name for o in s.objects] == ["a", "a", "b"]


def test_materials_are_listed_in_first_use_order_and_deduplicated():
    s = scene("""
    material unused { color (1, 1, 1) }
    material b { color (0, 1, 0) }
    material a { color (1, 0, 0) }
    sphere { radius 1  material a }
    sphere { radius 1  material { color (0.5, 0.5, 0.5) } }
    sphere { radius 1  material b }
    sphere { radius 1  material a }
    for i in 0..3 { sphere { radius 1  material { color (0.5, 0.5, 0.5) } } }
    for i in 0..2 { material shade { color (i, 0, 0) }  sphere { radius 1  material shade } }
    """)
    assert [m.name for m in s.materials] == ["a", "inline#1", "b", "shade", "shade#2"]
    assert s.objects[1].material is s.objects[4].material
    assert any("material 'unused' is never used" in w for w in s.warnings)


def test_lights_move_with_their_group():
    s = scene("group { translate (1, 2, 3)  scale 2  light { position (1, 0, 0)  emission (5, 5, 5)  shadows false } }")
    (light,) = s.lights
    assert light.position == (3.0, 2.0, 3.0) and light.emission == (5.0, 5.0, 5.0) and light.shadows is False


def test_look_at_points_the_camera_at_the_target():
    for target in [(0, 0, 0), (3, -1, 2), (-5, 4, -20), (0, 10, 0.001)]:
        s = scene(f"camera {{ position (1, 2, 9)  look_at {target}  fov 40 }}")
        d = np.array(camera_matrix(s.camera.rotation)).reshape(3, 3) @ (0, 0, -1)
        want = np.subtract(target, (1, 2, 9))
        assert np.allclose(d, want / np.linalg.norm(want), atol=1e-9)
        assert s.camera.rotation[2] == 0.0 and s.camera.fov == 40.0


def test_loops_bind_whole_numbers_and_nest():
    s = scene(f"for i in 1..4 {{ for j in 0..i {{ sphere {{ radius 1  position (i, j, 0)  {MAT} }} }} }}")
    assert [p.transform.offset[:2] for p in prims(s)] == [
        (1.0, 0.0), (2.0, 0.0), (2.0, 1.0), (3.0, 0.0), (3.0, 1.0), (3.0, 2.0)]
    empty = scene("for i in 3..3 { }")
    assert any("runs zero times" in w for w in empty.warnings)


def test_let_is_lexically_scoped():
    s = scene(f"let r = 1\ngroup {{ let r = 2  sphere {{ radius r  {MAT} }} }}\nsphere {{ radius r  {MAT} }}")
    assert [p.params[0] for p in prims(s)] == [2.0, 1.0]
    with pytest.raises(SdfcError, match="unknown name 'inner'"):
        scene(f"group {{ let inner = 2 }}\nsphere {{ radius inner  {MAT} }}")


def test_expressions():
    s = scene(f"""
    let v = (1, 2, 3) * 2 - (0, 1, 0) / 2
    let w = abs(-v) * (1, 0, 1) + max((1, 9, 1), (2, 0, 2))
    sphere {{ radius sqrt(16) + floor(1.7) - min(3, 1, 2) + cos(pi) * -1 + length((3, 4, 0)) / 5
              position (w.x, w.y, v.z)  {MAT} }}""")
    (sphere,) = prims(s)
    assert sphere.params[0] == pytest.approx(4 + 1 - 1 + 1 + 1)
    assert sphere.transform.offset == (4.0, 9.0, 6.0)


def test_every_element_has_a_span_and_the_scene_its_source(tmp_path):
    path = tmp_path / "s.sdf"
    path.write_text("camera { fov 50 }\nrender { samples 1 }\nlight { position (0, 5, 0)  emission (1, 1, 1) }\n"
                    "material m { color (1, 1, 1) }\nunion { material m\n  sphere { radius 1 }\n}\n")
    s = load(path)
    assert s.source == str(path)
    assert (s.camera.span.line, s.settings.span.line, s.lights[0].span.line, s.materials[0].span.line) == (1, 2, 3, 4)
    obj = s.objects[0]
    assert (obj.span.line, obj.node.span.line, obj.node.children[0].span.line) == (5, 5, 6)
    assert obj.span.file == str(path) and obj.span.col == 1 and obj.span.end_col == 6


def test_include_is_relative_to_the_including_file_and_shares_names(tmp_path):
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "materials.sdf").write_text('material gold { color (1, 0.8, 0.3) }\nlet unit = 2\ninclude "shapes.sdf"\n')
    (tmp_path / "lib" / "shapes.sdf").write_text("sphere { radius unit  material gold }\n")
    (tmp_path / "main.sdf").write_text('include "lib/materials.sdf"\ngroup { translate (unit, 0, 0)  include "lib/shapes.sdf" }\n')
    s = load(tmp_path / "main.sdf")
    assert [p.transform.offset for p in prims(s)] == [(0.0, 0.0, 0.0), (2.0, 0.0, 0.0)]
    assert s.objects[0].span.file.endswith("shapes.sdf")


def test_errors_in_included_files_point_into_them(tmp_path):
    (tmp_path / "inner.sdf").write_text("\nsphere { radius -1  material { color (1, 1, 1) } }\n")
    (tmp_path / "main.sdf").write_text('include "inner.sdf"\n')
    with pytest.raises(SdfcError) as info:
        load(tmp_path / "main.sdf")
    assert info.value.span.file.endswith("inner.sdf") and info.value.span.line == 2
    assert "sphere { radius -1" in str(info.value)


def test_missing_file():
    with pytest.raises(SdfcError) as info:
        load("no/such/scene.sdf")
    assert str(info.value) == "sdfc: error: cannot read 'no/such/scene.sdf': No such file or directory"
    assert info.value.span is None


def test_overrides_replace_settings_and_are_checked(tmp_path):
    path = tmp_path / "s.sdf"
    path.write_text("render { width 640  samples 2 }\n")
    s = load(path, width="320", samples=1, precision="f64", background="0.1,0.2,0.3", max_distance=50)
    assert (s.settings.width, s.settings.samples, s.settings.precision) == (320, 1, "f64")
    assert s.settings.background == (0.1, 0.2, 0.3) and s.settings.max_distance == 50.0
    # The language's own syntax, as in a render block (one value parser for both).
    s = load(path, background="(0.2, 0.3, 0.5)", max_distance="2 * 25", hit_epsilon="1e-4")
    assert s.settings.background == (0.2, 0.3, 0.5) and s.settings.max_distance == 50.0
    for bad, message in [({"width": "0"}, "width must be at least 1, got 0"),
                         ({"samples": "two"}, "samples must be a whole number, got 'two'"),
                         ({"widht": "3"}, "unknown setting 'widht'; did you mean 'width'?"),
                         ({"precision": "f16"}, "unknown precision 'f16'; expected f32 or f64"),
                         ({"hit_epsilon": "nan"}, "hit_epsilon must be a number, got 'nan'"),
                         ({"background": "(0.2, 0.3"}, "background must be a vector like (0, 0, 0), got '(0.2, 0.3'")]:
        with pytest.raises(SdfcError) as info:
            load(path, **bad)
        assert info.value.message == message and info.value.span is None


def test_check_settings_is_reusable():
    assert check_settings(Settings()) == []
    assert check_settings(Settings(hit_epsilon=0.5))[0].startswith("sdfc: warning: hit_epsilon 0.5")
    with pytest.raises(SdfcError, match="reflection_depth must be at most 64"):
        check_settings(Settings(reflection_depth=100))


def test_json_scenes_load_through_the_same_entry_point(tmp_path):
    path = tmp_path / "s.json"
    path.write_text('{"camera": {"fov": 60, "position": {"x": 0, "y": 0, "z": 0}, "rotation": {"x": 0, "y": 0, "z": 0}},'
                    '"objects": []}')
    assert load(path, width=100).settings.width == 100


def test_warnings_are_formatted_diagnostics():
    s = scene(f"camera {{ }}\nlight {{ position (0, 1, 0)  emission (1, 1, 1) }}\n"
              f"torus {{ major 1  minor 2  {MAT} }}\nplane {{ normal (0, 2, 0)  {MAT} }}")
    assert len(s.warnings) == 2
    assert s.warnings[0].startswith("t.sdf:3:24: warning: torus minor radius 2 is larger than its major radius 1")
    assert s.warnings[1].startswith("t.sdf:4:16: warning: plane normal (0, 2, 0) has length 2, not 1")
    assert all("\n" in w and "^" in w for w in s.warnings)


def test_to_sdf_writes_groups_and_csg_back_as_an_equivalent_script():
    s = scene(f"""
    camera {{ position (1, 2, 3)  rotation (10, 20, 0)  fov 45 }}
    render {{ width 320  precision f64 }}
    light {{ position (0, 9, 0)  emission (100, 100, 100)  shadows false }}
    group {{ translate (1, 0, 0)  rotate (0, 30, 0)  scale 2
        smooth_union s {{ radius 0.2  {MAT}
            sphere {{ radius 1 }}
            intersect {{ box {{ extents (1, 1, 1)  rotation (5, 6, 7) }}  torus {{ major 1  minor 0.3 }} }}
        }}
        plane {{ normal (0, 1, 0)  rotation (0, 0, 10)  {MAT} }}
    }}""")
    back = parse_string(to_sdf(s))
    assert scene_difference(s, back, tol=1e-9) is None
    assert back.objects[0].name == "s" and back.lights[0].shadows is False


def test_json_values_get_the_same_checks(tmp_path):
    obj = ('{"kind": "%s", "position": {"x": 0, "y": 0, "z": 0}, "rotation": {"x": 0, "y": 0, "z": 0}, '
           '"color": {"x": 1, "y": 1, "z": 1}, "reflection": %s, "shininess": 1, "params": %s}')
    cam = '"camera": {"fov": 60, "position": {"x": 0, "y": 0, "z": 0}, "rotation": {"x": 0, "y": 0, "z": 0}}'
    cases = [
        (obj % ("sphere", 0, '{"radius": -1}'), "object 0: sphere radius must be > 0, got -1", '"radius"'),
        (obj % ("torus", 2, '{"r1": 1, "r2": 0.5}'), "object 0: reflection must be between 0 and 1, got 2",
         '"reflection"'),
        (obj % ("box", 0, '{"extents": {"x": 1, "y": 0, "z": 0}}'),
         "object 0: box extents (1, 0, 0) have 2 zeros: a box needs at least two positive extents", '"extents"'),
        (obj % ("box", 0, '{"extents": {"x": 1, "y": -1, "z": 1}}'),
         "object 0: box extents must all be >= 0, got (1, -1, 1)", '"extents"'),
    ]
    for body, message, key in cases:
        path = tmp_path / "s.json"
        path.write_text("{%s,\n\"objects\": [\n  %s]}" % (cam, body))
        with pytest.raises(SdfcError) as info:
            load(path)
        assert info.value.message == message
        # At the key of the value it is about (no longer at 1:1 or the object's "kind").
        assert (info.value.span.line, info.value.span.col) == (3, 3 + body.index(key))
    path.write_text("{%s, \"objects\": [%s]}" % (cam, obj % ("torus", 0, '{"r1": 1, "r2": 2}')))
    assert "object 0: torus minor radius 2 is larger" in load(path).warnings[0]
    # the paper's renderer draws a box with one extent 0 (a rectangle): so does sdfc, warning
    path.write_text("{%s, \"objects\": [%s]}" % (cam, obj % ("box", 0, '{"extents": {"x": 1, "y": 0, "z": 1}}')))
    assert "object 0: box extents (1, 0, 1) are 0 along y: it is flat" in load(path).warnings[0]


def test_many_warnings_find_their_lines_from_one_index():
    """A rotated sphere warns; 3,000 of them show each its own line, and the lines are
    found from one index of the text (language/errors.py), not by a scan from the top
    per warning, which is quadratic in the file (cloud of 10^4 shapes: 18 s to load)."""
    from sdfc.language import errors

    head = "material m { color (1, 1, 1) }\ncamera { position (0, 0, 30) }\n"
    body = "".join(f"sphere {{ radius 0.5 position ({i}, 0, 0) rotation (0, {i % 90 + 1}, 0) material m }}\n"
                   for i in range(3000))
    errors._line_starts.cache_clear()
    scene = parse_string(head + body, "many.sdf")
    assert errors._line_starts.cache_info().misses == 1
    shown = [w for w in scene.warnings if "rotation has no effect" in w]
    assert len(shown) == 3000
    assert shown[-1].startswith("many.sdf:3002:") and "position (2999, 0, 0)" in shown[-1]


def test_every_shape_is_checked_though_checks_are_kept_per_parameters():
    """checks.check_shape keeps what it found for parameters it has seen: a warning is
    still given at each shape that earns it, and an error names the very numbers written
    (-0 is not taken for the 0 seen before)."""
    from sdfc.language import SdfcError

    text = ("material m { color (1, 1, 1) }\n"
            "box { extents (1, 0, 1) material m }\nbox { extents (1, 0, 1) position (3, 0, 0) material m }\n")
    scene = parse_string(text, "w.sdf")
    assert [w.split(": warning: ")[0] for w in scene.warnings if "flat" in w] == ["w.sdf:2:15", "w.sdf:3:15"]
    for radius in ("0", "-0", "0"):
        with pytest.raises(SdfcError) as err:
            parse_string(f"material m {{ color (1, 1, 1) }}\nsphere {{ radius {radius} material m }}\n")
        assert str(err.value).splitlines()[0].endswith(f"sphere radius must be > 0, got {radius}")


def test_matrix_products_are_sums_from_zero_in_order():
    """model.mat_mul (unrolled) is sum(a[i, k] * b[k, j] for k) to the bit, the sign of a
    zero included: every rotated object's matrix is two of them."""
    import math
    import random

    from sdfc.language.model import mat_mul

    rng = random.Random(4)
    pool = [0.0, -0.0, 1.0, -1.0, 0.5, 1e-300, -3.25]
    for _ in range(2000):
        a = tuple(rng.choice(pool) if rng.random() < 0.4 else rng.uniform(-2, 2) for _ in range(9))
        b = tuple(rng.choice(pool) if rng.random() < 0.4 else rng.uniform(-2, 2) for _ in range(9))
        want = tuple(sum(a[3 * i + k] * b[3 * k + j] for k in range(3)) for i in range(3) for j in range(3))
        got = mat_mul(a, b)
        assert all(x == y and math.copysign(1, x) == math.copysign(1, y) for x, y in zip(got, want)), (a, b)

