"""Every hard case, every layout: a finite image, the same image, and f64 close to f32.

docs/numerics.md, "What every case must satisfy". The layouts share one march loop and
distances that agree bit for bit (compiler/march.py, emit_object.py), so their
images must be identical, not merely close; so must renders on 1 and 2 threads (tiles
are independent). f64 kernels may differ from f32 ones where rounding moves a hit or a
shadow edge by a sample: each case states the share of pixels allowed to move.
"""
import numpy as np
import pytest

from sdfc.api import render_scene
from sdfc.compiler import jit
from stability_cases import BY_NAME, CASES, LAYOUTS, _scene, render, share_off

NAMES = [c.name for c in CASES]


@pytest.mark.parametrize("layout", LAYOUTS)
@pytest.mark.parametrize("name", NAMES)
def test_finite_in_every_layout(name, layout):
    rgb = render(name, layout).rgb
    assert rgb.dtype == np.float32
    bad = ~np.isfinite(rgb)
    assert not bad.any(), f"{bad.any(axis=2).sum()} pixels are NaN or infinite"


@pytest.mark.parametrize("name", NAMES)
def test_finite_in_f64(name):
    r = render(name, "ray", "f64")
    assert r.plan.precision == "f64"
    assert np.isfinite(r.rgb).all()


@pytest.mark.parametrize("layout", [m for m in LAYOUTS if m != "ray"])
@pytest.mark.parametrize("name", NAMES)
def test_layouts_render_the_same_image(name, layout):
    ray, other = render(name, "ray"), render(name, layout)
    assert np.array_equal(other.rgb, ray.rgb), f"max difference {np.abs(other.rgb - ray.rgb).max()}"
    assert other.stats["exhausted"] == ray.stats["exhausted"]
    assert np.array_equal(other.steps, ray.steps)


@pytest.mark.parametrize("name", NAMES)
def test_skip_origin_moves_only_threshold_pixels(name):
    """The ray layout's mirror and shadow rays skip their own convex object (on by
    default): every hard case stays finite and within the f64 bound of pixels moved of
    the build without it, and takes no more steps."""
    on, off = render(name, "ray"), render(name, "ray", skip_origin=False)
    assert on.plan.skip_origin and not off.plan.skip_origin
    share = share_off(on.rgb, off.rgb)
    assert share <= max(0.01, BY_NAME[name].f64_share), f"{share:.2%} of pixels moved"
    assert on.stats["steps"] <= off.stats["steps"]


@pytest.mark.parametrize("name", NAMES)
def test_segments_move_only_threshold_pixels(name):
    """Segment culling (on by default, every layout): every hard case stays within the
    f64 bound of pixels moved of the build without it, and takes no more steps (but
    for a few in a thousand: larger steps can land where the next ones are shorter, as
    on soft_grazing_light's floor, 0.04% more)."""
    on, off = render(name, "ray", plane_steps=False), render(name, "ray", segments=False)
    assert on.plan.segments is BY_NAME[name].segments and not off.plan.segments
    share = share_off(on.rgb, off.rgb)
    assert share <= max(0.01, BY_NAME[name].f64_share), f"{share:.2%} of pixels moved"
    assert on.stats["steps"] <= 1.002 * off.stats["steps"]


@pytest.mark.parametrize("name", NAMES)
def test_plane_steps_move_only_threshold_pixels(name):
    """Plane steps (on by default with segment culling where a scene has a plane): every
    hard case stays within the f64 bound of pixels moved of the build without them, and
    its primary rays take no more steps. (Secondary rays can take more: a hit point now
    lies on its plane, not up to a hit threshold above it, so a soft shadow ray leaving a
    floor at a grazing angle starts nearer to it: soft_grazing_light's shadow rays 1.04x.)"""
    on, off = render(name, "ray"), render(name, "ray", plane_steps=False)
    assert not off.plan.plane_steps
    if not on.plan.plane_steps:
        assert np.array_equal(on.rgb, off.rgb)
        return
    share = share_off(on.rgb, off.rgb)
    assert share <= max(0.01, BY_NAME[name].f64_share), f"{share:.2%} of pixels moved"
    assert on.stats["kind_steps"][0] <= off.stats["kind_steps"][0]


@pytest.mark.parametrize("name", NAMES)
def test_one_and_two_threads_agree(name):
    one, two = render(name, "ray", threads=1), render(name, "ray", threads=2)
    assert np.array_equal(one.rgb, two.rgb)
    assert one.stats["steps"] == two.stats["steps"]


@pytest.mark.skipif(not jit.host_has("avx512"), reason="this host has no AVX-512")
@pytest.mark.parametrize("layout", ["ray", "mixed"])
@pytest.mark.parametrize("name", NAMES)
def test_avx512_renders_the_avx2_image(name, layout):
    """The decider's avx512 builds (16 rays in one zmm) run the same IEEE operations
    lane by lane as the avx2 ones (two ymm packets): the same image, bit for bit, and the
    same steps."""
    scene = _scene(name)
    a2 = render_scene(scene, threads=2, stats=True, mode=layout, target="avx2")
    a5 = render_scene(scene, threads=2, stats=True, mode=layout, target="avx512")
    assert (a5.plan.target, a5.plan.width) == ("avx512", 16)
    assert np.array_equal(a5.rgb, a2.rgb), f"max difference {np.abs(a5.rgb - a2.rgb).max()}"
    assert np.array_equal(a5.steps, a2.steps)


@pytest.mark.parametrize("case", CASES, ids=NAMES)
def test_f64_agrees_with_f32(case):
    f32, f64 = render(case.name, "ray"), render(case.name, "ray", "f64")
    share = share_off(f32.rgb, f64.rgb)
    assert share <= case.f64_share, f"{share:.2%} of pixels moved, bound {case.f64_share:.2%}"
