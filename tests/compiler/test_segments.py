"""Plan.segments (issue 16): before a march, each ray's segment o + [0, tmax] d is tested
against every code object's bound (ball or plane), and the objects it cannot come near
are left out of that ray's distance (compiler/segments.py).

- Conservative: on random scenes and rays aimed at and beside the objects, the march and
  shadow kernels with it hit what they hit without it; where they differ the ray grazes
  a surface within the hit threshold (checked against plain numpy distances), and t
  moves within the threshold.
- Per ray, not per packet: every layout renders the same image with it (the layout
  agreement tests run with it on by default; here the four layouts on a scene with
  packs, lone objects and a plane).
- The counters: example_scene0's evaluations per step fall by more than half, and no
  kind of ray takes more steps; the IR has the tests and the soft-shadow kernel has none.
"""
from __future__ import annotations

import numpy as np
import pytest

from graze_checks import assert_only_grazes_move, kernel_body, scatter_text, shadow_rays
from kernels import Marcher
from paths import seed_reference, seed_scene
from sdfc import api, load
from sdfc.compiler import codegen, decider, pipeline
from sdfc.image_io import read_image, to_8bit
from sdfc.language import parse_string

LAYOUTS = ("scalar", "object", "ray", "mixed")


def _scene_text(rng, n: int) -> str:
    return scatter_text(rng, n)


def _rays(scene, rng, n: int):
    """Rays from the camera towards each object's centre, its ball's rim and nearby, and
    at random: hits, grazes and clear misses."""
    cam = np.asarray(scene.camera.position, np.float64)
    targets = []
    for obj in scene.objects:
        node = obj.node
        if node.kind == "plane":
            continue
        c = np.asarray(node.transform.offset)
        r = node.params[0] if node.kind == "sphere" else float(np.linalg.norm(node.params))
        u = rng.normal(size=(n, 3))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        targets.append(c + u * r * rng.uniform(0.5, 1.3, size=(n, 1)))
    targets.append(rng.uniform([-8, -1, -8], [8, 5, 4], size=(n, 3)))
    t = np.concatenate(targets)
    d = t - cam
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return np.repeat(cam[None], len(d), 0), d


@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize("shadow", [False, True])
def test_culling_never_drops_an_object_a_ray_meets(seed, shadow):
    rng = np.random.default_rng(seed)
    scene = parse_string(_scene_text(rng, 9), f"random{seed}.sdf")
    o, d = _rays(scene, rng, 40)
    if shadow:  # from points just above the floor and in the air towards the light
        o, d, tmax = shadow_rays(rng)
    else:
        tmax = np.full(len(o), 100.0)
    t0 = 1e-4 if shadow else 1e-5
    plan = decider.plan_layout(scene, layout="ray", segments=False).with_(stats=True)
    off = Marcher(scene, plan)(o, d, t0, tmax, shadow=shadow)
    on = Marcher(scene, plan.with_(segments=True))(o, d, t0, tmax, shadow=shadow)
    assert (off["obj"] >= 0).mean() > (0.05 if shadow else 0.2)
    assert_only_grazes_move(scene, off, on, o, d, tmax, shadow, share=0.01)
    assert on["steps"].sum() <= off["steps"].sum()


PACKED = """
render { width 48  height 36  samples 1 }
camera { position (0, 3, 9)  look_at (0, 0.5, 0)  fov 50 }
light { position (2, 8, 5)  emission (3000, 3000, 3000) }
material m { color (0.8, 0.7, 0.6)  reflection 0.4 }
plane { normal (0, 1, 0)  material m }
""" + "".join(f"sphere {{ radius 0.4  position ({x}, 0.4, {z})  material m }}\n"
              for x in (-2, -1, 0, 1, 2) for z in (-1, 1)) + """
box { extents (0.3, 0.6, 0.3)  position (3, 0.6, 0)  rotation (0, 30, 0)  material m }
torus { major 0.6  minor 0.2  position (-3, 0.2, 0)  material m }
"""


def test_every_layout_renders_the_same_image_with_it():
    """Packs (the ten spheres), lone objects (box, torus) and the plane: the object
    layout's per-ray tests are the ray layout's, so the images agree bit for bit."""
    scene = parse_string(PACKED, "packed.sdf")
    renders = {m: api.render_scene(scene, mode=m, threads=1, stats=True) for m in LAYOUTS}
    for m, r in renders.items():
        assert codegen.has_segments(r.plan), m
    ray = renders["ray"]
    for m in ("scalar", "object", "mixed"):
        assert np.array_equal(renders[m].rgb, ray.rgb), m
        assert np.array_equal(renders[m].steps, ray.steps), m
    off = api.render_scene(scene, mode="ray", threads=1, stats=True, segments=False)
    assert ray.stats["evals"] < off.stats["evals"]


def test_example_scene0_evaluates_less_than_half_with_it():
    scene = load(str(seed_scene("example_scene0")), width=80, height=60)
    on = api.render_scene(scene, threads=1, stats=True)
    off = api.render_scene(scene, threads=1, stats=True, segments=False)
    assert on.plan.segments and not off.plan.segments
    assert on.stats["evals"] < 0.5 * off.stats["evals"]
    for kind in range(3):  # primary, shadow, reflection
        assert on.stats["kind_steps"][kind] <= off.stats["kind_steps"][kind], kind
    assert abs(on.stats["rays_shadow"] - off.stats["rays_shadow"]) <= 0.001 * off.stats["rays_shadow"]


def _psnr(a, b):
    mse = float(((a.astype(np.float64) - b.astype(np.float64)) ** 2).mean())
    return float("inf") if mse == 0 else 10 * np.log10(255.0 ** 2 / mse)


@pytest.mark.parametrize("name", ["example_scene0", "room_scene", "vec_box_scene"])
def test_images_stay_within_the_hit_threshold(name):
    """Hits move within the threshold: mostly one-level flips of 8-bit values (room_scene:
    26k of its 30k changed pixels), and larger changes only on the floor's horizon, where
    grazing rays stop anywhere in the threshold band and the paper's own image disagrees
    with the build without culling as much (example_scene0: 0.05% of pixels move by more
    than 8 levels; 47.9 dB against the reference, 49.3 dB without)."""
    scene = load(str(seed_scene(name)))
    on = to_8bit(api.render_scene(scene, threads=2).rgb)
    off = to_8bit(api.render_scene(scene, threads=2, segments=False).rgb)
    ref = read_image(str(seed_reference(name)))
    assert _psnr(on, off) > 45.0
    assert (np.abs(on.astype(int) - off).max(axis=2) > 8).mean() < 0.003
    assert _psnr(on, ref) >= min(_psnr(off, ref) - 2.0, 45.0)


def test_the_kernels_test_segments_and_the_soft_shadow_does_not():
    soft = PACKED.replace("emission (3000, 3000, 3000)", "emission (3000, 3000, 3000)  softness 0.2")
    for text_in, kernels in ((PACKED, ("sdfc_march", "sdfc_shadow")), (soft, ("sdfc_march", "sdfc_soft_shadow"))):
        scene = parse_string(text_in, "k.sdf")
        for layout in LAYOUTS:
            plan = pipeline.resolve_plan(pipeline.plan_for(scene, mode=layout), runnable=False)
            text = pipeline.build_ir(scene, plan).text
            for k in kernels:
                has = "seg.keep" in kernel_body(text, k)
                assert has is (k != "sdfc_soft_shadow"), (layout, k)
            plan_off = pipeline.resolve_plan(pipeline.plan_for(scene, mode=layout, segments=False), runnable=False)
            assert "seg.keep" not in pipeline.build_ir(scene, plan_off).text, layout


def test_the_decider_turns_it_on_and_the_flag_off():
    scene = load(str(seed_scene("room_scene")))
    plan = pipeline.plan_for(scene)
    assert plan.segments and "/sg1" in plan.key() and any("segment culling" in r for r in plan.reasons)
    off = pipeline.plan_for(scene, segments=False)
    assert not off.segments and "/sg1" not in off.key()
    assert any("--segments" in r for r in off.reasons)


def test_the_cone_kernel_culls_with_bounds_widened_by_its_radius():
    """sdfc_cone (--cone on) leaves out what its whole cone cannot come near: the same
    tests on its axis, every bound widened by the cone's radius at tmax."""
    scene = parse_string(PACKED, "cone.sdf")
    plan = pipeline.resolve_plan(pipeline.plan_for(scene, mode="ray", cone=True), runnable=False)
    cone = kernel_body(pipeline.build_ir(scene, plan).text, "sdfc_cone")
    assert "seg.keep" in cone and "cone.reach" in cone
    off = pipeline.resolve_plan(pipeline.plan_for(scene, mode="ray", cone=True, segments=False), runnable=False)
    assert "seg.keep" not in kernel_body(pipeline.build_ir(scene, off).text, "sdfc_cone")


def test_the_layout_registry_says_what_each_emitter_builds():
    """codegen.has_cone / has_skip_origin / has_segments read compiler/layouts.py, not the
    emitter modules (so a cache hit imports none): the registry must match the modules."""
    from sdfc.compiler import layouts

    for name, layout in layouts.LAYOUTS.items():
        assert layout.cone == hasattr(layout.emitter(), "emit_cone_kernel"), name
        assert layout.segments and layout.skips_origin, name  # the IR tests check every layout's kernels
