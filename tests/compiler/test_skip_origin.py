"""Plan.skip_origin (issue 16): mirror and shadow rays leave the object they are cast
from out of their distance when it is convex, so they no longer crawl along their own
surface in steps that grow like t * sin(angle).

- Which solids count as convex (language.model.convex), and that the kernels of every
  layout skip exactly those (IR content).
- The counters: sphere_scene's shadow and mirror rays take one step each with it on
  (the only object is their own), 44.17 and 28.75 per ray with it off.
- The images: within the hit threshold of the build without it, and no farther from
  the paper's reference; a non-convex object that shadows itself keeps its shadow.
"""
from __future__ import annotations

import numpy as np
import pytest

from paths import seed_reference, seed_scene
from graze_checks import kernel_body
from sdfc import api, load
from sdfc.compiler import codegen, pipeline
from sdfc.compiler.plan import SKIP_ORIGIN_MAX_OBJECTS
from sdfc.image_io import read_image, to_8bit
from sdfc.language import parse_string as loads
from sdfc.language.model import Csg, Primitive, convex
from sdfc.language.shapes import SHAPES

CONVEX_KINDS = {"plane", "sphere", "box", "capsule", "cylinder", "cone", "roundbox", "ellipsoid", "octahedron",
                "hexprism"}


def _prim(kind):
    return Primitive(kind, tuple(1.0 for _ in range(SHAPES[kind].arity)))


def test_which_solids_are_convex():
    assert {k for k in SHAPES if convex(_prim(k))} == CONVEX_KINDS
    sphere, box, torus = _prim("sphere"), _prim("box"), _prim("torus")
    assert convex(Csg("intersect", (sphere, box)))
    assert not convex(Csg("intersect", (sphere, torus)))
    assert convex(Csg("round", (box,), radius=0.1))
    for op in ("union", "subtract", "smooth_union", "smooth_intersect", "onion", "twist", "bend", "repeat"):
        assert not convex(Csg(op, (sphere, box), radius=0.1)), op


SCENE = """
render { width 64  height 48  samples 1 }
camera { position (0, 3, 7)  look_at (0, 0.5, 0)  fov 45 }
light { position (3, 8, 4)  emission (6000, 6000, 6000) }
material m { color (0.8, 0.7, 0.6)  reflection 0.3 }
plane { normal (0, 1, 0)  material m }
sphere { radius 0.8  position (-1.5, 0.8, 0)  material m }
torus { major 1  minor 0.3  position (1.5, 0.3, 0)  material m }
"""


def _shadow_and_march_ir(scene, **plan):
    plan = pipeline.resolve_plan(pipeline.plan_for(scene, **plan), runnable=False)
    return pipeline.build_ir(scene, plan).text, plan


def test_the_kernels_skip_exactly_the_convex_objects():
    scene = loads(SCENE)
    text, plan = _shadow_and_march_ir(scene, mode="ray")
    assert plan.layout == "ray" and plan.skip_origin
    for name in ("sdfc_march", "sdfc_shadow"):
        body = kernel_body(text, name)
        assert "origin.given" in body, name
        skipped = {line.split("=")[0].strip() for line in body.splitlines() if line.strip().startswith('%"skip.')}
        assert skipped and all("torus" not in s for s in skipped), (name, skipped)
        assert any("sphere" in s for s in skipped) and any("plane" in s for s in skipped), (name, skipped)
    off, _ = _shadow_and_march_ir(scene, mode="ray", skip_origin=False)
    assert "origin.given" not in off and "skip." not in off
    for layout in ("scalar", "object", "mixed"):  # every layout skips, so they keep agreeing
        other, other_plan = _shadow_and_march_ir(scene, mode=layout)
        assert codegen.has_skip_origin(other_plan) and "origin.given" in other, layout
        assert "skip.torus" not in other, layout


def test_the_decider_skips_up_to_its_object_count():
    """On by default up to SKIP_ORIGIN_MAX_OBJECTS objects (the culling the skipped
    object no longer does costs more than the steps it saves beyond: massive_scene's 91);
    --skip-origin / the plan field decides otherwise, with a reason either way."""
    small = api.kernel_scene(load(str(seed_scene("room_scene"))))
    big = api.kernel_scene(load(str(seed_scene("massive_scene"))))
    assert len(big.objects) > SKIP_ORIGIN_MAX_OBJECTS >= len(small.objects)
    for scene, default in ((small, True), (big, False)):
        plan = pipeline.plan_for(scene)
        assert plan.skip_origin is default and any("their own" in r for r in plan.reasons)
        for forced in (True, False):
            assert pipeline.plan_for(scene, skip_origin=forced).skip_origin is forced


def test_sphere_scene_rays_leave_their_own_sphere_in_one_step():
    scene = load(str(seed_scene("sphere_scene")), width=160, height=120)
    on = api.render_scene(scene, threads=1, stats=True).stats
    off = api.render_scene(scene, threads=1, stats=True, skip_origin=False).stats
    for st in (on, off):
        assert st["rays_shadow"] > 0 and st["rays_reflection"] > 0
    assert on["kind_steps"][1] == on["rays_shadow"] and on["kind_steps"][2] == on["rays_reflection"]
    assert off["kind_steps"][1] > 20 * off["rays_shadow"] and off["kind_steps"][2] > 20 * off["rays_reflection"]
    assert on["kind_steps"][0] == off["kind_steps"][0]  # primary rays have no origin


def _psnr(a, b):
    mse = float(((a.astype(np.float64) - b.astype(np.float64)) ** 2).mean())
    return float("inf") if mse == 0 else 10 * np.log10(255.0 ** 2 / mse)


@pytest.mark.parametrize("name", ["room_scene", "vec_spheres_scene", "easy_scene"])
def test_images_stay_within_the_hit_threshold(name):
    scene = load(str(seed_scene(name)))
    on = to_8bit(api.render_scene(scene, threads=2).rgb)
    off = to_8bit(api.render_scene(scene, threads=2, skip_origin=False).rgb)
    ref = read_image(str(seed_reference(name)))
    assert _psnr(on, off) > 60.0
    assert (on != off).any(axis=2).mean() < 0.02
    assert _psnr(on, ref) >= _psnr(off, ref) - 0.05


TORUS = """
render { width 96  height 72  samples 1 }
camera { position (0, 4, 5)  look_at (0, 0, 0)  fov 45 }
light { position (4, 1.2, 0)  emission (3000, 3000, 3000) SHADOWS}
material m { color (0.8, 0.7, 0.6)  reflection 0.3 }
torus { major 1.2  minor 0.35  material m }
"""


def test_a_non_convex_object_keeps_its_own_shadow_and_reflection():
    """A torus lit from the side shadows (and mirrors) its own far half: it is not convex,
    so nothing is skipped, bit for bit, and the self-shadow is there."""
    scene = loads(TORUS.replace("SHADOWS", ""))
    on = api.render_scene(scene, threads=1, stats=True)
    off = api.render_scene(scene, threads=1, stats=True, skip_origin=False)
    assert np.array_equal(on.rgb, off.rgb)
    assert on.stats["kind_steps"] == off.stats["kind_steps"]
    unshadowed = api.render_scene(loads(TORUS.replace("SHADOWS", "shadows false")), threads=1)
    assert not np.array_equal(on.rgb, unshadowed.rgb)  # the torus does shadow itself
