"""Every normal method and sampling pattern reaches the image: no NaN, and a change."""
import numpy as np
import pytest

from accuracy_scenes import small_scene
from sdfc import accuracy as A
from sdfc.api import render_scene


# A coarse normal step, so the schemes' different truncation errors show in 8 bits.
BASE = {"width": 48, "height": 36, "samples": 2, "pattern": "grid", "normal_method": "central",
        "normal_epsilon": 0.02}


@pytest.fixture(scope="module")
def base():
    return render_scene(small_scene(**BASE), threads=2).rgb


@pytest.mark.parametrize("changes", [
    {"normal_method": "tetra"}, {"normal_method": "forward"},
    {"pattern": "rotated"}, {"pattern": "random"},
    {"samples": 1}, {"samples": 3, "pattern": "rotated"},
])
def test_setting_changes_the_image(base, changes):
    rgb = render_scene(small_scene(**{**BASE, **changes}), threads=2).rgb
    assert not np.isnan(rgb).any()
    e = A.image_error(rgb, base)
    assert e.max_abs > 1.0 / 255.0, f"{changes} left the image unchanged"
    assert e.psnr > 15.0, f"{changes} changed the image beyond recognition: {e}"


def test_every_knob_value_is_valid():
    """Every value a sweep tries is a setting the front end accepts."""
    from sdfc.language import apply_overrides

    scene = small_scene()
    for knob in A.KNOBS:
        for ch in knob.values + knob.short:
            apply_overrides(scene, ch)
