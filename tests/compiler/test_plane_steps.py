"""Plane steps (Plan.plane_steps, ``--plane-steps``; compiler/segments.py ``along``): with
segment culling, a plane's value at a march point v = n . p - off is linear along the ray,
so v / -(n . d) is the exact distance to it along the ray (+inf where the ray runs
parallel or away), and the march steps by that instead of sphere tracing down to it.

- Conservative: on random scenes over a floor, primary and shadow rays hit what they
  hit with sphere-traced planes, but for grazes within a few hit thresholds of a surface
  (numpy distances); t moves within the threshold.
- Per ray: every layout renders the same image and steps with it, planes packed (object
  layout) or alone, inlined objects and table rows beside them.
- What it does, by the counters: easy_scene's primary rays (a floor seen at a grazing
  angle) take a fifth of the steps; scenes without a plane get no such code.
"""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from graze_checks import aimed_rays, assert_only_grazes_move, kernel_body, scatter_text, shadow_rays
from kernels import Marcher
from paths import seed_scene
from sdfc import api, load
from sdfc.compiler import decider, pipeline
from sdfc.language import parse_string
from sdfc.language.errors import SdfcError

LAYOUTS = ("scalar", "object", "ray", "mixed")
#: Walls, floor and ceiling of a room (six planes: the object layout packs them).
ROOM = """camera { position (0, 1.5, 4) look_at (0, 1, 0) fov 70 }
plane { normal (0, 1, 0) material m }
plane { normal (0, -1, 0) position (0, 4, 0) material m }
plane { normal (1, 0, 0) position (-4, 0, 0) material m }
plane { normal (-1, 0, 0) position (4, 0, 0) material m }
plane { normal (0, 0, 1) position (0, 0, -6) material m }
plane { normal (0.2, 0, -1) position (0, 0, 8) material m }
"""


def _scene_text(rng, n: int, room: bool = False) -> str:
    text = scatter_text(rng, n, head=("render { width 40 height 30 samples 1 }",),
                        material="color (0.8, 0.7, 0.6) reflection 0.3", extent_z=0.4, turn_y=30)
    if room:  # the room's planes instead of scatter_text's camera and floor
        lines = [ln for ln in text.splitlines() if not ln.startswith(("camera", "plane"))]
        text = "\n".join(lines) + "\n" + ROOM
    return text


@pytest.mark.parametrize("seed", [1, 2])
@pytest.mark.parametrize("shadow", [False, True])
def test_plane_steps_hit_what_sphere_traced_planes_hit(seed, shadow):
    rng = np.random.default_rng(seed)
    scene = parse_string(_scene_text(rng, 9), f"random{seed}.sdf")
    if shadow:
        o, d, tmax = shadow_rays(rng)
    else:
        o, d, tmax = aimed_rays(scene, rng, 20, 0.6, 100)
    t0 = 1e-4 if shadow else 1e-5
    plan = decider.plan_layout(scene, layout="ray").with_(stats=True)
    assert plan.plane_steps and plan.segments
    traced = Marcher(scene, plan.with_(plane_steps=False))(o, d, t0, tmax, shadow=shadow)
    stepped = Marcher(scene, plan)(o, d, t0, tmax, shadow=shadow)
    assert (traced["obj"] >= 0).mean() > (0.05 if shadow else 0.3)
    assert_only_grazes_move(scene, traced, stepped, o, d, tmax, shadow, share=0.01, along=True)
    if not shadow:  # the floor is where most rays end, and far sooner
        assert stepped["steps"].sum() < 0.7 * traced["steps"].sum()


@pytest.mark.parametrize("room", [False, True])
@pytest.mark.parametrize("tables", [False, True])
def test_every_layout_renders_the_same_image_with_it(tables, room):
    text = _scene_text(np.random.default_rng(7), 60 if tables else 12, room=room)
    scene = parse_string(text, "planes.sdf")
    renders = {}
    for m in LAYOUTS:
        plan = pipeline.plan_for(scene, mode=m, target="avx2", tables=tables)
        renders[m] = api.render_scene(scene, plan=plan, threads=1, stats=True)
        assert renders[m].plan.plane_steps and renders[m].plan.tables == tables, m
    for m in ("scalar", "object", "mixed"):
        assert np.array_equal(renders[m].rgb, renders["ray"].rgb), m
        assert np.array_equal(renders[m].steps, renders["ray"].steps), m


def test_the_object_layout_packs_the_rooms_planes():
    scene = parse_string(_scene_text(np.random.default_rng(7), 3, room=True), "room.sdf")
    plan = pipeline.resolve_plan(pipeline.plan_for(scene, mode="object", target="avx2"), runnable=False)
    text = pipeline.build_ir(scene, plan).text
    assert "pack.plane" in text or "sdfc.data.pack.plane" in text
    assert "plane.along" in text and "plane.step" in text


def test_easy_scenes_floor_is_reached_in_a_fifth_of_the_steps():
    scene = load(str(seed_scene("easy_scene")), width=80, height=60)
    stepped = api.render_scene(scene, threads=1, stats=True)
    traced = api.render_scene(scene, threads=1, stats=True, plane_steps=False)
    assert "/ps1" in stepped.plan.key() and "/ps1" not in traced.plan.key()
    assert stepped.stats["kind_steps"][0] < 0.3 * traced.stats["kind_steps"][0]
    assert abs(stepped.rgb - traced.rgb).max() < 0.5  # hits moved within the threshold, no lost surface
    assert (abs(stepped.rgb - traced.rgb).max(axis=2) > 8 / 255).mean() < 0.003


def test_only_scenes_with_a_plane_and_plain_steps_get_it():
    sphere = load(str(seed_scene("sphere_scene")))
    assert not pipeline.plan_for(sphere).plane_steps  # no plane: nothing to step to
    easy = load(str(seed_scene("easy_scene")))
    assert pipeline.plan_for(easy).plane_steps
    assert not pipeline.plan_for(easy, relax=1.5).plane_steps  # relaxed steps read unbounding spheres
    assert not pipeline.plan_for(easy, segments=False).plane_steps  # the factors come with segment culling
    soft = parse_string(_scene_text(np.random.default_rng(3), 6).replace(
        "emission (900, 900, 900)", "emission (900, 900, 900) softness 0.2"), "soft.sdf")
    plan = pipeline.resolve_plan(pipeline.plan_for(soft, mode="ray", cone=True), runnable=False)
    text = pipeline.build_ir(soft, plan).text
    assert "plane.step" in kernel_body(text, "sdfc_march")
    for name in ("sdfc_cone", "sdfc_soft_shadow"):  # a cone's distance, a penumbra's estimate
        assert "plane.step" not in kernel_body(text, name), name


@pytest.mark.parametrize("bad", ["on", 1, 0.5])
def test_a_bad_value_is_refused(bad):
    scene = load(str(seed_scene("easy_scene")), width=16, height=12)
    with pytest.raises(SdfcError, match="plane_steps must be True or False"):
        api.render_scene(scene, plane_steps=bad)


def test_the_cli_takes_it(tmp_path):
    scene = str(seed_scene("easy_scene"))
    on = subprocess.run([sys.executable, "-m", "sdfc", "plan", scene], capture_output=True, text=True)
    assert on.returncode == 0 and "planes      a ray steps to a plane by its exact distance" in on.stdout
    off = subprocess.run([sys.executable, "-m", "sdfc", "plan", scene, "--plane-steps", "off"],
                         capture_output=True, text=True)
    assert off.returncode == 0 and "planes  " not in off.stdout and "/ps1" not in off.stdout
    bad = subprocess.run([sys.executable, "-m", "sdfc", "render", scene, "--plane-steps", "maybe", "-o",
                          str(tmp_path / "e.png")], capture_output=True, text=True)
    assert bad.returncode != 0 and not (tmp_path / "e.png").exists() and "Traceback" not in bad.stderr
