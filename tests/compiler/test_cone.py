"""Cone-marched starts for primary rays (plan.cone, ``--cone on``; issue 16).

Each aligned group of 16 primary rays is stood for by one cone whose march (distance
minus the cone's radius, stopping 4 hit thresholds short) gives every ray of the group
its start. Conservative: the rays hit the same objects, at a t within the hit threshold
of the one they reach from t_start, in fewer steps of their own."""
import numpy as np
import pytest

from sdfc import api
from sdfc.compiler import codegen, decider, pipeline
from sdfc.compiler.layouts import NAMES as LAYOUTS

from sdfc.language import load

from paths import seed_scene as seed_path


def seed_scene(name, width, height):
    return load(str(seed_path(name))).with_settings(width=width, height=height)


def _render(scene, cone, **kw):
    return api.render_scene(scene, threads=1, stats=True, cone=cone, aov=("object", "depth"), mode="ray", **kw)


@pytest.mark.parametrize("name", ["easy_scene", "room_scene", "vec_box_scene"])
def test_same_hits_fewer_steps(name):
    """Against sphere-traced planes (plane steps off): a ray stepping to its plane by the
    exact distance along it needs no cone start, and the cone's own steps would only add."""
    scene = seed_scene(name, width=80, height=60)
    off, on = _render(scene, False, plane_steps=False), _render(scene, True, plane_steps=False)
    assert np.array_equal(on.aov["object"], off.aov["object"])
    hit = np.isfinite(off.aov["depth"])
    assert np.array_equal(hit, np.isfinite(on.aov["depth"]))
    rel = np.abs(on.aov["depth"][hit] - off.aov["depth"][hit]) / off.aov["depth"][hit]
    eps = scene.settings.hit_epsilon
    assert rel.max() <= 2 * eps
    # primary work (the cones' own steps included) goes down; the rays' own steps too
    assert on.stats["kind_steps"][0] < off.stats["kind_steps"][0]
    assert on.stats["kind_evals"][0] < off.stats["kind_evals"][0]
    assert on.steps.sum() < off.steps.sum()
    assert on.stats["rays_primary"] == off.stats["rays_primary"]


def test_off_is_the_build_without_a_cone_kernel():
    scene = seed_scene("easy_scene", width=16, height=16)
    for layout in LAYOUTS:
        plan = decider.plan_layout(scene, layout=layout)
        assert "sdfc_cone" not in codegen.kernel_symbols(plan)
        on = plan.with_(cone=True)
        assert ("sdfc_cone" in codegen.kernel_symbols(on)) == (layout == "ray")
        assert on.key() != plan.key()
    plan = pipeline.resolve_plan(decider.plan_layout(scene, layout="ray"), runnable=False)
    assert "sdfc_cone" not in pipeline.build_ir(scene, plan).text
    assert 'define void @"sdfc_cone"' in pipeline.build_ir(scene, plan.with_(cone=True)).text


def test_off_by_default_renders_as_before():
    scene = seed_scene("sphere_scene", width=32, height=24)
    default = api.render_scene(scene, threads=1, stats=True, mode="ray")
    off = api.render_scene(scene, threads=1, stats=True, mode="ray", cone=False)
    assert np.array_equal(default.rgb, off.rgb) and default.stats["steps"] == off.stats["steps"]
