"""Segment culling of table rows (issue 21): before a march, each ray's segment is tested
against the boxes of the table hierarchy (compiler/tables.py ``prepare_rows``), and a
step evaluates only the rows of the leaves the ray may meet.

- Conservative: on random table scenes and rays aimed at, beside and between the
  objects, the kernels hit what they hit without it but for grazes within a few hit
  thresholds of a surface (numpy distances), and t moves within the threshold.
- Per ray: every layout and target renders the same image and steps with it, and the
  leaf list and the masked walk from the root (the two ways a step reads the culling)
  agree bit for bit.
- What it buys, by the counters: on a grid of spheres seen from above, the node tests
  and evaluations per primary ray stay flat from 100 to 1,600 spheres; without it they
  grow with the tree's depth.
- Big tables are in the module as bytes, and read the numbers the spelled-out tables hold.
"""
from __future__ import annotations

import numpy as np
import pytest

from graze_checks import aimed_rays, assert_only_grazes_move, scatter_text, shadow_rays
from kernels import Marcher
from sdfc import api
from sdfc.compiler import cache, decider, pipeline, tables
from sdfc.language import parse_string

LAYOUTS = ("scalar", "object", "ray", "mixed")


def _cloud(rng, n: int) -> str:
    return scatter_text(rng, n, camera_z=16, x=(-6, 6), y=(0.2, 4), z=(-6, 4), radius=(0.1, 0.5),
                        extent=(0.1, 0.5), extent_z=0.3, turn_y=20)


def _grid(k: int, size=(48, 36)) -> str:
    out = [f"render {{ width {size[0]} height {size[1]} samples 1 }}",
           "material m { color (0.8, 0.7, 0.6) shininess 20 }",
           "light { position (30, 60, 40) emission (40000, 40000, 40000) }",
           "camera { position (0.31, 12, 0.17)  rotation (-90, 0, 0)  fov 50 }",
           "plane { normal (0, 1, 0) material m }"]
    half = (k - 1) / 2
    out += [f"sphere {{ radius 0.4 position ({i - half:.1f}, 0.4, {j - half:.1f}) material m }}"
            for i in range(k) for j in range(k)]
    return "\n".join(out) + "\n"


@pytest.mark.parametrize("seed", [4, 5])
@pytest.mark.parametrize("shadow", [False, True])
def test_row_culling_never_drops_a_row_a_ray_meets(seed, shadow):
    rng = np.random.default_rng(seed)
    scene = parse_string(_cloud(rng, 60), f"cloud{seed}.sdf")
    if shadow:
        o, d, tmax = shadow_rays(rng, 150)
    else:
        o, d, tmax = aimed_rays(scene, rng, 1, 0.35, 120)
    t0 = 1e-4 if shadow else 1e-5
    plan = decider.plan_layout(scene, layout="ray", tables=True, segments=False).with_(stats=True)
    off = Marcher(scene, plan)(o, d, t0, tmax, shadow=shadow)
    on = Marcher(scene, plan.with_(segments=True))(o, d, t0, tmax, shadow=shadow)
    assert (off["obj"] >= 0).mean() > (0.05 if shadow else 0.3)
    assert_only_grazes_move(scene, off, on, o, d, tmax, shadow, share=0.02)
    assert on["steps"].sum() <= 1.002 * off["steps"].sum()


def test_every_layout_and_width_renders_the_same_image_with_it():
    scene = parse_string(_cloud(np.random.default_rng(9), 90).replace(
        "material m {", "render { width 40 height 30 samples 1 }\nmaterial m {", 1), "cloud9.sdf")
    renders = {}
    for m in LAYOUTS:
        for width in (8, 16):
            plan = pipeline.plan_for(scene, mode=m, target="avx2", tables=True).with_(width=width)
            r = api.render_scene(scene, plan=plan, threads=1, stats=True)
            assert r.plan.tables and r.plan.segments and r.plan.width == width, (m, width)
            renders[m, width] = r
    ray = renders["ray", 8]
    for key, r in renders.items():
        assert np.array_equal(r.rgb, ray.rgb), key
        assert np.array_equal(r.steps, ray.steps), key


def test_the_leaf_list_and_the_masked_walk_agree(monkeypatch):
    scene = parse_string(_grid(20), "grid20.sdf")
    plan = pipeline.plan_for(scene, mode="ray", tables=True)
    monkeypatch.setattr(cache, "_enabled", False)  # the two builds share a cache key
    seen = {}
    for name, limit in (("list", 10 ** 6), ("walk", -1)):
        monkeypatch.setattr(tables, "list_max", lambda tree, limit=limit: limit)
        seen[name] = api.render_scene(scene, plan=plan, threads=1, stats=True)
        assert seen[name].plan.segments
    assert np.array_equal(seen["list"].rgb, seen["walk"].rgb)
    assert np.array_equal(seen["list"].steps, seen["walk"].steps)
    # the work differs (the walk enters the nearer child first, so it cuts more)
    assert seen["list"].stats["nodes"] != seen["walk"].stats["nodes"]


def _per_primary(scene, segments: bool):
    r = api.render_scene(scene, mode="ray", threads=1, stats=True, tables=True, segments=segments)
    prim = r.stats["rays_primary"]
    return r.stats["nodes"] / prim, r.stats["evals"] / prim


def test_node_tests_per_ray_stay_flat_as_the_grid_grows():
    """400 and 2,500 spheres under the same camera, the frame full of spheres in both, so
    every pixel sees about the same few. With row culling the node tests and evaluations
    per primary ray are about the same at both sizes (18.4 and 265 at 400, 18.6 and 278 at
    2,500; 18.4 and 265 at 6,400); without,
    node visits grow with the tree's depth (104 -> 148 -> 196 at 6,400)."""
    small, big = parse_string(_grid(20), "grid20.sdf"), parse_string(_grid(50), "grid50.sdf")
    nodes_s, evals_s = _per_primary(small, True)
    nodes_b, evals_b = _per_primary(big, True)
    assert nodes_b <= 1.1 * nodes_s and evals_b <= 1.1 * evals_s, (nodes_s, nodes_b, evals_s, evals_b)
    off_s, _ = _per_primary(small, False)
    off_b, _ = _per_primary(big, False)
    assert off_b > 1.3 * off_s
    assert nodes_b < 0.25 * off_b


def test_big_tables_are_bytes_that_hold_the_same_numbers(monkeypatch):
    scene = parse_string(_grid(12), "grid12.sdf")
    plan = pipeline.plan_for(scene, mode="object", tables=True)
    monkeypatch.setattr(cache, "_enabled", False)
    images = {}
    for name, at in (("text", 10 ** 9), ("bytes", 16)):
        monkeypatch.setattr(tables, "BYTES_MIN", at)
        irb = pipeline.build_ir(scene, pipeline.resolve_plan(plan, runnable=False))
        assert (' x i8] c"\\' in irb.text) == (name == "bytes"), name
        images[name] = api.render_scene(scene, plan=plan, threads=1).rgb
    assert np.array_equal(images["text"], images["bytes"])
