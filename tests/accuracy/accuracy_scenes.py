"""Small scenes and render helpers shared by the accuracy tests."""
from paths import ROOT
from sdfc.language import load, parse_string

#: A floor, a mirror ball, a box on edge and a torus: hits at every angle, a shadow, a
#: reflection, so every knob has something to change.
TEST_SCENE = """camera { position (0, 1.2, 6)  look_at (0, 0.6, 0)  fov 50 }
light { position (4, 6, 5)  emission (3000, 3000, 3000) }
material floor { color (0.8, 0.8, 0.8)  shininess 10 }
material red   { color (0.9, 0.2, 0.2)  reflection 0.4  shininess 40 }
material blue  { color (0.2, 0.3, 0.9)  shininess 20 }
plane  { normal (0, 1, 0)  material floor }
sphere { radius 0.8  position (-0.9, 0.8, 0)  material red }
box    { extents (0.4, 0.4, 0.4)  position (0.9, 0.6, 0.3)  rotation (30, 40, 10)  material blue }
torus  { major 0.5  minor 0.15  position (0.2, 0.15, 1.4)  rotation (20, 0, 0)  material blue }
"""

PAPER = ("example_scene0", "room_scene", "vec_box_scene", "massive_scene")


def small_scene(**settings):
    return parse_string(TEST_SCENE, "accuracy-test.sdf").with_settings(**settings)


def example(name: str, **settings):
    return load(str(ROOT / "examples" / f"{name}.sdf"), **settings)
