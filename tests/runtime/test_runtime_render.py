"""The C runtime end to end, with the scalar easy_scene kernels of c_kernels.c: the
paper's reference images, bit-identical output for any thread count and tile size,
image tails, effect variants, statistics and the order of primary rays."""
from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest

from sdfc.runtime import abi
from sdfc.runtime.library import FrameSpec, to_rgb8


def image_error(a: np.ndarray, b: np.ndarray) -> dict:
    """The seed check's metrics on the 0-255 scale."""
    d = np.abs(a.astype(np.int32) - b.astype(np.int32))
    mse = float(np.mean(d.astype(np.float64) ** 2))
    return {
        "psnr": math.inf if mse == 0 else 10.0 * math.log10(255.0 ** 2 / mse),
        "bad": float(np.mean(d.max(axis=2) > 8)),
        "mean": float(d.mean()),
    }


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and np.array_equal(a.view(np.uint32), b.view(np.uint32))


@pytest.mark.parametrize("name", ["easy_scene", "easy_scene_no_reflections"])
def test_matches_the_paper_reference(runtime, paper_frame, reference_rgb8, name):
    spec = paper_frame(name)
    expect_fx = abi.FX_SHADOWS | (abi.FX_SPECULAR | abi.FX_REFLECT if name == "easy_scene" else 0)
    assert spec.effects == expect_fx
    result = runtime.render(spec)
    err = image_error(to_rgb8(result.rgb), reference_rgb8(name))
    assert err["psnr"] >= 38.0, err
    assert err["bad"] <= 0.01, err
    assert err["mean"] <= 0.5, err


def test_image_is_bit_identical_for_any_threads_and_tiles(runtime, paper_frame):
    spec = paper_frame("easy_scene", width=203, height=117)  # edge tiles on both axes
    base = runtime.render(spec, threads=1).rgb
    for threads, tile in [(2, 16), (2, 8), (1, 12), (3, 5)]:
        spec.tile = tile
        assert same_bits(runtime.render(spec, threads=threads).rgb, base), (threads, tile)


@pytest.mark.parametrize("size", [(1, 6), (7, 5), (9, 9), (1, 1), (33, 1)])
def test_image_tails_render_without_nan(runtime, paper_frame, size):
    w, h = size
    spec = paper_frame("easy_scene", width=w, height=h, tile=8)
    result = runtime.render(spec, threads=2)
    assert result.rgb.shape == (h, w, 3) and result.rgb.dtype == np.float32
    assert np.isfinite(result.rgb).all()
    assert result.stats["rays_primary"] == w * h * 4
    assert same_bits(runtime.render(spec, threads=1).rgb, result.rgb)


def test_variants_agree_where_the_scene_does_not_use_the_effect(runtime, paper_frame):
    spec = paper_frame("easy_scene_no_reflections", width=96, height=72)  # every ks is 0
    lean = runtime.render(spec, threads=1)
    for effects in (abi.FX_SHADOWS | abi.FX_SPECULAR, abi.FX_SHADOWS | abi.FX_REFLECT, 7):
        spec.effects = effects
        full = runtime.render(spec, threads=1)
        assert same_bits(full.rgb, lean.rgb), effects
        assert full.stats["rays_reflection"] == 0


def test_reflections_follow_effects_and_depth(runtime, paper_frame):
    spec = paper_frame("easy_scene", width=96, height=72)
    color, _, _, ns = spec.materials[0]
    spec.materials[0] = (color, 0.5, 0.5, ns)  # a mirror floor: sphere and floor see each other
    with_mirror = runtime.render(spec).stats["rays_reflection"]
    assert with_mirror > 0
    spec.reflection_depth = 1
    one_bounce = runtime.render(spec).stats["rays_reflection"]
    assert 0 < one_bounce < with_mirror
    spec.reflection_depth = 0
    assert runtime.render(spec).stats["rays_reflection"] == 0
    spec.reflection_depth = 3
    spec.effects &= ~abi.FX_REFLECT
    assert runtime.render(spec).stats["rays_reflection"] == 0


def test_shadowless_variant_needs_no_shadow_kernel(runtime, paper_frame):
    spec = paper_frame("easy_scene_no_reflections", width=96, height=72)
    shadowed = runtime.render(spec)
    assert shadowed.stats["rays_shadow"] > 0
    spec.effects, spec.shadow = 0, 0
    lit = runtime.render(spec)
    assert lit.stats["rays_shadow"] == 0
    assert np.all(lit.rgb >= shadowed.rgb) and np.any(lit.rgb > shadowed.rgb)
    # A light that casts no shadows needs no shadow kernel either, even with FX_SHADOWS.
    spec.effects = abi.FX_SHADOWS
    spec.lights = [(p, e, False) for p, e, _ in spec.lights]
    assert same_bits(runtime.render(spec).rgb, lit.rgb)


def test_misses_show_the_background(runtime, paper_frame):
    spec = paper_frame("easy_scene", width=64, height=48, background=(0.25, 0.5, 2.0))
    rgb = runtime.render(spec).rgb
    assert np.array_equal(rgb[0], np.tile(np.float32([0.25, 0.5, 2.0]), (64, 1)))


def test_stats_and_collect(runtime, paper_frame):
    spec = paper_frame("easy_scene", width=80, height=60, effects=0, shadow=0)
    result = runtime.render(spec, threads=2, collect=True)
    st = result.stats
    assert len(st["lanes"]) == abi.MAX_WIDTH + 1
    assert st["rays_primary"] == 80 * 60 * 4
    assert st["rays_shadow"] == st["rays_reflection"] == 0
    assert st["packet_iters"] == sum(st["lanes"]) > 0
    # Only primary rays were marched, so the per-pixel steps add up to the kernel's total.
    assert result.steps.dtype == np.uint32 and result.steps.shape == (60, 80)
    assert int(result.steps.sum(dtype=np.uint64)) == st["steps"]
    assert result.lowlane.dtype == bool and result.lowlane.any() and not result.lowlane.all()
    assert runtime.render(spec, threads=1, collect=True).steps.tolist() == result.steps.tolist()
    plain = runtime.render(spec)
    assert plain.steps is None and plain.lowlane is None


def test_primary_rays_come_in_compact_blocks(runtime, paper_frame, kernels):
    """Every aligned group of 8 primary rays is a 4x2 block of the sample grid, every
    group of 16 a 4x4 block (2x2 samples: 2x1 and 2x2 pixels); arrays are 64-byte aligned."""
    recorded_n = ctypes.c_int.in_dll(kernels.lib, "recorded_n")
    recorded_n.value = -1
    spec = paper_frame("easy_scene", width=16, height=16, tile=16, march=kernels.march_record)
    runtime.render(spec, threads=1)
    n = recorded_n.value
    assert n == 16 * 16 * 4
    assert ctypes.c_int.in_dll(kernels.lib, "recorded_aligned").value == 1
    d = [np.ctypeslib.as_array((ctypes.c_float * 4096).in_dll(kernels.lib, f"recorded_d{c}"))[:n]
         for c in "xyz"]
    # Invert the camera (identity rotation): x = dx / -dz, then u = (x + ra) / sx.
    angle = spec.tan_half_fov
    u = np.rint((d[0] / -d[2] + angle) / (2 * angle / 32)).astype(int)
    v = np.rint((angle - d[1] / -d[2]) / (2 * angle / 32)).astype(int)
    assert sorted(zip(u, v)) == [(a, b) for a in range(32) for b in range(32)]
    for group, (gw, gh) in [(8, (4, 2)), (16, (4, 4))]:
        for start in range(0, n, group):
            uu, vv = u[start:start + group], v[start:start + group]
            assert uu.max() - uu.min() + 1 == gw and vv.max() - vv.min() + 1 == gh, start


def test_c_runtime_rejects_a_bad_frame(runtime):
    frame = abi.Frame(width=4, height=4, samples=1, n_samples=1)
    u = (ctypes.c_float * 1)(0.0)
    frame.sample_u = frame.sample_v = ctypes.cast(u, ctypes.POINTER(ctypes.c_float))
    rgb = np.zeros(4 * 4 * 3, np.float32)
    status = runtime.lib.sdfc_render(
        ctypes.byref(frame), 1, rgb.ctypes.data_as(ctypes.POINTER(ctypes.c_float)), None, None, None
    )
    assert status == -2  # no march / normal kernel


def test_c_runtime_rejects_a_frame_of_no_known_precision(runtime, kernels):
    """sdfc_frame.precision (ABI 3) picks the runtime's float or double instantiation;
    anything else is an invalid frame, not a guess."""
    frame = abi.Frame(width=4, height=4, samples=1, n_samples=1, precision=2)
    u = (ctypes.c_float * 1)(0.0)
    frame.sample_u = frame.sample_v = ctypes.cast(u, ctypes.POINTER(ctypes.c_float))
    frame.march, frame.normal = kernels.march, kernels.normal
    rgb = np.zeros(4 * 4 * 3, np.float32)
    out = rgb.ctypes.data_as(ctypes.POINTER(ctypes.c_float))
    assert runtime.lib.sdfc_render(ctypes.byref(frame), 1, out, None, None, None) == -2
    frame.precision = abi.PRECISION_F32
    assert runtime.lib.sdfc_render(ctypes.byref(frame), 1, out, None, None, None) == 0


def test_spec_is_checked_before_calling_c(runtime, kernels):
    ok = dict(width=4, height=4, camera=[1, 0, 0, 0, 1, 0, 0, 0, 1], tan_half_fov=0.5,
              materials=[((1, 1, 1), 1.0, 0.0, 1.0)], march=kernels.march, normal=kernels.normal,
              lights=[((0, 5, 0), (1, 1, 1), True)], effects=0)
    runtime.render(FrameSpec(**ok))
    for bad in ({"width": 0}, {"camera": [1, 0, 0]}, {"sample_u": [0.0]}, {"march": 0},
                {"effects": abi.FX_SHADOWS}, {"precision": "f16"}):
        with pytest.raises(ValueError):
            runtime.render(FrameSpec(**{**ok, **bad}))


def test_many_shadowing_lights_span_several_shadow_batches(runtime, paper_frame):
    """Nine copies of the light at a ninth of its power: more lights than one shadow batch
    holds (4), the same picture up to rounding, nine times the shadow rays."""
    spec = paper_frame("easy_scene", width=64, height=48)
    one = runtime.render(spec, threads=1)
    (pos, emission, _), = spec.lights
    spec.lights = [(pos, tuple(e / 9.0 for e in emission), True)] * 9
    nine = runtime.render(spec, threads=1)
    assert nine.stats["rays_shadow"] == 9 * one.stats["rays_shadow"]
    np.testing.assert_allclose(nine.rgb, one.rgb, rtol=1e-4, atol=1e-6)
    spec.tile = 7
    assert same_bits(runtime.render(spec, threads=2).rgb, nine.rgb)


def test_regions_assemble_into_the_whole_frame_bit_for_bit(runtime, paper_frame):
    """sdfc_render_region: bands and rectangles whose edges fall on and off tile edges,
    with the collect outputs, equal the whole frame's pixels exactly."""
    spec = paper_frame("easy_scene", width=203, height=117, tile=8)
    whole = runtime.render(spec, threads=2, collect=True)
    for rows in ([0, 32, 64, 96, 117], [0, 13, 50, 51, 117]):  # 8-aligned bands, then not
        bands = [runtime.render(spec, threads=1, collect=True, region=(0, a, 203, b - a))
                 for a, b in zip(rows, rows[1:])]
        assert same_bits(np.concatenate([b.rgb for b in bands]), whole.rgb), rows
        assert np.array_equal(np.concatenate([b.steps for b in bands]), whole.steps)
        assert sum(b.stats["rays_primary"] for b in bands) == whole.stats["rays_primary"]
    x0, y0, w, h = 37, 21, 45, 9
    aovs = ("depth", "normal", "object")
    full = runtime.render(spec, threads=1, aov=aovs)
    part = runtime.render(spec, threads=2, region=(x0, y0, w, h), aov=aovs)
    assert part.rgb.shape == (h, w, 3)
    assert same_bits(part.rgb, np.ascontiguousarray(whole.rgb[y0:y0 + h, x0:x0 + w]))
    for name in aovs:
        assert np.array_equal(part.aov[name], full.aov[name][y0:y0 + h, x0:x0 + w]), name


@pytest.mark.parametrize("region", [(0, 0, 0, 5), (-1, 0, 4, 4), (200, 0, 4, 4), (0, 110, 8, 8)])
def test_a_region_outside_the_frame_is_refused(runtime, paper_frame, region):
    spec = paper_frame("easy_scene", width=203, height=117)
    with pytest.raises(ValueError, match="not inside"):
        runtime.render(spec, region=region)
