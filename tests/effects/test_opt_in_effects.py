"""The opt-in effects: soft shadows (a light's ``softness``), the ambient term (the
``ambient`` setting) and ambient occlusion (a material's ``ao``). Each is compiled in
only where the scene asks: absent from the IR (no kernel) and from the runtime variant
(the SDFC_FX_* bits of the frame; tests/effects/test_runtime_variants.py checks what the
variants hold) of a scene that does not use it, present in one that does, and reported
by ``sdfc plan`` with the line that asked."""
from __future__ import annotations

import ctypes as C
import subprocess
import sys

import numpy as np
import pytest
from effect_scenes import CAMERA, MATTE, ball, ir_of, scene

from reference_sdf import scene_distance
from sdfc.api import render_scene
from sdfc.compiler import decider, pipeline
from sdfc.compiler.frame import frame_spec
from sdfc.compiler.occlusion import SAMPLES, WEIGHTS
from sdfc.language import SdfcError, parse_string
from sdfc.runtime import abi

SOFT_LIGHT = "light { position (5, 10, 5)  emission (4000, 4000, 4000)  softness 0.1 }\n"
DIM_SOFT = "light { position (-6, 8, 2)  emission (0, 0, 0)  softness 0.2 }\n"
AMBIENT = "render { width 48  height 36  ambient (0.3, 0.3, 0.3)  ao_radius 0.8 }\n"
OCCLUDED = "material { color (0.8, 0.3, 0.2)  ao 1 }"
CAMERA_ONLY = "camera { position (0, 2, 9)  look_at (0, 1, 0)  fov 50 }\n"


def text(*parts: str) -> str:
    return "".join(parts)


def soft_scene(softness: float = 0.1, extra: str = ""):
    light = SOFT_LIGHT.replace("softness 0.1", f"softness {softness}")
    return parse_string(text(CAMERA, light, extra, f"plane {{ normal (0, 1, 0)  {MATTE} }}\n", ball()), "soft.sdf")


def ambient_scene(ao: bool, lights: str = "", res: str = AMBIENT, floor_ao: bool = True):
    mat = OCCLUDED if ao else MATTE
    floor = OCCLUDED if ao and floor_ao else MATTE
    return parse_string(text(CAMERA_ONLY, res, lights, f"plane {{ normal (0, 1, 0)  {floor} }}\n", ball(mat)),
                        "ambient.sdf")


def flags(sc, **plan_fields) -> int:
    """The SDFC_FX_* mask the scene's frame asks the runtime for."""
    plan = decider.plan_layout(sc).with_(**plan_fields)
    return frame_spec(pipeline.compile_scene(sc, plan), 48, 36).effects


def render(sc, **kw):
    return render_scene(sc, threads=1, **kw)


# -- present only where asked -----------------------------------------------------------

def test_soft_shadow_kernel_only_with_a_soft_light():
    hard = ir_of(scene(ball()))
    assert "sdfc_soft_shadow" not in hard and "softness" not in hard and "pen." not in hard
    soft = ir_of(soft_scene())
    assert "sdfc_soft_shadow" in soft and "pen.next" in soft
    # the soft kernel traces every shadow ray: no hard one is built beside it
    assert 'define void @"sdfc_shadow"' not in soft and "define void @sdfc_shadow(" not in soft


def test_a_soft_light_that_casts_no_shadows_compiles_no_soft_kernel():
    sc = parse_string(text(CAMERA, "light { position (5, 10, 5)  emission (900, 900, 900)  shadows false  "
                           "softness 0.2 }\n", ball()), "s.sdf")
    assert any("softness does nothing" in w for w in sc.warnings)
    assert "sdfc_soft_shadow" not in ir_of(sc)
    assert not decider.plan_layout(sc).effects.soft


def test_occlusion_kernel_only_with_ambient_and_an_occluded_material():
    assert "sdfc_occlusion" not in ir_of(ambient_scene(ao=False))  # ambient alone: a flat term
    assert "sdfc_occlusion" in ir_of(ambient_scene(ao=True))
    no_ambient = ambient_scene(ao=True, res="render { width 48  height 36 }\n")
    assert "sdfc_occlusion" not in ir_of(no_ambient)  # ao with nothing to occlude


def test_the_generic_build_compiles_opt_in_effects_only_where_asked():
    assert "sdfc_soft_shadow" not in ir_of(scene(ball()), specialize=False)
    assert "sdfc_occlusion" not in ir_of(scene(ball()), specialize=False)
    assert "sdfc_soft_shadow" in ir_of(soft_scene(), specialize=False)
    assert "sdfc_occlusion" in ir_of(ambient_scene(ao=True), specialize=False)


@pytest.mark.parametrize("specialize", [True, False])
def test_runtime_variant_bits_follow_the_scene(specialize):
    opt_in = abi.FX_SOFT | abi.FX_AMBIENT | abi.FX_AO
    assert flags(scene(ball()), specialize=specialize) & opt_in == 0
    assert flags(soft_scene(), specialize=specialize) & opt_in == abi.FX_SOFT
    assert flags(ambient_scene(ao=False), specialize=specialize) & opt_in == abi.FX_AMBIENT
    assert flags(ambient_scene(ao=True), specialize=specialize) & opt_in == abi.FX_AMBIENT | abi.FX_AO


def test_plan_names_the_line_that_asked(tmp_path):
    path = tmp_path / "fx.sdf"
    path.write_text(text(CAMERA_ONLY, AMBIENT, SOFT_LIGHT, f"plane {{ normal (0, 1, 0)  {MATTE} }}\n", ball(OCCLUDED)))
    out = subprocess.run([sys.executable, "-m", "sdfc", "plan", str(path)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    soft = next(line for line in lines if "soft shadows" in line)
    assert soft.split()[0] == "on" and "fx.sdf:3" in soft and "softness 0.1" in soft
    amb = next(line for line in lines if line.split()[1:2] == ["ambient"])
    assert amb.split()[0] == "on" and "fx.sdf:2" in amb
    ao = next(line for line in lines if "ambient occlusion" in line)
    assert ao.split()[0] == "on" and "fx.sdf:5" in ao and "ao 1" in ao


# -- what they render ---------------------------------------------------------------------

def test_hard_lights_render_the_same_through_the_soft_kernel():
    """A soft light of emission 0 brings the soft kernel in; the hard light's shadow rays
    then go through it with softness 0 and must see exactly what sdfc_shadow sees."""
    hard_text = text(CAMERA, "light { position (5, 10, 5)  emission (4000, 4000, 4000) }\n",
                     f"plane {{ normal (0, 1, 0)  {MATTE} }}\n", ball())
    hard = parse_string(hard_text, "h.sdf")
    both = parse_string(hard_text + DIM_SOFT, "b.sdf")
    assert not decider.plan_layout(hard).effects.soft and decider.plan_layout(both).effects.soft
    a, b = render(hard).rgb, render(both).rgb
    assert np.array_equal(a, b)


def test_soft_shadows_only_darken_and_widen_with_softness():
    """Soft visibility is at most the hard one (a penumbra outside the hard shadow, the
    hard shadow kept), and a softer light darkens at least as much."""
    hard = render(scene(ball())).rgb
    images = [render(soft_scene(s)).rgb for s in (0.02, 0.1, 0.3)]
    for img in images:
        assert np.all(img <= hard + 1e-6)
    lum = [img.sum(axis=2) for img in images]
    assert np.all(lum[1] <= lum[0] + 1e-6) and np.all(lum[2] <= lum[1] + 1e-6)
    penumbra = (lum[2] < hard.sum(axis=2) - 0.02) & (lum[2] > 0.02)
    assert penumbra.sum() > 20  # pixels partly lit: a real penumbra, not a hard edge


@pytest.mark.parametrize("layout", ["scalar", "object", "mixed"])
def test_soft_shadows_agree_across_layouts(layout):
    sc = soft_scene(0.15)
    ref = render(sc, plan=decider.plan_layout(sc).with_(layout="ray")).rgb
    other = render(sc, plan=decider.plan_layout(sc).with_(layout=layout, object_min=1)).rgb
    assert np.array_equal(ref, other)


def test_ambient_alone_is_kd_color_ambient():
    """No lights, ambient 0.3, a matte floor of colour (0.8, 0.3, 0.2): every floor pixel
    is exactly colour * ambient (kd = 1), and occlusion is not compiled."""
    sc = ambient_scene(ao=False)
    rgb = render(sc).rgb
    floor = rgb[-1, 0]
    want = np.float32(0.3) * np.array([0.8, 0.3, 0.2], np.float32)
    assert np.allclose(floor, want, rtol=1e-6, atol=0)


def test_occlusion_darkens_only_near_other_surfaces():
    flat, occluded = render(ambient_scene(ao=False)).rgb, render(ambient_scene(ao=True)).rgb
    assert np.all(occluded <= flat + 1e-7)
    darker = flat.sum(axis=2) - occluded.sum(axis=2)
    assert darker.max() > 0.05  # the floor under the ball, the ball's underside
    # the open floor far from the ball (the bottom corners) is not occluded at all
    assert np.array_equal(flat[-3:, :4], occluded[-3:, :4])


@pytest.mark.parametrize("layout", ["scalar", "object", "mixed"])
def test_occlusion_agrees_across_layouts(layout):
    sc = ambient_scene(ao=True, lights=SOFT_LIGHT)
    ref = render(sc, plan=decider.plan_layout(sc).with_(layout="ray")).rgb
    other = render(sc, plan=decider.plan_layout(sc).with_(layout=layout, object_min=1)).rgb
    assert np.array_equal(ref, other)


def test_occlusion_kernel_matches_a_numpy_reference():
    sc = ambient_scene(ao=True)
    cs = pipeline.compile_scene(sc, decider.plan_layout(sc))
    fn = abi.NORMAL_FN(cs.address("sdfc_occlusion"))
    rng = np.random.default_rng(7)
    # points on the floor (normal +y) at all distances from the ball, and on the ball
    floor = np.column_stack([rng.uniform(-3, 3, 40), np.zeros(40), rng.uniform(-3, 3, 40)])
    dirs = rng.normal(size=(40, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    on_ball = np.array([0.0, 1.0, 0.0]) + dirs
    points = np.vstack([floor, on_ball, [[0.0, 0.0, 0.0]]])
    normals = np.vstack([np.tile([0.0, 1.0, 0.0], (40, 1)), dirs, [[0.0, 1.0, 0.0]]])
    n = len(points)
    cap = n + abi.MAX_WIDTH * 2
    cam = np.asarray(sc.camera.position)
    cols = {k: np.zeros(cap, np.float32) for k in ("px", "py", "pz", "nx", "ny", "nz", "occ")}
    rel = points - cam
    for i, k in enumerate(("px", "py", "pz")):
        cols[k][:n] = rel[:, i]
    for i, k in enumerate(("nx", "ny", "nz")):
        cols[k][:n] = normals[:, i]
    pts = abi.Points()
    pts.n = n
    for k, a in cols.items():
        setattr(pts, k, a.ctypes.data_as(C.POINTER(C.c_float)))
    fn(C.byref(pts))
    radius = sc.settings.ao_radius
    want = np.zeros(n)
    for k, w in enumerate(WEIGHTS):
        h = radius * (k + 1) / SAMPLES
        d = np.asarray(scene_distance(sc, points + h * normals), dtype=np.float64)
        want += w * np.maximum(h - d, 0.0) / h
    want = np.minimum(want / sum(WEIGHTS), 1.0)
    assert np.allclose(cols["occ"][:n], want, atol=2e-5)
    assert want[-1] == 1.0 and cols["occ"][n - 1] == 1.0  # where the ball touches the floor
    assert (want[:40] == 0.0).sum() > 5  # open floor far from the ball
    assert cols["occ"][:n].min() >= 0.0 and cols["occ"][:n].max() <= 1.0


# -- the language -----------------------------------------------------------------------

@pytest.mark.parametrize("src, message", [
    ("light { position (0, 5, 0)  emission (9, 9, 9)  softness -0.1 }", "softness must be between 0 and 1"),
    ("light { position (0, 5, 0)  emission (9, 9, 9)  softness 2 }", "softness must be between 0 and 1"),
    ("light { position (0, 5, 0)  emission (9, 9, 9)  softness 0.1 * time }", "'softness' cannot depend on 'time'"),
    ("sphere { radius 1  material { color (1, 1, 1)  ao 1.5 } }", "ao must be between 0 and 1"),
    ("sphere { radius 1  material { color (1, 1, 1)  ao time } }", "'ao' cannot depend on 'time'"),
    ("render { ambient (-1, 0, 0) }", "ambient components must be >= 0"),
    ("render { ao_radius 0 }", "ao_radius must be > 0"),
])
def test_bad_values_are_positioned_errors(src, message):
    with pytest.raises(SdfcError) as err:
        parse_string(CAMERA_ONLY + src + "\n", "bad.sdf")
    assert message in str(err.value)
    assert "bad.sdf:2:" in str(err.value)


def test_the_new_properties_round_trip_through_export():
    from sdfc.language import scene_difference, to_sdf

    sc = ambient_scene(ao=True, lights=SOFT_LIGHT)
    back = parse_string(to_sdf(sc), "back.sdf")
    assert scene_difference(sc, back) is None
    assert back.lights[0].softness == 0.1 and back.settings.ambient == (0.3, 0.3, 0.3)
    assert {m.ao for m in back.materials} == {1.0}
