"""One body for sdfc_march and sdfc_shadow (compiler/march.py ``mergeable``).

The two kernels' code is the same but for the threshold (hit_epsilon against
shadow_epsilon) and what the end of a packet stores, so the ray and scalar layouts emit
the march loop and the scene distance once, in ``sdfc_march.any``, which both kernels
call with their kind. What the merge must keep: each kind's every number (the merged
body selects, per kind, the very constants its kernel of its own had), so the image,
the step counts and every counter are those of the layouts that still build two
kernels; and it must stand aside where the kernels differ in more (a leave pass, soft
shadows only) or where the layout builds its own (object, mixed).
"""
import dataclasses

import numpy as np
import pytest

from graze_checks import kernel_body
from sdfc.api import render_scene
from sdfc.compiler import pipeline
from sdfc.language import parse_string

SCENE = """
material m { color (0.8, 0.7, 0.6) }
material shiny { color (0.9, 0.9, 0.9)  reflection 0.4 }
camera { position (0, 2.5, 9) look_at (0, 0.6, 0) fov 50 }
light { position (4, 8, 5) emission (900, 900, 900) }
plane { normal (0, 1, 0)  material m }
sphere { radius 0.8 position (-1.2, 0.8, 0) material shiny }
box { extents (0.6, 0.6, 0.6) position (1.2, 0.6, 0.3) rotation (0, 30, 0) material m }
torus { major 0.7  minor 0.2  position (0, 0.2, 1.8)  material m }
render { width 96  height 72  samples 2 }
"""


def scene_with(**settings):
    sc = parse_string(SCENE, "merged.sdf")
    return dataclasses.replace(sc, settings=dataclasses.replace(sc.settings, **settings)) if settings else sc


def ir_text(sc, layout: str) -> str:
    plan = pipeline.resolve_plan(pipeline.plan_for(sc, mode=layout), runnable=False)
    return pipeline.build_ir(sc, plan).text


def defines(text: str) -> list:
    return [line for line in text.splitlines() if line.startswith("define")]


@pytest.mark.parametrize("layout", ["ray", "scalar"])
def test_the_ray_layouts_compile_the_march_once(layout):
    text = ir_text(scene_with(), layout)
    names = [d.split("@")[1].split("(")[0].strip('"') for d in defines(text)]
    assert "sdfc_march.any" in names and "sdfc_march" in names and "sdfc_shadow" in names, names
    body = kernel_body(text, "sdfc_march.any")
    for entry, kind in (("sdfc_march", "0"), ("sdfc_shadow", "1")):
        own = text[text.index(f'@"{entry}"('):]
        own = own[:own.index("\n}\n")]
        # an entry is one call of the body with its kind, nothing of its own
        assert own.count("\n  ") == 2 and '@"sdfc_march.any"' in own and f"i1 {kind})" in own, own
    # the scene distance is in the module once: the torus' code in the body only (and
    # in the normal kernel, which has its own)
    outside = text.replace(body, "")
    assert "torus" in body and "torus" in kernel_body(text, "sdfc_normal")
    assert "torus" not in outside.replace(kernel_body(text, "sdfc_normal"), "")
    # both thresholds are in it, chosen by the kind
    assert body.count('%"is_shadow"') >= 3, "threshold, tmax and the end of a packet"


def test_the_merge_stands_aside_where_the_kernels_differ_more():
    # a leave pass per kind (rays born at t = 0): two kernels of their own
    text = ir_text(scene_with(t_start=0.0), "ray")
    assert "sdfc_march.any" not in text and '@"sdfc_shadow.leave"' in text
    # the object and mixed layouts build their own two kernels
    for layout in ("object", "mixed"):
        assert "sdfc_march.any" not in ir_text(scene_with(), layout), layout
    # no light casts shadows: no shadow kernel, so nothing to merge
    sc = scene_with()
    sc = dataclasses.replace(sc, lights=tuple(dataclasses.replace(li, shadows=False) for li in sc.lights))
    text = ir_text(sc, "ray")
    assert "sdfc_march.any" not in text and "sdfc_shadow" not in text


@pytest.mark.parametrize("eps", [(1e-5, 1e-4), (1e-4, 3e-3), (2e-3, 1e-5)])
def test_each_kind_keeps_its_own_numbers(eps):
    """Merged (ray, scalar) against two kernels of their own (object, mixed), with the
    two thresholds apart either way: the same image, steps and counters, bit for bit."""
    hit, shadow = eps
    sc = scene_with(hit_epsilon=hit, shadow_epsilon=shadow)
    runs = {lay: render_scene(sc, mode=lay, stats=True, threads=1) for lay in ("ray", "scalar", "object", "mixed")}
    ref = runs["object"]
    assert "sdfc_march.any" in ir_text(sc, "ray")
    for lay, r in runs.items():
        assert np.array_equal(r.rgb, ref.rgb), (lay, float(np.abs(r.rgb - ref.rgb).max()))
        assert np.array_equal(r.steps, ref.steps), lay
        for key in ("rays_shadow", "exhausted", "kind_steps"):
            assert r.stats[key] == ref.stats[key], (lay, key, r.stats[key], ref.stats[key])
