"""Secondary rays leave their surface, lights on and in surfaces, ties, the camera inside.

docs/numerics.md: "Shadow acne", "Mirror rays hitting their own origin", "A light on a
surface", "A light inside an object", "Coincident surfaces", "The camera inside an
object". Regions that must see a light are worked out exactly from the scene
(stability_cases.analytic_hits), with a margin around every shadow edge, silhouette and
terminator so that a sample a rounding could flip is never counted.
"""
import numpy as np
import pytest

from kernel_calls import Kernels
from sdfc.api import render_scene
from sdfc.compiler.pipeline import plan_for
from stability_cases import BY_NAME, analytic_hits, primary_rays, render, segment_clears, without_shadows

MARGIN = 0.03  # relative clearance from shadow edges and silhouettes
FACING = 0.005  # n . L above this (0.3 degrees): clear of the terminator and of the
#                 shadow_epsilon band (1e-4), where a grazing shadow ray may end on its surface


def _shadowed(scene, **settings):
    """(rgb with shadows, rgb without), both rendered in the ray layout."""
    scene = scene.with_settings(**settings) if settings else scene
    with_ = render_scene(scene, threads=2, mode="ray").rgb.sum(axis=2)
    without = render_scene(without_shadows(scene), threads=2, mode="ray").rgb.sum(axis=2)
    return with_, without


def _sees_light(scene, light_index: int = 0):
    """Pixels whose hit point certainly sees the light: facing it, and the segment to
    it clear of every sphere but the one the point lies on."""
    a = analytic_hits(scene, MARGIN)
    light = np.asarray(scene.lights[light_index].position)
    to_light = light - a.p
    facing = np.einsum("ijk,ijk->ij", a.n, to_light / np.linalg.norm(to_light, axis=2, keepdims=True)) > FACING
    region = (a.obj >= 0) & a.clear & facing
    for i, so in enumerate(scene.objects):
        if so.node.kind == "sphere":
            r = so.node.params[0]
            clear = segment_clears(a.p, np.broadcast_to(light, a.p.shape), so.node.transform.offset, r, MARGIN)
            region &= clear | (a.obj == i)
    return region


@pytest.mark.parametrize("shadow_t_start", [1e-4, 0.0])
@pytest.mark.parametrize("name", ["grazing_light", "grazing_light_overhead"])
def test_no_acne_where_the_light_is_seen(name, shadow_t_start):
    """A light 1 (0.5) degree above the horizon: no pixel that sees it is shadowed, even
    with shadow rays starting on the surface itself (shadow_t_start 0)."""
    scene = BY_NAME[name].scene
    region = _sees_light(scene)
    assert region.mean() > 0.5
    lit, unshadowed = _shadowed(scene, shadow_t_start=shadow_t_start)
    acne = region & (lit < unshadowed)
    assert acne.sum() == 0, f"{acne.mean():.2%} of the lit region is shadowed"


@pytest.mark.parametrize("t_start", [1e-5, 0.0])
@pytest.mark.parametrize("name", ["mirror_floor", "mirror_floor_overhead", "mirror_ball"])
def test_mirror_rays_never_hit_their_own_surface(name, t_start):
    """With no light, a hit pixel is reflection * background when its mirror ray
    escapes; a mirror ray that hits its own (convex) surface gives less."""
    scene = BY_NAME[name].scene.with_settings(t_start=t_start)
    rgb = render_scene(scene, threads=2, mode="ray").rgb
    bg = np.asarray(scene.settings.background, np.float32)
    sky = np.isclose(rgb, bg).all(axis=2)
    mirrored = np.isclose(rgb, 0.5 * bg).all(axis=2)
    assert mirrored.sum() > 20
    assert (sky | mirrored).all(), f"{(~(sky | mirrored)).sum()} pixels saw their own mirror"


def test_light_on_a_sphere_lights_what_sees_it():
    """The light sits on the ball's equator: the floor that sees it within 70 degrees of
    the ball's normal there is lit (the shadow ray ends short of the light, so the
    ball's own surface at the light does not count as an occluder)."""
    scene = BY_NAME["light_on_sphere"].scene
    a = analytic_hits(scene, MARGIN)
    light = np.asarray(scene.lights[0].position)
    away = a.p - light
    cos = away[..., 0] / np.linalg.norm(away, axis=2)  # the ball's normal at the light is +x
    region = (a.obj == 1) & a.clear & (cos > np.cos(np.radians(70)))
    assert region.sum() > 50
    lit, unshadowed = _shadowed(scene)
    assert (unshadowed[region] > 0).all()
    assert (lit[region] == unshadowed[region]).all()


def test_light_on_the_floor_lights_the_ball_above_it():
    scene = BY_NAME["light_on_floor"].scene
    region = _sees_light(scene) & (analytic_hits(scene, MARGIN).obj == 0)
    assert region.sum() > 20
    lit, unshadowed = _shadowed(scene)
    assert (lit[region] > 0).all() and (lit[region] == unshadowed[region]).all()


def test_light_at_a_hit_point_gives_no_light():
    """The first hit is the light's own position (distance 0): no NaN, no light."""
    rgb = render("light_at_hit_point").rgb
    assert np.isfinite(rgb).all() and rgb.max() == 0.0


def test_light_inside_an_object_lights_nothing():
    """Every shadow ray towards a light inside a closed object ends inside it."""
    assert render("light_inside_object").rgb.max() == 0.0


def test_coincident_surfaces_go_to_the_first_in_kind_order():
    """Two equal spheres, and a box whose top is the floor: at every tie the first
    object in kind order (plane, sphere, ...), then in file order, is the hit."""
    scene = BY_NAME["coincident"].scene
    kinds = [o.kind for o in scene.objects]
    box, first, second = kinds.index("box"), 2, 3
    assert kinds[first] == kinds[second] == "sphere"
    k = Kernels(scene, plan_for(scene, mode="ray"))
    d = primary_rays(scene).reshape(-1, 3)
    m = k.march(np.tile(scene.camera.position, (len(d), 1)), d, 1e-5, 100.0)
    seen = set(m["obj"].tolist())
    assert first in seen and 0 in seen
    assert second not in seen and box not in seen


@pytest.mark.parametrize("name, index", [("inside_sphere", 0), ("inside_box", 0),
                                         ("centre_of_sphere", 0), ("centre_of_box", 0)])
def test_camera_inside_an_object_sees_it_at_t_start(name, index):
    """A ray starting inside a solid meets the hit test (negative distance) at once."""
    scene = BY_NAME[name].scene
    s = scene.settings
    k = Kernels(scene, plan_for(scene, mode="ray"))
    d = primary_rays(scene).reshape(-1, 3)
    m = k.march(np.tile(scene.camera.position, (len(d), 1)), d, s.t_start, s.max_distance)
    assert (m["obj"] == index).all()
    assert (m["t"] == np.float32(s.t_start)).all()
    assert (render(name).steps == 1).all()
