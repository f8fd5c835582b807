"""Specialization changes the code, never the image: the specialized and the generic
build (specialize=False: every effect compiled in, object constants read from data)
render bit-identical float images."""
from __future__ import annotations

import numpy as np
import pytest
from effect_scenes import MATTE, SHINY, scene
from paths import seed_scene

from sdfc.api import render_scene
from sdfc.compiler.layouts import NAMES as LAYOUT_NAMES
from sdfc.language import load

PAPER = ["easy_scene", "vec_box_scene", "room_scene", "sphere_scene_no_reflections",
         "example_scene0_no_reflections"]


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and np.array_equal(a.view(np.uint32), b.view(np.uint32))


def assert_unchanged(sc, **options):
    # segment culling off: a generic build's bounds are data, so it has none
    # (compiler/codegen.has_segments), and the specialized build's hits move within the
    # hit threshold with it (tests/compiler/test_segments.py)
    special = render_scene(sc, specialize=True, segments=False, **options)
    generic = render_scene(sc, specialize=False, segments=False, **options)
    assert special.plan.specialize and not generic.plan.specialize
    assert same_bits(special.rgb, generic.rgb), float(np.abs(special.rgb - generic.rgb).max())
    return special, generic


@pytest.mark.parametrize("name", PAPER)
def test_paper_scenes_render_the_same_both_ways(name):
    assert_unchanged(load(str(seed_scene(name)), width=64, height=48))


SHOWCASE = (
    "light { position (-6, 8, 4)  emission (2500, 2000, 1500)  shadows false }\n"
    f"box {{ extents (0.6, 0.6, 0.6)  position (-2, 0.6, 0)  rotation (0, 35, 10)  {SHINY} }}\n"
    f"box {{ extents (0.5, 0.5, 0.5)  position (2, 0.5, 0)  {MATTE} }}\n"
    f"group {{ translate (0, 0.6, -1)  scale 0.7\n"
    f"  subtract {{ {MATTE}  box {{ extents (1, 1, 1) }}  sphere {{ radius 1.25 }} }} }}\n"
    f"smooth_union {{ radius 0.3  {SHINY}\n"
    f"  sphere {{ radius 0.5  position (0, 1.8, 1) }}  torus {{ major 0.6  minor 0.15  position (0, 1.4, 1) }} }}\n"
    f"boxframe {{ extents (0.4, 0.4, 0.4)  thickness 0.05  position (1, 0.4, 1.5)  rotation (20, 0, 0)  {MATTE} }}\n"
)


def test_an_sdf_scene_with_a_shadowless_light_renders_the_same_both_ways():
    special, generic = assert_unchanged(scene(SHOWCASE), stats=True)
    assert special.plan.effects.shadow_lights == (True, False)
    for counter in ("rays_shadow", "rays_reflection", "rays_primary"):
        assert special.stats[counter] == generic.stats[counter], counter


def test_a_scene_without_any_runtime_effect_renders_the_same_both_ways():
    sc = scene(f"sphere {{ radius 1  position (0, 1, 0)  {MATTE} }}\n", shadows=False)
    special, _ = assert_unchanged(sc)
    assert special.plan.effects.runtime_flags == 0


@pytest.mark.parametrize("layout", sorted(LAYOUT_NAMES))
def test_every_layout_renders_the_same_both_ways(layout):
    assert_unchanged(scene(SHOWCASE).with_settings(width=32, height=24), mode=layout)


def test_f64_kernels_render_the_same_both_ways():
    assert_unchanged(scene(SHOWCASE).with_settings(width=32, height=24, precision="f64"))
