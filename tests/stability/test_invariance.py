"""Moving, scaling and turning a scene does not change its image (docs/numerics.md).

Translation: every kernel constant is camera-relative, subtracted in f64 before it is
rounded to f32 (compiler/objects.py, frame.py for the lights), so a scene 1e6 from
the origin renders as it does at the origin. Bound: no pixel off by more than 2/255.

Scale: ``hit_epsilon`` and ``shadow_epsilon`` are relative to t and stay; every setting
that is a length (``max_distance``, ``t_start``, ``shadow_t_start``, ``normal_epsilon``)
scales with the scene, and emission scales with its square so E / (4 pi d^2) is kept
(stability_cases.invariant_script). The scaled constants are not exact multiples of the
originals, so a silhouette or shadow-edge sample may flip: bound 0.5% of pixels off by
more than 2/255.

Rotation: the paper's degree factor 0.0174532925199 is applied in f64, so 360 degrees
is the identity, 180 maps the symmetric shapes onto themselves, and 1e6 degrees equals
280 (1e6 mod 360) up to 1e6 times the factor's own error, 4e-8 rad. Bound: no pixel off
by more than 2/255.
"""
import pytest

from sdfc.api import render_scene
from stability_cases import BY_NAME, render, share_off

SCALED_SHARE = 0.005


@pytest.mark.parametrize("name", ["translated_1e4", "translated_1e6"])
def test_translation_keeps_the_image(name):
    assert share_off(render(name).rgb, render("base").rgb) == 0.0


@pytest.mark.parametrize("name", ["scaled_1e-4", "scaled_1e4"])
def test_scale_with_its_lengths_keeps_the_image(name):
    assert share_off(render(name).rgb, render("base").rgb) <= SCALED_SHARE


def test_start_offsets_need_not_scale_up():
    """At 1e4 the default t_start and shadow_t_start are relatively tiny; the surface
    lift, not the start offset, keeps secondary rays off their surface."""
    scene = BY_NAME["scaled_1e4"].scene.with_settings(t_start=1e-5, shadow_t_start=1e-4)
    assert share_off(render_scene(scene, threads=2, mode="ray").rgb, render("base").rgb) <= SCALED_SHARE


def test_lengths_must_scale_down_with_the_scene():
    """At 1e-4 the default shadow_t_start and normal_epsilon (1e-4) are the size of the
    whole scene: shadows and normals are lost. The test states why those two scale."""
    scene = BY_NAME["scaled_1e-4"].scene.with_settings(shadow_t_start=1e-4, normal_epsilon=1e-4)
    assert share_off(render_scene(scene, threads=2, mode="ray").rgb, render("base").rgb) > 0.03


def test_max_distance_must_scale_up_with_the_scene():
    """At 1e4 a max_distance of 100 ends every ray long before the scene."""
    scene = BY_NAME["scaled_1e4"].scene.with_settings(max_distance=100.0)
    rgb = render_scene(scene, threads=2, mode="ray").rgb
    assert rgb.max() == 0.0


@pytest.mark.parametrize("turned, same", [
    ("rotated_360", "rotated_0"), ("rotated_180", "rotated_0"),
    ("rotated_-270", "rotated_90"), ("rotated_1e6", "rotated_280"),
])
def test_equal_rotations_render_alike(turned, same):
    assert share_off(render(turned).rgb, render(same).rgb) == 0.0
