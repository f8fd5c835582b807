"""Effect analysis: each effect is on exactly when the scene calls for it, and the report
says why, with the source location that requires it."""
from __future__ import annotations

from effect_scenes import MATTE, SHINY, ball, scene

from sdfc.compiler.effects import analyze, report_lines
from sdfc.language import parse_string
from sdfc.language.shapes import SHAPES


def entry(eff, name):
    found = [e for e in eff.report if e.name == name]
    assert len(found) == 1, [e.name for e in eff.report]
    return found[0]


def test_a_matte_shadowless_scene_needs_none_of_the_runtime_effects():
    eff = analyze(scene(ball(), shadows=False))
    assert (eff.shadows, eff.specular, eff.reflections, eff.reflection_depth) == (False, False, False, 0)
    assert eff.runtime_flags == 0
    assert entry(eff, "reflections").reason == "no material has reflection > 0: no bounce loop"
    assert entry(eff, "shadows").reason.startswith("every light says shadows false")
    assert entry(eff, "shadows from light 1").reason == "effects.sdf:3, shadows false: no shadow rays"


def test_reflections_name_the_material_its_place_and_the_depth():
    text = ("camera { position (0, 2, 9) }\nlight { position (5, 10, 5)  emission (1, 1, 1) }\n"
            "material chrome { color (0.9, 0.9, 0.9)  reflection 0.5  shininess 30 }\n"
            "sphere { radius 1  material chrome }\n")
    eff = analyze(parse_string(text, "scene.sdf"))
    assert eff.reflections and eff.specular and eff.reflection_depth == 3
    r = entry(eff, "reflections")
    assert r.on and r.reason.startswith("material chrome (sphere #0), scene.sdf:3, reflection 0.5;")
    assert "up to 3 bounces" in r.reason
    s = entry(eff, "specular")
    assert s.on and "ks = reflection 0.5, shininess 30" in s.reason


def test_reflection_depth_zero_keeps_the_highlight_but_no_bounces():
    sc = scene(ball(SHINY)).with_settings(reflection_depth=0)
    eff = analyze(sc)
    assert not eff.reflections and eff.reflection_depth == 0 and eff.specular
    assert entry(eff, "reflections").reason.startswith("reflection_depth is 0")


def test_specular_needs_a_light():
    eff = analyze(parse_string(f"sphere {{ radius 1  {SHINY} }}\n", "dark.sdf"))
    assert eff.reflections and not eff.specular and not eff.shadows
    assert entry(eff, "specular").reason.startswith("no lights")


def test_shadows_are_decided_per_light():
    text = ("light { position (5, 10, 5)  emission (1, 1, 1)  shadows false }\n"
            "light { position (-5, 10, 5)  emission (1, 1, 1) }\n" + ball())
    eff = analyze(parse_string(text, "two.sdf"))
    assert eff.shadows and eff.shadow_lights == (False, True) and eff.lights == 2
    assert not entry(eff, "shadows from light 1").on
    assert entry(eff, "shadows from light 2").reason == "two.sdf:2, casts shadows"
    assert entry(eff, "shadows").reason.startswith("1 of 2 lights cast shadows, the first at two.sdf:2")


def test_shapes_rotations_scale_and_csg_are_listed_with_their_places():
    body = ("box { extents (1, 1, 1)  position (2, 1, 0)  rotation (0, 30, 0)  " + MATTE + " }\n"
            "box { extents (1, 1, 1)  position (-2, 1, 0)  " + MATTE + " }\n"
            "group { scale 0.5  torus { major 1  minor 0.2  " + MATTE + " } }\n"
            "smooth_union { radius 0.3  " + MATTE + "\n"
            "  sphere { radius 1 }  sphere { radius 1  position (1, 0, 0) } }\n")
    eff = analyze(scene(body))
    assert eff.kinds == ("plane", "sphere", "box", "torus") and eff.rotated == 1
    assert eff.csg and eff.smooth
    assert entry(eff, "shape boxframe").reason == "none in the scene: no code"
    assert entry(eff, "shape box").reason == "2 primitives, the first at effects.sdf:5"
    rot = entry(eff, "rotations")
    assert rot.on and "box at effects.sdf:5" in rot.reason and "1 unrotated" in rot.reason
    assert "torus at effects.sdf:7 (scale 0.5)" in entry(eff, "scale").reason
    assert "effects.sdf:8 (radius 0.3)" in entry(eff, "smooth operators").reason


def test_nothing_to_rotate_is_reported_as_left_out():
    eff = analyze(scene(ball()))
    assert eff.rotated == 0 and not entry(eff, "rotations").on
    assert not eff.csg and not entry(eff, "csg").on and not entry(eff, "smooth operators").on


def test_supersampling_lights_and_precision_are_reported():
    eff = analyze(scene(ball(), lights=2).with_settings(samples=3, precision="f64"))
    assert entry(eff, "supersampling").reason.startswith("3x3 samples (grid), 9 primary rays")
    assert entry(eff, "lights").reason == "2 lights: effects.sdf:3, effects.sdf:4"
    assert eff.f64 and entry(eff, "f64").on
    one = analyze(scene(ball()).with_settings(samples=1))
    assert not entry(one, "supersampling").on and not entry(one, "f64").on


def test_report_lines_split_compiled_in_from_left_out():
    eff = analyze(scene(ball(), shadows=False))
    lines = report_lines(eff)
    cut = lines.index("effects left out:")
    assert lines[0] == "effects compiled in:"
    assert "  shape sphere: 1 primitive, the first at effects.sdf:5" in lines[1:cut]
    assert any(l.startswith("  shadows: every light says shadows false") for l in lines[cut:])


def test_the_generic_report_compiles_everything_in_and_names_the_data_switch():
    eff = analyze(scene(ball(), shadows=False))
    generic = {e.name: e for e in eff.generic_report}
    for name in ("reflections", "specular", "shadows"):
        assert generic[name].on, name
        assert generic[name].reason.startswith("compiled in, switched off by"), generic[name].reason
    assert "the lights' shadow flags" in generic["shadows"].reason
    framed = [k for k, shape in SHAPES.items() if shape.frame]  # every kind but sphere and plane
    assert framed[:3] == ["box", "boxframe", "torus"] and "sphere" not in framed and "plane" not in framed
    assert not generic["rotations"].on and generic["rotations"].reason == (
        "no " + ", ".join(framed[:-1]) + " or " + framed[-1])
    boxed = {e.name: e for e in analyze(scene("box { extents (1, 1, 1)  " + MATTE + " }\n")).generic_report}
    assert boxed["rotations"].on and boxed["rotations"].reason.startswith(
        "generic build: every " + "/".join(framed) + " (1) does the full matrix multiply")
    assert not generic["shadows from light 1"].on  # a light flag works the same in both builds
    lines = report_lines(eff, specialize=False)
    assert lines[0].startswith("effects compiled in (generic build")
