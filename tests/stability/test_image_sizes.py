"""Packet tails and extreme fields of view: every pixel is traced, and traced right.

Widths 1, 7, 9 and 641 leave partial packets of 4, 8 and 16 rays at the end of a tile
row and of the image (padded lanes must neither leak into pixels nor drop real rays);
a 1x1 image is one ray in a packet of padding. fov 179 puts rays almost at right angles
to the view axis (tan(89.5) = 115), fov 0.01 makes neighbouring rays differ by 1e-6.
Each pixel is checked against the exact hit of its ray (stability_cases.analytic_hits):
background exactly where the ray misses, never where it hits, away from silhouettes.
"""
import numpy as np
import pytest

from stability_cases import BY_NAME, LAYOUTS, analytic_hits, render

SIZES = ["size_1x4", "size_7x5", "size_9x4", "size_641x3", "size_1x1"]


def _check_hits(name, layout):
    scene = BY_NAME[name].scene
    rgb = render(name, layout).rgb
    assert rgb.shape == (scene.settings.height, scene.settings.width, 3)
    bg = np.asarray(scene.settings.background, np.float32)
    shows_bg = (rgb == bg).all(axis=2)
    a = analytic_hits(scene)
    hit = a.obj >= 0
    assert not (shows_bg & hit & a.clear).any(), "a hit pixel shows the background"
    assert (shows_bg | ~(~hit & a.clear)).all(), "a missed pixel shows an object"
    return a


@pytest.mark.parametrize("layout", LAYOUTS)
@pytest.mark.parametrize("name", SIZES + ["fov_179", "fov_0.01"])
def test_every_pixel_traced(name, layout):
    _check_hits(name, layout)


def test_the_sizes_see_both_hits_and_misses():
    """The checks above mean something: the wide image holds both, the single pixel
    is a hit, and the narrow field of view is all sphere."""
    wide = analytic_hits(BY_NAME["size_641x3"].scene)
    assert (wide.obj >= 0).any() and (wide.obj < 0).any()
    assert (analytic_hits(BY_NAME["size_1x1"].scene).obj == 0).all()
    assert (analytic_hits(BY_NAME["fov_0.01"].scene).obj == 1).all()


def test_supersampled_tail_matches_its_layouts():
    """Nine pixels of 2x2 samples: 36 rays, a tail of 4 in a packet of 8."""
    ref = render("size_9x4_ss2", "scalar").rgb
    for layout in LAYOUTS:
        assert np.array_equal(render("size_9x4_ss2", layout).rgb, ref)
