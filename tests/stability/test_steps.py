"""Step counts stay below each case's stated bounds, and exhausted rays follow one rule.

The rule (compiler/march.py, docs/numerics.md "Rays that run out of steps"): a
ray still marching after ``max_steps`` iterations is counted in ``stats.exhausted`` and
reported as a hit on the object nearest to its last point, at its last t, so it is
shaded there like any hit (never left black, never the background).
"""
import numpy as np
import pytest

from kernel_calls import Kernels
from sdfc.api import render_scene
from sdfc.compiler.pipeline import plan_for
from stability_cases import BY_NAME, CASES, LAYOUTS, primary_rays, render

NAMES = [c.name for c in CASES]


@pytest.mark.parametrize("case", CASES, ids=NAMES)
def test_steps_below_bounds(case):
    r = render(case.name, "ray")
    st = r.stats
    rays = st["rays_primary"] + st["rays_shadow"] + st["rays_reflection"]
    per_ray = st["steps"] / max(1, rays)
    samples = case.scene.settings.samples ** 2
    assert int(r.steps.max()) <= case.max_steps_ray * samples
    assert per_ray <= case.mean_steps, f"{per_ray:.1f} steps per ray"


@pytest.mark.parametrize("layout", LAYOUTS)
@pytest.mark.parametrize("case", CASES, ids=NAMES)
def test_exhausted_rays_are_counted(case, layout):
    assert render(case.name, layout).stats["exhausted"] == case.exhausted


def _background(scene):
    return np.asarray(scene.settings.background, np.float32)


def test_exhausted_rays_are_shaded_on_their_nearest_object():
    """max_steps 4 and a sphere 20 units away: every primary ray is still marching
    after 4 steps, most of them aimed nowhere near the sphere, and every one of them is
    reported as the sphere at its fourth t and shaded there."""
    case = BY_NAME["out_of_steps"]
    scene = case.scene
    r = render(case.name, "ray")
    assert r.stats["rays_primary"] == case.exhausted
    assert (r.steps == scene.settings.max_steps).all()
    assert not np.isclose(r.rgb, _background(scene)).all(axis=2).any()

    k = Kernels(scene, plan_for(scene, mode="ray", segments=False))
    d = primary_rays(scene).reshape(-1, 3)
    o = np.tile(scene.camera.position, (len(d), 1))
    m = k.march(o, d, scene.settings.t_start, scene.settings.max_distance)
    assert (m["obj"] == 0).all()
    # The fourth t: past the first step (about 25 units), short of max_distance.
    assert (m["t"] > 20.0).all() and (m["t"] < scene.settings.max_distance).all()


def test_with_segments_only_the_rays_near_the_sphere_run_out():
    """out_of_steps with segment culling: a ray whose segment cannot come near the
    sphere's bound is a miss after one step (its distance is +inf) and shows the
    background; those that can still run out of steps and show the sphere."""
    from sdfc.api import render_scene

    case = BY_NAME["out_of_steps"]
    scene = case.scene
    off = render(case.name, "ray")
    on = render_scene(scene, threads=2, stats=True, mode="ray", segments=True)
    assert not off.plan.segments and on.plan.segments
    near = on.steps == scene.settings.max_steps
    assert 0 < near.sum() == on.stats["exhausted"] < 0.05 * near.size
    assert (on.steps[~near] == 1).all()
    bg = np.isclose(on.rgb, _background(scene)).all(axis=2)
    assert np.array_equal(bg, ~near)
    assert np.array_equal(on.rgb[near], off.rgb[near])


def test_parallel_ray_runs_out_on_the_floor():
    """The row of rays exactly parallel to the floor: d is 1e-3 at every step, so each
    ray takes max_steps steps, is counted, and shows the floor, not the background."""
    case = BY_NAME["parallel_floor"]
    r = render(case.name, "ray")
    s = case.scene.settings
    row = r.steps[8]
    assert (row == s.max_steps).all()
    assert ((r.steps == s.max_steps).sum()) == case.exhausted
    assert (r.rgb[8].sum(axis=1) > 0).all()


@pytest.mark.parametrize("layout", LAYOUTS)
def test_plane_steps_leave_a_parallel_ray_at_once(layout):
    """With plane steps, the row of rays exactly parallel to the floor (n . d = 0) gets
    +inf for the floor's step: it leaves at once as the miss it is (the background),
    where sphere tracing steps 1e-3 at a time until max_steps. The rays below the row
    reach the floor in a step or two, as every layout agrees."""
    case = BY_NAME["parallel_floor"]
    scene = case.scene
    r = render_scene(scene, threads=2, stats=True, mode=layout, plane_steps=True)
    assert r.plan.plane_steps
    assert r.stats["exhausted"] == 0
    assert (r.steps[8] <= 2).all()
    assert np.array_equal(r.rgb[8], np.broadcast_to(_background(scene), r.rgb[8].shape))
    below = r.steps[9:]
    assert (below <= 2).all() and (r.rgb[9:].sum(axis=2) > 0).all()


@pytest.mark.parametrize("name", ["never_hit", "behind_camera", "no_objects"])
def test_misses_are_background_and_cheap(name):
    """Rays that meet nothing (the only objects are aside or behind the camera) leave
    in a few steps (t grows geometrically once d grows with t) and show the background."""
    case = BY_NAME[name]
    r = render(name, "ray")
    assert np.array_equal(r.rgb, np.broadcast_to(_background(case.scene), r.rgb.shape))
    assert r.stats["exhausted"] == 0
