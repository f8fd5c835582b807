"""time and frame in the language: values, the evaluator's marks, the helpers, frame ranges."""
from __future__ import annotations

import math

import pytest

from sdfc.language import SdfcError, frame_and_time, parse_string

MAT = "material m { color (1, 1, 1) }\n"


def marks(text: str, **at):
    return parse_string(MAT + text, **at).animation


def test_a_script_without_time_has_no_marks_and_the_same_model():
    text = MAT + "sphere { radius 1  position (1, 2, 3)  material m }"
    still = parse_string(text)
    assert still.animation is None
    assert parse_string(text, frame=7) == still


def test_time_and_frame_values():
    scene = parse_string(MAT + "render { fps 10 }\nsphere { radius 1  position (time, frame, 0)  material m }", frame=7)
    assert scene.objects[0].node.transform.offset[:2] == (0.7, 7.0)
    assert (scene.animation.frame, scene.animation.time) == (7, 0.7)
    assert frame_and_time(None, 0.75, 24) == (18, 0.75)
    with pytest.raises(SdfcError):
        frame_and_time(None, float("nan"), 24)


def test_the_marks_follow_lets_groups_and_csg():
    a = marks("let x = sin(time)\nlet y = 2\n"
              "sphere { radius 1  position (x, 0, 0)  material m }\n"         # 0: moves
              "sphere { radius 1  position (y, 0, 0)  material m }\n"         # 1: still
              "group { rotate (0, time * 10, 0)  box { extents (1, 1, 1)  material m } }\n"  # 2: turns
              "union { material m  sphere { radius 1 }  box { extents (1, 1 + time, 1)  position (2, 0, 0) } }\n")  # 3
    assert a.objects == {0, 2, 3}
    assert a.turning == {(2, ()), (3, (1,))}  # 0 only moves; the union's sphere stays
    assert not a.camera and not a.view and not a.lights and not a.materials


def test_camera_light_and_material_marks():
    a = marks("camera { position (0, 1, 5 + time)  look_at (0, 0, 0) }\n"
              "light { position (1, 1, 1)  emission (100 * (1 + time), 100, 100) }\n"
              "sphere { radius 1  material { color (mix(0.2, 0.8, smoothstep(0, 1, time)), 0.5, 0.5) } }")
    assert a.camera and a.view and a.lights and a.materials and not a.objects
    b = marks("camera { position (0, 1, 5)  look_at (sin(time), 0, 0) }\nsphere { radius 1  material m }")
    assert b.view and not b.camera


def test_helpers():
    s = parse_string(MAT + "sphere { radius 1  position (mix(2, 4, 0.25), clamp(7, 0, 3), mod(-1, 3))  material m }\n"
                     "sphere { radius smoothstep(0, 2, 1)  position keyframes(1.5, 0, (0, 0, 0), 1, (1, 2, 3), 2, (3, 2, 1))"
                     "  material m }")
    assert s.objects[0].node.transform.offset == (2.5, 3.0, 2.0)
    assert s.objects[1].node.params == (0.5,)
    assert s.objects[1].node.transform.offset == (2.0, 2.0, 2.0)
    with pytest.raises(SdfcError, match="mod\\(\\) by zero"):
        parse_string("let a = mod(1, 0)")
    with pytest.raises(SdfcError, match="every key's value must be a number"):
        parse_string("let a = keyframes(0, 0, 1, 1, (1, 1, 1))")


def test_frames_setting():
    s = parse_string("render { frames 3..50  fps 30 }").settings
    assert (s.frame_first, s.frame_last, s.fps) == (3, 50, 30.0)
    with pytest.raises(SdfcError, match="reversed"):
        parse_string("render { frames 9..3 }")
    with pytest.raises(SdfcError, match="'fps' must be > 0|fps"):
        parse_string("render { fps 0 }")


def test_camera_up_rolls_the_view():
    level = parse_string("camera { position (0, 0, 5)  look_at (0, 0, 0) }").camera
    same = parse_string("camera { position (0, 0, 5)  look_at (0, 0, 0)  up (0, 1, 0) }").camera
    rolled = parse_string("camera { position (0, 0, 5)  look_at (0, 0, 0)  up (1, 0, 0) }").camera
    assert all(math.isclose(a, b, abs_tol=1e-9) for a, b in zip(level.matrix, same.matrix))
    m = rolled.matrix  # the camera's +y (column 1) is world +x
    assert math.isclose(m[0 * 3 + 1], 1.0, abs_tol=1e-9)
