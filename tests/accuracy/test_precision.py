"""f32 and f64 kernels agree on the paper scenes, and f64 kernels get their register widths.

The stated bound: at 64 x 48 with the scenes' own settings, an f64 render differs from
the f32 render by more than 1/255 in at most 5% of pixels, at 35 dB PSNR or better.
The pixels that differ are silhouettes and shadow edges where f32 rounding moves a hit
or an occlusion by one sample (measured worst case here: massive, 3.6%, 44.5 dB; at the
study's size see bench/results/accuracy.md).
"""
import pytest

from accuracy_scenes import PAPER, example
from sdfc import accuracy as A
from sdfc.api import render_scene
from sdfc.compiler.decider import RAY_WIDTH, plan_layout, vector_width

MAX_SHARE_OFF = 0.05
MIN_PSNR = 35.0


@pytest.mark.parametrize("name", PAPER)
def test_f64_agrees_with_f32(name):
    scene = example(name, width=64, height=48)
    f32 = render_scene(scene, threads=2)
    f64 = render_scene(scene.with_settings(precision="f64"), threads=2)
    assert f64.plan.precision == "f64" and f32.plan.precision == "f32"
    e = A.image_error(f64.rgb, f32.rgb)
    assert e.share_off <= MAX_SHARE_OFF and e.psnr >= MIN_PSNR, e


def test_f64_widths():
    """A register holds 4 doubles on avx2 (8 on avx512); the ray layout marches two
    registers' worth per loop in either precision, the mixed layout one."""
    scene = example("example_scene0")
    assert plan_layout(scene).layout == "ray"
    assert plan_layout(scene).width == RAY_WIDTH  # f32 ray layout: two ymm packets per loop
    assert plan_layout(scene.with_settings(precision="f64")).width == RAY_WIDTH // 2
    massive = example("massive_scene", precision="f64")
    plan = plan_layout(massive)
    if plan.layout != "ray":
        assert plan.width == 4
    assert vector_width("f64", "avx2") == 4
    assert vector_width("f64", "avx512") == 8
    assert vector_width("f32", "avx512") == 8
