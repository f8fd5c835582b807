"""The numerical hazards of docs/numerics.md "Hazards that used to break images": each
class as small scenes rendered in every layout, f32 and f64, checked against what the
scene means (not against another render that could share the fault).

- values beyond f32 (an emission above the largest f32 is a positioned error; finite
  lights whose irradiance overflows f32 near a surface give no NaN or inf pixel);
- rays born exactly on a surface march on when they leave it;
- degenerate but meaningful shapes (a box flat along one axis) render, with a warning;
- shapes much larger than their distance to the eye keep their surface in f32.
"""
from __future__ import annotations

import re

import numpy as np
import pytest

from sdfc.api import render_scene
from sdfc.compiler.pipeline import plan_for
from sdfc.language import parse_string
from sdfc.language.errors import SdfcError

from kernel_calls import Kernels
from stability_cases import LAYOUTS, MATERIALS, SMALL, far_small_script

PRECISIONS = ("f32", "f64")
BG = (0.2, 0.3, 0.4)


def _render(text: str, layout: str, precision: str, name: str = "hazard.sdf"):
    scene = parse_string(text, name).with_settings(precision=precision)
    return np.asarray(render_scene(scene, threads=2, mode=layout).rgb, np.float64)


def _is_bg(rgb) -> np.ndarray:
    return np.all(np.abs(rgb - np.asarray(BG)) < 1e-6, axis=-1)


# -- values beyond f32 ------------------------------------------------------------------

def test_emission_beyond_f32_is_a_positioned_error():
    text = ("render { width 8  height 6 }\ncamera { position (0, 1, 4) }\n"
            "light { position (0, 3, 0)  emission (1, 1e39, 1) }\n"
            "sphere { radius 1  material { color (1, 1, 1) } }\n")
    with pytest.raises(SdfcError) as exc:
        parse_string(text, "big.sdf")
    msg = str(exc.value)
    # checks.MAX_MAGNITUDE (1e12, issue 14) refuses it first, at the number, before the
    # f32 range check (language/checks.py) would
    assert msg.startswith("big.sdf:3:") and "too large" in msg and "1e+12" in msg, msg


@pytest.mark.parametrize("what", ["radius 1e39", "major 1e39  minor 1"])
def test_sizes_beyond_f32_are_positioned_errors(what):
    kind = "sphere" if what.startswith("radius") else "torus"
    text = (f"render {{ width 8  height 6 }}\ncamera {{ position (0, 1, 4) }}\n"
            f"{kind} {{ {what}  material {{ color (1, 1, 1) }} }}\n")
    with pytest.raises(SdfcError, match=r"^big.sdf:3:\d+: error: .*too large"):
        parse_string(text, "big.sdf")


# Two lights of the largest emissions f32 holds, 2 mm above a floor with a colour
# channel of 0, and a perfect mirror (kd = 0): E / (4 pi d^2) overflows f32 near them,
# and inf x 0 was NaN in every layout and precision. A script can no longer say 3e38
# (checks.MAX_MAGNITUDE), so the runtime's cap is tested by handing it the frame of a
# script with ordinary emissions and the lights turned up to 3e38 after the checks.
OVERFLOW = f"""render {{ {SMALL} }}
material dark {{ color (0, 0.5, 1)  reflection 1 }}
material floor {{ color (0.8, 0, 0.8) }}
camera {{ position (0, 1.2, 3)  look_at (0, 0, 0)  fov 50 }}
light {{ position (0, 0.002, 0)  emission (3000, 3000, 3000) }}
light {{ position (0.3, 0.002, 0.2)  emission (3000, 3000, 3000) }}
sphere {{ radius 0.3  position (-0.8, 0.3, 0)  material dark }}
plane {{ normal (0, 1, 0)  material floor }}
"""


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("layout", LAYOUTS)
def test_irradiance_beyond_f32_gives_no_nan(layout, precision):
    from sdfc.compiler import pipeline
    from sdfc.compiler.frame import frame_spec
    from sdfc.runtime.library import Runtime

    scene = parse_string(OVERFLOW, "hazard.sdf").with_settings(precision=precision)
    cs = pipeline.compile_scene(scene, plan_for(scene, mode=layout))
    spec = frame_spec(cs, scene.settings.width, scene.settings.height)
    spec.lights = [(pos, (3e38, 3e38, 3e38), *rest) for pos, _, *rest in spec.lights]
    rgb = np.asarray(Runtime.load().render(spec, threads=2).rgb, np.float64)
    assert np.isfinite(rgb).all()
    # the lights are seen: the floor is lit (far beyond 1), its green channel stays 0
    assert rgb[..., 0].max() > 1e30
    floor = rgb[..., 0] > 0
    assert (rgb[..., 1][floor] == 0).all()


# -- rays born on a surface -------------------------------------------------------------

# The eye exactly on the top face of a box (t_start 0): rays going up leave the face and
# must see the sky and the ball; rays going down enter the box and hit it at t = 0.
ON_FACE = f"""render {{ {SMALL}  t_start 0  background {BG} }}
{MATERIALS}
camera {{ position (0, 1, 0)  fov 60 }}
light {{ position (4, 6, 5)  emission (3000, 3000, 3000) }}
box {{ extents (2, 1, 2)  material blue }}
sphere {{ radius 0.5  position (0, 1.5, -3)  material red }}
"""


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("layout", LAYOUTS)
def test_a_ray_leaving_the_surface_it_starts_on_marches_on(layout, precision):
    rgb = _render(ON_FACE, layout, precision)
    h = rgb.shape[0]
    up, down = rgb[: h // 2 - 1], rgb[h // 2 + 1:]
    assert _is_bg(up).mean() > 0.5  # the sky above the face
    red = (up[..., 0] > 1.5 * up[..., 2]) & (up[..., 0] > 0.05)
    assert red.sum() >= 4  # the ball, above the face
    assert not _is_bg(down).any()  # every ray into the box hits it


@pytest.mark.parametrize("layout", LAYOUTS)
def test_a_ray_starting_on_a_surface_into_it_hits_at_zero(layout):
    scene = parse_string(ON_FACE, "on_face.sdf")
    k = Kernels(scene, plan_for(scene, mode=layout))
    o = np.array([[0.0, 1.0, 0.0]] * 4)
    d = np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.6, 0.8, 0.0], [0.6, -0.8, 0.0]])
    out = k.march(o, d, 0.0, 100.0)
    box = [i for i, so in enumerate(scene.objects) if so.kind == "box"][0]
    assert out["obj"][0] == -1 and out["obj"][2] == -1  # leaving into the sky: a miss
    assert list(out["obj"][[1, 3]]) == [box, box]
    assert list(out["t"][[1, 3]]) == [0.0, 0.0]  # entering: a hit where it starts


# -- degenerate but meaningful shapes -----------------------------------------------------

FLAT = f"""render {{ {SMALL}  background {BG} }}
{MATERIALS}
camera {{ position (0, 2, 3)  look_at (0, 0, 0)  fov 50 }}
light {{ position (4, 6, 5)  emission (3000, 3000, 3000) }}
box {{ extents (1, 0, 0.6)  material blue }}
"""


def test_a_flat_box_is_a_warning():
    scene = parse_string(FLAT, "flat.sdf")
    assert any("box extents (1, 0, 0.6) are 0 along y: it is flat" in w for w in scene.warnings)


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("layout", LAYOUTS)
def test_a_box_with_one_extent_zero_renders_as_a_rectangle(layout, precision):
    rgb = _render(FLAT, layout, precision)
    assert np.isfinite(rgb).all()
    # the rectangle |x| <= 1, |z| <= 0.6 on y = 0, seen from (0, 2, 3): its projection
    # covers the middle of the image, and it is lit from above (not the background)
    h, w = rgb.shape[:2]
    centre = rgb[h // 2 - 2:h // 2 + 2, w // 2 - 4:w // 2 + 4]
    assert not _is_bg(centre).any()
    assert centre[..., 2].min() > 0.05
    assert _is_bg(rgb[:3]).all()  # the top rows look past it


@pytest.mark.parametrize("text, message", [
    ("box { extents (1, 0, 0)", "box extents (1, 0, 0) have 2 zeros"),
    ("box { extents (1, -1, 1)", "box extents must all be >= 0"),
    ("torus { major 1  minor 0", "torus minor radius must be > 0"),
    ("boxframe { extents (1, 0, 1)  thickness 0", "boxframe thickness must be > 0"),
])
def test_what_has_no_area_is_refused(text, message):
    with pytest.raises(SdfcError, match=re.escape(message)):
        parse_string(f"camera {{ position (0, 1, 4) }}\n{text}  material {{ color (1, 1, 1) }} }}\n", "d.sdf")


def test_a_torus_of_major_radius_zero_is_a_ball():
    scene = parse_string("camera { position (0, 1, 4) }\n"
                         "torus { major 0  minor 1  material { color (1, 1, 1) } }\n", "t.sdf")
    assert any("torus major radius is 0: it is a ball of radius 1" in w for w in scene.warnings)


# -- far small features (class 4) ---------------------------------------------------------

# Shapes of about 1e-5 of their distance, 5 km away, seen with a 0.003 degree field of
# view by a turned camera, against the same framing from 50 m (stability_cases.py,
# far_small_script). f64 used to trace them with f32 rays, hit points and normals (ABI
# 2): neighbouring primary directions ~20 float steps apart, points rounded at 0.3 mm,
# normal taps at least 5 mm apart: 27.0 dB (shadows and mirrors off) and 22.7 dB (on)
# against the near framing, in every layout, tables on or off. With f64 from the camera
# model to the normal (sdfc_rays_f64, runtime/real.h): 44.5 and 44.1 dB. The bound
# leaves 4 dB for the framings' own differences (relative hit threshold, perspective).
FAR_SMALL_MIN_PSNR = 40.0


def _psnr(a, b) -> float:
    mse = float(np.mean((np.clip(a, 0, 1) - np.clip(b, 0, 1)) ** 2))
    return float("inf") if mse == 0 else 10.0 * np.log10(1.0 / mse)


_FAR_SMALL = {}


def _far_small(near: bool, shadows: bool, layout: str = "ray", tables: bool = False):
    key = (near, shadows, layout, tables)
    if key not in _FAR_SMALL:
        scene = parse_string(far_small_script(near=near, shadows=shadows), "far_small.sdf")
        scene = scene.with_settings(precision="f64")
        _FAR_SMALL[key] = np.asarray(render_scene(scene, threads=2, mode=layout, tables=tables).rgb, np.float64)
    return _FAR_SMALL[key]


@pytest.mark.parametrize("shadows", [False, True], ids=["plain", "shadows_mirrors"])
@pytest.mark.parametrize("tables", [False, True], ids=["inline", "tables"])
@pytest.mark.parametrize("layout", LAYOUTS)
def test_far_small_features_in_f64_look_as_from_near(layout, tables, shadows):
    far = _far_small(False, shadows, layout, tables)
    assert np.isfinite(far).all()
    psnr = _psnr(far, _far_small(True, shadows))
    assert psnr >= FAR_SMALL_MIN_PSNR, f"{psnr:.2f} dB against the near framing"
    # one f64 image whatever the layout and tables: the layouts share the march
    assert np.array_equal(far, _far_small(False, shadows, "ray", False))


def test_far_small_f64_regions_assemble_into_the_frame():
    """Regions (the Dask bands' path, sdfc_render_region) of an f64 frame are the whole
    frame's pixels, bit for bit, as in f32."""
    from sdfc.compiler import pipeline
    from sdfc.compiler.frame import frame_spec
    from sdfc.runtime.library import Runtime

    scene = parse_string(far_small_script(shadows=True), "far_small.sdf").with_settings(precision="f64")
    cs = pipeline.compile_scene(scene, plan_for(scene, mode="ray"))
    w, h = scene.settings.width, scene.settings.height
    spec = frame_spec(cs, w, h)
    assert spec.precision == "f64"
    rt = Runtime.load()
    whole = rt.render(spec, threads=2).rgb
    rows = [rt.render(spec, threads=1, region=(0, y, w, min(9, h - y))).rgb for y in range(0, h, 9)]
    assert np.array_equal(np.concatenate(rows), whole)
    assert np.array_equal(whole, _far_small(False, True).astype(np.float32))


def test_far_small_f64_with_cone_starts():
    """The cone kernel in f64 (its f32 cone_slope widened to the kernel's scalar, then
    splat: it failed to compile before, in every f64 build with --cone on) starts the
    f64 rays where they may start: the image is the one without cones within rounding."""
    from stability_cases import share_off

    scene = parse_string(far_small_script(shadows=True), "far_small.sdf").with_settings(precision="f64")
    coned = np.asarray(render_scene(scene, threads=2, mode="ray", cone=True).rgb, np.float64)
    assert share_off(coned, _far_small(False, True)) == 0.0
