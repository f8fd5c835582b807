"""The hard cases of docs/numerics.md as small scenes, and the renders the tests share.

Each ``Case`` is a complete ``.sdf`` script (tiny image, one sample where the case
allows) with the bounds its assertions use, stated here next to the scene so that a
reader sees what is promised for it:

- ``f64_share``: share of pixels an f64 render may differ from the f32 render by more
  than ``TOL`` on the displayed (clipped) value;
- ``max_steps_ray``: bound on any primary ray's step count (``Rendered.steps`` with one
  sample per pixel), ``mean_steps``: bound on steps per ray over all rays;
- ``exhausted``: exactly how many rays of the render run out of ``max_steps``.

Renders are cached per (case, layout, precision, threads), so the tests that check
different properties of one case share its renders.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Dict, Tuple

import numpy as np

from sdfc.api import render_scene
from sdfc.language import parse_string

LAYOUTS = ("scalar", "object", "ray", "mixed")
TOL = 2.0 / 255.0  # "differs": more than two levels of the 8-bit image

MATERIALS = """
material floor { color (0.8, 0.8, 0.8)  shininess 10 }
material red   { color (0.9, 0.2, 0.2)  reflection 0.4  shininess 40 }
material blue  { color (0.2, 0.3, 0.9)  shininess 20 }
material green { color (0.1, 0.8, 0.2)  shininess 5 }
material mirror { color (0.9, 0.9, 0.9)  reflection 0.9  shininess 80 }
"""

SMALL = "width 32  height 24  samples 1"


@dataclass(frozen=True)
class Case:
    name: str
    text: str
    f64_share: float = 0.0
    max_steps_ray: int = 200
    mean_steps: float = 60.0
    exhausted: int = 0
    why: str = ""
    segments: bool = True  # Plan.segments for the case's renders (with render()'s say)
    plane_steps: bool = True  # Plan.plane_steps likewise

    @property
    def scene(self):
        return _scene(self.name)


def script(render: str, body: str) -> str:
    return f"render {{ {render} }}\n{MATERIALS}\n{body}\n"


# -- the base scene of the invariance cases ---------------------------------------------
#
# Everything (shapes and lights) sits in one group, so moving or scaling the group and
# the camera moves or scales the whole scene. ``power`` scales the emission by s^2 so
# the irradiance E / (4 pi d^2) is unchanged.

INVARIANT_BODY = """
plane  { normal (0, 1, 0)  material floor }
sphere { radius 0.8  position (-0.9, 0.8, 0)  material red }
box    { extents (0.4, 0.4, 0.4)  position (0.9, 0.6, 0.3)  rotation (30, 40, 10)  material blue }
torus  { major 0.5  minor 0.15  position (0.2, 0.15, 1.4)  rotation (20, 0, 0)  material green }
boxframe { extents (0.3, 0.3, 0.3)  thickness 0.04  position (1.6, 0.3, -1)  rotation (0, 30, 0)  material blue }
light { position (4, 6, 5)  emission (3000, 3000, 3000) * power }
light { position (-5, 3, 2)  emission (800, 900, 1200) * power }
"""
INVARIANT_RENDER = f"{SMALL}  max_distance {{dist}}  t_start {{t0}}  shadow_t_start {{st0}}  normal_epsilon {{ne}}"


def invariant_script(offset: float = 0.0, scale: float = 1.0) -> str:
    """The base scene moved by (offset, offset, offset) and scaled by ``scale`` about
    the origin, with its camera; the lengths among the settings scaled with it."""
    def pos(x, y, z):
        return f"({offset + scale * x!r}, {offset + scale * y!r}, {offset + scale * z!r})"

    render = INVARIANT_RENDER.format(dist=repr(100.0 * scale), t0=repr(1e-5 * scale),
                                     st0=repr(1e-4 * scale), ne=repr(1e-4 * scale))
    body = (f"let power = {scale * scale!r}\n"
            f"camera {{ position {pos(0, 1.2, 6)}  look_at {pos(0, 0.6, 0)}  fov 50 }}\n"
            f"group {{ translate ({offset!r}, {offset!r}, {offset!r})  scale {scale!r}\n"
            f"{INVARIANT_BODY}}}\n")
    return script(render, body)


# -- the cases ---------------------------------------------------------------------------

LIGHT = "light { position (4, 6, 5)  emission (3000, 3000, 3000) }\n"


# -- far small features (issue 13, class 4) ------------------------------------------
#
# Five shapes of about 1e-5 of their distance (5 cm at 5 km) and a row of 1.4 cm beads
# in front of a plate, seen by
# a turned camera with a field of view of 0.006 degrees, and the same framing from 50 m
# (fov 0.57 degrees), where f32 resolves everything: in f32 at 5 km the ray directions
# of neighbouring pixels are ~20 f32 steps apart, hit points are rounded at 0.3 mm and
# the normal taps are at least 2^-20 |p| = 5 mm apart.

FAR_DISTANCE = 5000.0
NEAR_DISTANCE = 50.0
FAR_HALF_WIDTH = 0.12  # the cluster's half-height in metres (tan(fov / 2) D)
FAR_CENTRE = (1200.0, 400.0, -900.0)  # the cluster, world space
FAR_VIEW = (0.48, -0.2, 0.854)  # from the camera to the cluster (normalized below)
#: (kind, offset right, offset up, offset towards the camera, the shape's own lines)
FAR_SHAPES = (
    ("box", -0.06, 0.05, 0.02, "extents (0.02, 0.015, 0.025)  rotation (30, 40, 10)  material blue"),
    ("torus", 0.05, 0.04, 0.02, "major 0.025  minor 0.009  rotation (70, 20, 0)  material green"),
    ("sphere", 0.0, -0.05, 0.03, "radius 0.022  material red"),
    ("boxframe", -0.06, -0.05, 0.02, "extents (0.025, 0.025, 0.02)  thickness 0.004  rotation (20, 35, 5)  material floor"),
    ("box", 0.06, -0.04, 0.025, "extents (0.012, 0.03, 0.012)  rotation (10, 60, 45)  material red"),
    ("box", 0.0, 0.0, -0.02, "extents (0.14, 0.11, 0.004)  rotation ({tilt})  material floor"),
) + tuple(  # a row of beads: TABLE_MIN spheres, so that --tables on puts them in a table
    ("sphere", -0.0875 + 0.025 * k, -0.095, 0.01, "radius 0.007  material green") for k in range(8))


def far_small_script(near: bool = False, shadows: bool = False, size: str = "width 40  height 30  samples 2") -> str:
    """The far-small-features scene at 5 km (or, ``near``, the same framing from 50 m).
    The plate faces the camera (its rotation turns z onto the view direction); lights
    sit beside the cluster, so they are the same in both framings. ``shadows``: the
    lights cast shadows and the red material reflects."""
    u = np.asarray(FAR_VIEW, np.float64)
    u /= np.linalg.norm(u)
    right = np.cross(u, (0.0, 1.0, 0.0))
    right /= np.linalg.norm(right)
    up = np.cross(right, u)
    c = np.asarray(FAR_CENTRE, np.float64)
    dist = NEAR_DISTANCE if near else FAR_DISTANCE
    eye = c - dist * u
    fov = 2.0 * math.atan(FAR_HALF_WIDTH / dist) / 0.0174532925199
    # the plate's normal is -u: z turned by yaw about y, then pitch about x
    yaw = math.degrees(math.atan2(-u[0], -u[2]))
    pitch = math.degrees(math.asin(u[1]))
    tilt = f"{pitch!r}, {yaw!r}, 0"
    v = lambda x: "(" + ", ".join(repr(float(a)) for a in x) + ")"
    lines = [f"camera {{ position {v(eye)}  look_at {v(c)}  up (0, 1, 0)  fov {fov!r} }}"]
    for k, (dr, du, db) in enumerate(((-0.4, 0.5, 0.3), (0.5, 0.2, 0.6))):
        pos = c + dr * right + du * up - db * u
        lines.append(f"light {{ position {v(pos)}  emission {(6.0, 4.0)[k]} * (1, 0.95, 0.9)"
                     f"{'' if shadows else '  shadows false'} }}")
    for kind, dr, du, dt, rest in FAR_SHAPES:
        pos = c + dr * right + du * up - dt * u
        lines.append(f"{kind} {{ position {v(pos)}  {rest.format(tilt=tilt)} }}")
    red = "reflection 0.4" if shadows else "reflection 0"
    materials = MATERIALS.replace("reflection 0.4", red)
    return (f"render {{ {size}  max_distance {2 * dist!r}  hit_epsilon 1e-9  background (0.2, 0.3, 0.4) }}\n"
            f"{materials}\n" + "\n".join(lines) + "\n")


def _cases():
    c = []
    add = c.append

    add(Case("base", invariant_script(), f64_share=0.02, max_steps_ray=600, mean_steps=50,
             why="the scene the invariance cases move and scale"))
    for k in ("1e4", "1e6"):
        add(Case(f"translated_{k}", invariant_script(offset=float(k)), f64_share=0.02,
                 max_steps_ray=600, mean_steps=50,
                 why=f"the base scene {k} from the origin"))
    for k in ("1e-4", "1e4"):
        add(Case(f"scaled_{k}", invariant_script(scale=float(k)), f64_share=0.02,
                 max_steps_ray=600, mean_steps=50,
                 why=f"the base scene and its camera scaled by {k}"))

    # Eye 2 cm above an endless floor, looking at the horizon: the rows just below it
    # meet the floor at a shallow angle and need ~ln(h / (eps t)) / sin(angle) steps.
    add(Case("grazing_floor", script(SMALL, """
camera { position (0, 0.02, 0)  rotation (-1, 0, 0)  fov 40 }
light { position (0, 50, -50)  emission (300000, 300000, 300000) }
plane { normal (0, 1, 0)  material floor }
"""), f64_share=0.05, max_steps_ray=700, mean_steps=100))

    # Height 16 with one sample: row 8 has y = angle - 8 (2 angle / 16) = 0 exactly, so
    # its rays are exactly parallel to the floor, 1 mm below them: d = 1e-3 at every
    # step, 1e5 steps to max_distance, so each of the 32 rays runs out of steps.
    add(Case("parallel_floor", script("width 32  height 16  samples 1", """
camera { position (0, 0.001, 0)  rotation (0, 0, 0)  fov 40 }
light { position (0, 50, -50)  emission (300000, 300000, 300000) }
plane { normal (0, 1, 0)  material floor }
"""), f64_share=0.1, max_steps_ray=10000, mean_steps=700, exhausted=32, plane_steps=False,
        why="sphere tracing's step limit: plane steps leave the parallel row in one step "
            "(test_steps.py test_plane_steps_leave_a_parallel_ray_at_once)"))

    add(Case("inside_sphere", script(SMALL, """
camera { position (0.1, 0.2, 0.3)  rotation (10, 20, 0)  fov 60 }
light { position (0, 0.5, 0)  emission (100, 100, 100) }
light { position (0, 9, 0)  emission (30000, 30000, 30000) }
sphere { radius 2  material red }
plane { normal (0, 1, 0)  position (0, -3, 0)  material floor }
"""), max_steps_ray=1, mean_steps=1))
    add(Case("inside_box", script(SMALL, """
camera { position (0.1, 0.2, 0.3)  rotation (10, 20, 0)  fov 60 }
light { position (0, 0.5, 0)  emission (100, 100, 100) }
box { extents (1, 2, 3)  rotation (0, 30, 0)  material blue }
"""), max_steps_ray=1, mean_steps=1))
    # t_start 0 at the very centre: the first point is the centre itself, where the
    # gradient of a sphere or a box is zero.
    add(Case("centre_of_sphere", script(f"{SMALL}  t_start 0", """
camera { position (0, 0, 0)  fov 60 }
light { position (0, 0.5, 0)  emission (100, 100, 100) }
sphere { radius 1  material red }
box { extents (1, 1, 1)  position (5, 0, 0)  material blue }
"""), max_steps_ray=1, mean_steps=1))
    add(Case("centre_of_box", script(f"{SMALL}  t_start 0", """
camera { position (0, 0, 0)  fov 60 }
light { position (0, 0.5, 0)  emission (100, 100, 100) }
box { extents (1, 1, 1)  material blue }
"""), max_steps_ray=1, mean_steps=1))

    add(Case("thin_torus", script(SMALL, """
camera { position (0, 1.5, 3)  look_at (0, 0, 0)  fov 50 }
""" + LIGHT + """
torus { major 1  minor 0.001  material green }
torus { major 0.6  minor 0.001  rotation (90, 0, 0)  material red }
"""), f64_share=0.03, max_steps_ray=60, mean_steps=20))
    add(Case("spindle_torus", script(SMALL, """
camera { position (0, 2, 4)  look_at (0, 0, 0)  fov 50 }
""" + LIGHT + """
torus { major 0.5  minor 1  rotation (30, 0, 0)  material green }
"""), f64_share=0.03, max_steps_ray=150, mean_steps=25))
    add(Case("thin_boxframe", script(SMALL, """
camera { position (1.5, 1.8, 3)  look_at (0, 0, 0)  fov 50 }
""" + LIGHT + """
boxframe { extents (1, 1, 1)  thickness 0.001  rotation (0, 20, 0)  material blue }
"""), f64_share=0.03, max_steps_ray=80, mean_steps=25))
    add(Case("flat_box", script(SMALL, """
camera { position (0, 0.6, 3)  look_at (0, 0, 0)  fov 50 }
""" + LIGHT + """
box { extents (1, 0.000001, 1)  material blue }
box { extents (0.000001, 0.5, 0.5)  position (0, 0.5, -1)  material red }
"""), f64_share=0.03, max_steps_ray=90, mean_steps=25))

    # The new primitives' hard cases: a capsule thinner than the hit threshold of most
    # rays, a camera level with a cylinder's cap (rays graze the flat top), a pointed
    # cone seen along its axis, a very unequal ellipsoid (its bound steps short near the
    # long axis) and the octahedron's bound on its edges.
    add(Case("thin_capsule", script(SMALL, """
camera { position (0, 1.5, 3)  look_at (0, 0, 0)  fov 50 }
""" + LIGHT + """
capsule { a (-1, 0, 0)  b (1, 0, 0)  radius 0.001  material green }
capsule { a (0, -1, 0)  b (0, 1, 0.5)  radius 0.002  material red }
"""), f64_share=0.03, max_steps_ray=80, mean_steps=25))
    add(Case("grazing_cylinder_cap", script(SMALL, """
camera { position (0, 1, 4)  look_at (0, 1, 0)  fov 50 }
""" + LIGHT + """
cylinder { radius 1  height 1  material blue }
hexprism { radius 0.5  height 1  position (2, 0, -1)  material red }
"""), f64_share=0.03, max_steps_ray=200, mean_steps=40))
    add(Case("cone_tip_and_ellipsoid", script(SMALL, """
camera { position (0, 3, 0.001)  look_at (0, 0, 0)  fov 60 }
""" + LIGHT + """
cone { height 1  bottom 1  top 0  material green }
ellipsoid { radii (3, 0.05, 0.4)  position (0, -1.2, 0)  material red }
octahedron { size 0.6  position (1.5, 0, 0.5)  rotation (0, 30, 0)  material blue }
plane { normal (0, 1, 0)  position (0, -1.3, 0)  material floor }
"""), f64_share=0.03, max_steps_ray=260, mean_steps=40))

    # Repetition: rays that run exactly along cell faces (the camera at x = 1.5, on a
    # face of the 3-wide cells) and through many cells of an infinite repeat, and a
    # finite one seen past its last copy.
    add(Case("repeat_cell_faces", script(f"{SMALL}  max_distance 200", """
camera { position (1.5, 1, 6)  look_at (1.5, 0.5, -20)  fov 60 }
""" + LIGHT + """
plane { normal (0, 1, 0)  material floor }
repeat { cell (3, 0, 3)  material blue
    capsule { a (0, 0.2, 0)  b (0, 1.2, 0)  radius 0.2 }
}
repeat { cell (1, 1, 0)  limit (2, 1, 0)  translate (0, 3, -3)  rotate (0, 0, 15)  material red
    octahedron { size 0.3 }
}
"""), f64_share=0.05, max_steps_ray=800, mean_steps=80))

    # Twist: a tower seen along its axis from above (rays pass the axis, where the
    # twist's stretch is least) and from the side (its rim, where the step scale binds).
    add(Case("twist_near_axis", script(SMALL, """
camera { position (0.001, 6, 0.002)  look_at (0, 0, 0)  fov 40 }
""" + LIGHT + """
plane { normal (0, 1, 0)  position (0, -2.5, 0)  material floor }
twist { rate 90  material blue
    box { extents (0.6, 2, 0.6) }
}
twist { rate -30  translate (2.5, 0, 0)  material red
    capsule { a (0, -2, 0)  b (0, 2, 0)  radius 0.002 }
    capsule { a (0.5, -2, 0)  b (0.5, 2, 0)  radius 0.1 }
}
"""), f64_share=0.05, max_steps_ray=300, mean_steps=80))

    # Shapes far larger than their distance from the camera (issue 13, class 1): a planet
    # of a ground (radius 1e4) and a 1e4 m wall of a box beside the camera, with small
    # shapes standing on them. In the plain f32 forms the ground was speckle (7 dB from
    # the f64 render, 45% of pixels off); compiler/objects.py GIANT_RATIO switches them
    # to forms that do not cancel.
    add(Case("giant_ground", script(f"{SMALL}  max_distance 1000", """
camera { position (0, 1.5, 4)  look_at (0, 0.5, 0)  fov 50 }
""" + LIGHT + """
sphere { radius 10000  position (0, -10000, 0)  material floor }
box { extents (5000, 5000, 5000)  position (-5003, 5000, 0)  rotation (0, 0.01, 0)  material blue }
sphere { radius 0.5  position (0, 0.5, 0)  material red }
box { extents (0.3, 0.3, 0.3)  position (1.2, 0.3, 0.5)  rotation (0, 30, 0)  material green }
"""), f64_share=0.02, max_steps_ray=1100, mean_steps=60,
        why="rays grazing the ground's horizon take ~950 steps, as over any floor seen edge-on"))

    add(Case("bend_near_axis", script(SMALL, """
camera { position (0.001, 0.5, 6)  look_at (0, 0.3, 0)  fov 40 }
""" + LIGHT + """
plane { normal (0, 1, 0)  position (0, -1, 0)  material floor }
bend { rate 40  material blue
    box { extents (1.5, 0.1, 0.4) }
    capsule { a (-1.2, 0.3, 0)  b (1.2, 0.3, 0)  radius 0.002 }
}
"""), f64_share=0.05, max_steps_ray=300, mean_steps=80))

    # The opt-in effects on their hard cases: a soft light lying on the floor under a
    # ball, and one a degree above the horizon whose penumbra estimate d / (softness t)
    # over the floor is ~0.9 along the whole shadow ray (grazing_light's geometry),
    # and ambient occlusion in a three-way corner and under a ball resting on the floor
    # (samples inside the solids: h - d up to 2 h).
    add(Case("soft_light_on_floor", script(SMALL, """
camera { position (0, 0.2, 2.5)  look_at (0, 1.3, 0)  fov 60 }
light { position (0, 0, 0)  emission (1000, 1000, 1000)  softness 0.3 }
light { position (0, 8, 0.2)  emission (900, 900, 900)  softness 1 }
sphere { radius 0.5  position (0, 1.5, 0)  material red }
plane { normal (0, 1, 0)  material floor }
"""), f64_share=0.05, max_steps_ray=420, mean_steps=70))
    add(Case("soft_grazing_light", script(SMALL, """
camera { position (0, 60, 20)  look_at (0, 0, 0)  fov 30 }
light { position (-5730, 100, 0)  emission (4e9, 4e9, 4e9)  softness 0.02 }
plane { normal (0, 1, 0)  material floor }
sphere { radius 5  position (8, 5, 4)  material red }
"""), f64_share=0.05, max_steps_ray=90, mean_steps=500))
    add(Case("ao_corner", script(f"{SMALL}  ambient (0.6, 0.6, 0.6)  ao_radius 1", """
camera { position (2.5, 2, 2.5)  look_at (0, 0.3, 0)  fov 60 }
material clay { color (0.8, 0.8, 0.8)  ao 1 }
plane { normal (0, 1, 0)  material clay }
plane { normal (1, 0, 0)  position (-1, 0, 0)  material clay }
plane { normal (0, 0, 1)  position (0, 0, -1)  material clay }
sphere { radius 0.4  position (0, 0.4, 0)  material clay }
box { extents (0.2, 0.2, 0.2)  position (-0.8, 0.2, -0.8)  material clay }
"""), f64_share=0.05, max_steps_ray=300, mean_steps=60))

    add(Case("parallel_mirrors", script(f"{SMALL}  reflection_depth 6", """
camera { position (0, 0, 0)  rotation (0, 70, 0)  fov 50 }
light { position (0, 2, 0)  emission (2000, 2000, 2000) }
plane { normal (0, 0, 1)  position (0, 0, -1)  material mirror }
plane { normal (0, 0, -1)  position (0, 0, 1)  material mirror }
sphere { radius 0.3  position (-3, 0, 0)  material red }
"""), f64_share=0.05, max_steps_ray=900, mean_steps=280))

    # Lights exactly on a surface: on a ball's equator (the floor on that side sees it),
    # on the floor under a ball (the ball's underside sees it), and at the camera inside
    # a box with t_start 0, so the first hit point is the light's own position.
    add(Case("light_on_sphere", script(SMALL, """
camera { position (4, 3, 6)  look_at (0, 0.5, 0)  fov 50 }
light { position (1, 1, 0)  emission (1000, 1000, 1000) }
sphere { radius 1  position (0, 1, 0)  material red }
plane { normal (0, 1, 0)  material floor }
"""), f64_share=0.03, max_steps_ray=400, mean_steps=100))
    add(Case("light_on_floor", script(SMALL, """
camera { position (0, 0.2, 2.5)  look_at (0, 1.3, 0)  fov 60 }
light { position (0, 0, 0)  emission (1000, 1000, 1000) }
sphere { radius 0.5  position (0, 1.5, 0)  material red }
plane { normal (0, 1, 0)  material floor }
"""), f64_share=0.03, max_steps_ray=420, mean_steps=70))
    add(Case("light_at_hit_point", script(f"{SMALL}  t_start 0", """
camera { position (0, 0, 0)  fov 60 }
light { position (0, 0, 0)  emission (1000, 1000, 1000) }
box { extents (1, 1, 1)  material blue }
"""), max_steps_ray=1, mean_steps=1))
    add(Case("light_inside_object", script(SMALL, """
camera { position (0, 1.2, 6)  look_at (0, 0.6, 0)  fov 50 }
light { position (0, 0.8, 0)  emission (3000, 3000, 3000) }
sphere { radius 0.8  position (0, 0.8, 0)  material red }
plane { normal (0, 1, 0)  material floor }
"""), f64_share=0.02, max_steps_ray=600, mean_steps=80))

    add(Case("coincident", script(SMALL, """
camera { position (0, 1.5, 4)  look_at (0, 0.5, 0)  fov 50 }
""" + LIGHT + """
plane  { normal (0, 1, 0)  material floor }
box    { extents (3, 0.5, 3)  position (0, -0.5, -4)  material blue }
sphere { radius 0.7  position (0, 0.7, 0)  material red }
sphere { radius 0.7  position (0, 0.7, 0)  material green }
"""), f64_share=0.03, max_steps_ray=700, mean_steps=60))

    add(Case("box_edges", script(SMALL, """
camera { position (2, 2, 2)  look_at (0, 0, 0)  fov 40 }
""" + LIGHT + """
box { extents (0.8, 0.8, 0.8)  material blue }
"""), f64_share=0.03, max_steps_ray=70, mean_steps=30))

    for deg in ("0", "90", "-270", "180", "360", "1e6", "280"):
        add(Case(f"rotated_{deg}", script(SMALL, f"""
camera {{ position (0, 1.5, 4)  look_at (0, 0.3, 0)  fov 50 }}
{LIGHT}
box {{ extents (1, 0.3, 0.5)  position (-1, 0.3, 0)  rotation (0, {deg}, 0)  material blue }}
torus {{ major 0.5  minor 0.15  position (1, 0.3, 0)  rotation ({deg}, 0, 0)  material green }}
boxframe {{ extents (0.4, 0.3, 0.2)  thickness 0.05  position (0, 0.3, -1)  rotation (0, 0, {deg})  material red }}
"""), f64_share=0.03, max_steps_ray=130, mean_steps=22))

    add(Case("behind_camera", script(f"{SMALL}  background (0.2, 0.3, 0.4)", """
camera { position (0, 0, 0)  fov 60 }
""" + LIGHT + """
sphere { radius 1  position (0, 0, 3)  material red }
box { extents (1, 1, 1)  position (0, 0, 1.5)  material blue }
"""), max_steps_ray=15, mean_steps=12))
    add(Case("never_hit", script(f"{SMALL}  background (0.2, 0.3, 0.4)", """
camera { position (0, 0, 0)  fov 60 }
""" + LIGHT + """
sphere { radius 1  position (0, 5, -3)  material red }
"""), max_steps_ray=12, mean_steps=10))
    add(Case("no_objects", script(f"{SMALL}  background (0.2, 0.3, 0.4)", """
camera { position (0, 0, 0)  fov 60 }
""" + LIGHT), max_steps_ray=1, mean_steps=1))
    # Four steps are not enough for any ray here: every primary ray runs out. Rendered
    # without segment culling (Plan.segments), which tells the rays whose segment cannot
    # reach the sphere that they miss before they march (tests/stability/test_steps.py).
    add(Case("out_of_steps", script(f"{SMALL}  max_steps 4  max_distance 1000  background (0.2, 0.3, 0.4)", """
camera { position (0, 1, 6)  look_at (0, 0.5, 0)  fov 50 }
light { position (4, 6, 5)  emission (3000, 3000, 3000)  shadows false }
sphere { radius 0.8  position (0.37, 0.61, -20)  material green }
"""), max_steps_ray=4, mean_steps=4, exhausted=32 * 24, segments=False))

    # A floor and a ball lit from just above the horizon by a distant light, seen at an
    # angle and from straight above (where the hits land on the floor, not above it).
    add(Case("grazing_light", script(SMALL, """
camera { position (0, 60, 20)  look_at (0, 0, 0)  fov 30 }
light { position (-5730, 100, 0)  emission (4e9, 4e9, 4e9) }
plane { normal (0, 1, 0)  material floor }
sphere { radius 5  position (8, 5, 4)  material red }
"""), f64_share=0.02, max_steps_ray=90, mean_steps=500))
    add(Case("grazing_light_overhead", script(SMALL, """
camera { position (0, 90, 0)  rotation (-90, 0, 0)  fov 40 }
light { position (-4999.8, 43.6, 0)  emission (1e9, 1e9, 1e9) }
plane { normal (0, 1, 0)  material floor }
sphere { radius 10  position (15, 10, 5)  material red }
"""), f64_share=0.02, max_steps_ray=540, mean_steps=800))

    # Mirrors and no light at all: every colour is the background seen in a mirror, so
    # a mirror ray that hits its own surface shows (a convex mirror never sees itself).
    for name, camera, shape in (
        ("mirror_floor", "position (0, 0.3, 4)  look_at (0, 0.2, 0)", "plane { normal (0, 1, 0)  material half }"),
        ("mirror_floor_overhead", "position (0, 90, 0)  rotation (-90, 0, 0)", "plane { normal (0, 1, 0)  material half }"),
        ("mirror_ball", "position (0, 0.3, 4)  look_at (0, 0.2, 0)",
         "sphere { radius 1.5  position (0, 0.8, 0)  material half }"),
    ):
        add(Case(name, script(f"{SMALL}  background (0.2, 0.5, 1)", f"""
camera {{ {camera}  fov 60 }}
light {{ position (0, 5, 0)  emission (0, 0, 0) }}
material half {{ color (0.5, 0.5, 0.5)  reflection 0.5 }}
{shape}
"""), max_steps_ray=570, mean_steps=80))

    # Packet tails: widths that are not multiples of 4, 8 or 16, and a single pixel.
    for w, h in ((1, 4), (7, 5), (9, 4), (641, 3), (1, 1)):
        add(Case(f"size_{w}x{h}", script(f"width {w}  height {h}  samples 1  background (0.2, 0.3, 0.4)", """
camera { position (0, 0, 1.5)  fov 40 }
""" + LIGHT + """
sphere { radius 0.9  material red }
"""), max_steps_ray=70, mean_steps=40))
    add(Case("size_9x4_ss2", script("width 9  height 4  samples 2  background (0.2, 0.3, 0.4)", """
camera { position (0, 0, 1.5)  fov 40 }
""" + LIGHT + """
sphere { radius 0.9  material red }
"""), max_steps_ray=150, mean_steps=40))

    add(Case("fov_179", script(f"{SMALL}  background (0.2, 0.3, 0.4)", """
camera { position (0, 1, 0)  fov 179 }
""" + LIGHT + """
plane { normal (0, 1, 0)  material floor }
sphere { radius 1  position (0, 1, -3)  material red }
sphere { radius 1  position (4, 1, 0)  material blue }
"""), f64_share=0.05, max_steps_ray=210, mean_steps=30))
    add(Case("fov_0.01", script(f"{SMALL}  background (0.2, 0.3, 0.4)", """
camera { position (0, 1, 60)  look_at (0, 0.8, 0)  fov 0.01 }
""" + LIGHT + """
plane { normal (0, 1, 0)  material floor }
sphere { radius 0.8  position (0, 0.8, 0)  material red }
"""), f64_share=0.05, max_steps_ray=100, mean_steps=130))
    return tuple(c)


CASES: Tuple[Case, ...] = _cases()
BY_NAME: Dict[str, Case] = {c.name: c for c in CASES}


@lru_cache(maxsize=None)
def _scene(name: str):
    return parse_string(BY_NAME[name].text, f"{name}.sdf")


@lru_cache(maxsize=None)
def render(name: str, layout: str = "ray", precision: str = "f32", threads: int = 2, skip_origin: bool = True,
           segments: bool = True, plane_steps: bool = True, **settings):
    """The case rendered with stats (so step counts are kept); cached. ``skip_origin``,
    ``segments``, ``plane_steps``: those Plan fields (every layout has them; plane steps
    are on only with segments, in scenes with a plane)."""
    scene = _scene(name)
    if precision != "f32" or settings:
        scene = scene.with_settings(precision=precision, **settings)
    return render_scene(scene, threads=threads, stats=True, mode=layout, skip_origin=skip_origin,
                        segments=segments and BY_NAME[name].segments,
                        plane_steps=plane_steps and BY_NAME[name].plane_steps)


def displayed(rgb) -> np.ndarray:
    return np.clip(np.nan_to_num(np.asarray(rgb, np.float64), nan=-1.0), 0.0, 1.0)


def share_off(a, b, tol: float = TOL) -> float:
    """Share of pixels whose displayed value differs by more than ``tol`` in any channel."""
    d = np.abs(displayed(a) - displayed(b)).max(axis=2)
    return float(np.mean(d > tol))


def primary_rays(scene) -> np.ndarray:
    """World directions (H, W, 3) float32 of the one-sample-per-pixel primary rays, as
    runtime/camera.c computes them (the paper's camera, no half-pixel offset)."""
    s = scene.settings
    assert s.samples == 1
    f32 = np.float32
    angle = f32(math.tan(scene.camera.fov * 0.5 * 0.0174532925199))
    ratio = f32(s.width) / f32(s.height)
    sx = f32(2.0) * ratio * angle / f32(s.width)
    sy = f32(2.0) * angle / f32(s.height)
    u = np.arange(s.width, dtype=f32)[None, :]
    v = np.arange(s.height, dtype=f32)[:, None]
    x = (u * sx - ratio * angle) * np.ones_like(v)
    y = (angle - v * sy) * np.ones_like(u)
    ln = np.sqrt(x * x + y * y + f32(1.0))
    c = np.stack([x / ln, y / ln, f32(-1.0) / ln], axis=-1).astype(f32)
    m = np.asarray(scene.camera.matrix, f32).reshape(3, 3)
    return np.stack([m[i, 0] * c[..., 0] + m[i, 1] * c[..., 1] + m[i, 2] * c[..., 2] for i in range(3)], axis=-1)


@dataclass
class Analytic:
    """Exact first hits of the one-sample primary rays of a scene made of spheres and
    horizontal planes (float64, from the f32 directions the runtime uses).

    ``obj``: scene object index or -1; ``p``, ``n``: world hit point and normal;
    ``clear``: False where a ray passes within ``margin`` of a silhouette or meets a
    plane almost edge-on, where a sample may legitimately go either way."""

    obj: np.ndarray
    t: np.ndarray
    p: np.ndarray
    n: np.ndarray
    clear: np.ndarray


def analytic_hits(scene, margin: float = 0.03) -> Analytic:
    d = primary_rays(scene).astype(np.float64)
    o = np.asarray(scene.camera.position, np.float64)
    shape = d.shape[:2]
    best = np.full(shape, np.inf)
    obj = np.full(shape, -1)
    clear = np.ones(shape, bool)
    tmax = scene.settings.max_distance
    for i, so in enumerate(scene.objects):
        prim = so.node
        c = np.asarray(prim.transform.offset, np.float64)
        if prim.kind == "sphere":
            r = prim.params[0] * prim.transform.scale
            oc = o - c
            b = np.einsum("ijk,k->ij", d, oc)
            miss2 = oc @ oc - b * b  # squared distance of the line from the centre
            near = np.sqrt(np.maximum(miss2, 0.0))
            clear &= np.abs(near - r) > margin * r
            disc = r * r - miss2
            t = -b - np.sqrt(np.maximum(disc, 0.0))
            t = np.where((disc > 0) & (t > 0), t, np.inf)
        elif prim.kind == "plane":
            nrm = np.asarray(prim.params, np.float64)
            assert np.allclose(nrm, (0.0, 1.0, 0.0)), "horizontal planes only"
            dy = d[..., 1]
            with np.errstate(divide="ignore"):
                t = np.where(dy < 0, (c[1] - o[1]) / dy, np.inf)
            clear &= np.abs(dy) > margin * 0.1
        else:
            raise ValueError(prim.kind)
        clear &= np.abs(t - tmax) > margin * tmax
        take = (t < best) & (t < tmax)
        best = np.where(take, t, best)
        obj = np.where(take, i, obj)
    p = o + d * np.where(np.isfinite(best), best, 0.0)[..., None]
    n = np.zeros_like(p)
    for i, so in enumerate(scene.objects):
        at = obj == i
        if so.node.kind == "sphere":
            v = p[at] - np.asarray(so.node.transform.offset)
            n[at] = v / np.linalg.norm(v, axis=1, keepdims=True)
        else:
            n[at] = (0.0, 1.0, 0.0)
    return Analytic(obj, best, p, n, clear)


def segment_clears(p, q, centre, radius, margin: float) -> np.ndarray:
    """True where the segment p -> q (arrays of points) stays outside the ball
    (centre, radius * (1 + margin))."""
    v = q - p
    w = np.asarray(centre) - p
    s = np.clip(np.einsum("...k,...k", w, v) / np.einsum("...k,...k", v, v), 0.0, 1.0)
    gap = np.linalg.norm(p + v * s[..., None] - centre, axis=-1)
    return gap > radius * (1.0 + margin)


def without_shadows(scene):
    """The scene with no light casting shadows: every facing point is lit."""
    from dataclasses import replace

    return replace(scene, lights=tuple(replace(light, shadows=False) for light in scene.lights))
