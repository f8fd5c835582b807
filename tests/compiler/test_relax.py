"""Over-relaxed sphere tracing (Plan.relax, ``--relax``; compiler/march.py): steps of
relax x d while consecutive unbounding spheres overlap, back to plain steps for the rest
of the ray at the first pair that does not (Keinert et al. 2014).

- Conservative: on random scenes, primary and shadow rays aimed at, beside and past the
  objects hit what they hit with plain steps, but for grazes within a few hit thresholds
  of a surface (numpy distances); t moves within the threshold.
- Per ray: every layout renders the same image and steps with it (the mixed hand-over
  carries the step state), inlined and from tables.
- What it does, by the counters: easy_scene's primary rays (a floor seen at a grazing
  angle) take a fifth fewer steps; the cone and soft-shadow kernels keep plain steps.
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


def _scene_text(rng, n: int) -> str:
    return scatter_text(rng, n, head=("render { width 40 height 30 samples 1 }",),
                        material="color (0.8, 0.7, 0.6) reflection 0.3", extent_z=0.4, turn_y=30)


@pytest.mark.parametrize("seed", [1, 2])
@pytest.mark.parametrize("shadow", [False, True])
@pytest.mark.parametrize("relax", [1.3, 1.9])
def test_relaxed_steps_hit_what_plain_steps_hit(seed, shadow, relax):
    rng = np.random.default_rng(seed)
    scene = parse_string(_scene_text(rng, 9), f"random{seed}.sdf")
    if shadow:
        o, d, tmax = shadow_rays(rng)
    else:
        o, d, tmax = aimed_rays(scene, rng, 20, 0.6, 100)
    t0 = 1e-4 if shadow else 1e-5
    plan = decider.plan_layout(scene, layout="ray").with_(stats=True, plane_steps=False)  # sphere-traced planes
    plain = Marcher(scene, plan)(o, d, t0, tmax, shadow=shadow)
    relaxed = Marcher(scene, plan.with_(relax=relax))(o, d, t0, tmax, shadow=shadow)
    assert (plain["obj"] >= 0).mean() > (0.05 if shadow else 0.3)
    assert_only_grazes_move(scene, plain, relaxed, o, d, tmax, shadow, share=0.01)


@pytest.mark.parametrize("tables", [False, True])
def test_every_layout_renders_the_same_image_with_it(tables):
    text = _scene_text(np.random.default_rng(7), 60 if tables else 12)
    scene = parse_string(text, "relaxed.sdf")
    renders = {}
    for m in LAYOUTS:
        plan = pipeline.plan_for(scene, mode=m, target="avx2", tables=tables, relax=1.4)
        renders[m] = api.render_scene(scene, plan=plan, threads=1, stats=True)
        assert renders[m].plan.relax == 1.4 and renders[m].plan.tables == tables, m
    for m in ("scalar", "object", "mixed"):
        assert np.array_equal(renders[m].rgb, renders["ray"].rgb), m
        assert np.array_equal(renders[m].steps, renders["ray"].steps), m


def test_easy_scenes_grazing_floor_takes_fewer_steps():
    scene = load(str(seed_scene("easy_scene")), width=80, height=60)
    plain = api.render_scene(scene, threads=1, stats=True, plane_steps=False)  # sphere-traced floor
    relaxed = api.render_scene(scene, threads=1, stats=True, relax=1.3)
    assert "/r1.3" in relaxed.plan.key() and "/r" not in plain.plan.key()
    assert relaxed.stats["kind_steps"][0] < 0.9 * plain.stats["kind_steps"][0]
    assert abs(relaxed.rgb - plain.rgb).max() < 0.5  # hits moved within the threshold, no lost surface
    assert (abs(relaxed.rgb - plain.rgb).max(axis=2) > 8 / 255).mean() < 0.002


def test_cones_and_soft_shadows_keep_plain_steps():
    soft = _scene_text(np.random.default_rng(3), 6).replace("emission (900, 900, 900)",
                                                           "emission (900, 900, 900) softness 0.2")
    scene = parse_string(soft, "soft.sdf")
    plan = pipeline.resolve_plan(pipeline.plan_for(scene, mode="ray", cone=True, relax=1.5), runnable=False)
    text = pipeline.build_ir(scene, plan).text

    assert "relax.fail" in kernel_body(text, "sdfc_march")
    for name in ("sdfc_cone", "sdfc_soft_shadow"):
        assert "relax" not in kernel_body(text, name), name


@pytest.mark.parametrize("bad", [5, 0.5, "1.3", True, float("nan")])
def test_bad_factors_are_refused(bad):
    scene = load(str(seed_scene("sphere_scene")), width=16, height=12)
    with pytest.raises(SdfcError, match="relax must be 0 .off. or a step factor from 1 to 1.95"):
        api.render_scene(scene, relax=bad)


def test_the_cli_takes_it_and_refuses_a_bad_factor(tmp_path):
    scene = str(seed_scene("sphere_scene"))
    out = tmp_path / "s.png"
    ok = subprocess.run([sys.executable, "-m", "sdfc", "plan", scene, "--relax", "1.3"], capture_output=True,
                        text=True)
    assert ok.returncode == 0 and "relax       march and shadow steps of 1.3 x d" in ok.stdout
    bad = subprocess.run([sys.executable, "-m", "sdfc", "render", scene, "--relax", "2.5", "-o", str(out)],
                         capture_output=True, text=True)
    assert bad.returncode != 0 and not out.exists()
    assert bad.stderr.strip().count("\n") == 0 and "--relax" in bad.stderr and "Traceback" not in bad.stderr
