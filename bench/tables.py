"""Object tables against inlined code: what each costs to compile and to render.

For each scene, the decider's plan with and without object tables (compiler/tables.py):
a cold compile (no kernel cache; median of --runs in one warm process) and a
single-thread render of the compiled frame at the scene's size (median of --runs, the
two plans taking turns, measured as CPU time so other load on a shared machine moves
it less), the images compared pixel for pixel. "Cold total" is what an edited scene
costs (every edit compiles afresh); "cached" is a re-render of an unchanged one.

    python bench/tables.py [--runs 5] [--sizes 320x240,640x480] [--only massive_scene,...]

Writes bench/results/tables.md.
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from common import ROOT, SEED, interleaved_cpu_medians, machine

from sdfc.compiler import pipeline, decider
from sdfc.compiler.frame import frame_spec
from sdfc.language import files, load, parse_string
from sdfc.runtime.library import Runtime

RESULTS = ROOT / "bench" / "results"
DEFAULT = ("massive_scene", "massive_scene_no_reflections", "spheres240")


def spheres(n: int):
    """n spheres and a few boxes over a floor: a scene bigger than the paper's."""
    rng = np.random.default_rng(n)
    out = ["material m { color (0.8, 0.7, 0.6) reflection 0.2 shininess 20 }",
           "camera { position (0, 3, 22) fov 55 }",
           "light { position (4, 14, 10) emission (6000, 6000, 6000) }",
           "plane { normal (0, 1, 0) material m }"]
    for _ in range(n):
        x, y, z = rng.uniform(-10, 10), rng.uniform(0.2, 5), rng.uniform(-12, 6)
        out.append(f"sphere {{ radius {rng.uniform(0.2, 0.7):.3f} position ({x:.3f}, {y:.3f}, {z:.3f}) material m }}")
    for _ in range(n // 8):
        x, z = rng.uniform(-10, 10), rng.uniform(-12, 6)
        out.append(f"box {{ extents (0.4, 0.4, 0.4) position ({x:.3f}, 0.4, {z:.3f}) rotation (0, 30, 0) material m }}")
    return parse_string("\n".join(out) + "\n", f"spheres{n}.sdf")


def scene_named(name: str, size):
    if name.startswith("spheres"):
        scene = spheres(int(name[len("spheres"):]))
    else:
        scene = load(str(SEED / "scenes" / f"{name}.json"))
    return scene.with_settings(width=size[0], height=size[1])


def cold_compile(scene, plan, runs: int) -> float:
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        pipeline.compile_scene(scene, plan, use_cache=False)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--sizes", default="320x240,640x480")
    ap.add_argument("--only", default=",".join(DEFAULT))
    args = ap.parse_args()
    sizes = [tuple(int(x) for x in sz.split("x")) for sz in args.sizes.split(",")]
    rt = Runtime.load()
    rows = []
    for name, size in [(n, sz) for sz in sizes for n in args.only.split(",")]:
        scene = scene_named(name, size)
        s = scene.settings
        plans = {"tables": decider.plan_layout(scene, s.width, s.height, tables=True),  # as decided for big scenes
                 "inlined": decider.plan_layout(scene, s.width, s.height, tables=False)}
        compile_s = {k: cold_compile(scene, p, args.runs) for k, p in plans.items()}
        specs = {k: frame_spec(pipeline.compile_scene(scene, p, use_cache=False), s.width, s.height)
                 for k, p in plans.items()}  # a spec keeps its compiled scene alive
        images = {k: rt.render(spec, threads=1).rgb for k, spec in specs.items()}  # warm
        render_s = interleaved_cpu_medians(rt, specs, args.runs)
        # with segment culling the builds leave out different objects (code by its balls,
        # rows by their leaves' boxes), so hits differ within the threshold: compare 8-bit
        # images then, and bit for bit only when neither culls
        if any(p.segments for p in plans.values()):
            a, b8 = (np.clip(np.asarray(images[k]), 0, 1) * 255 + 0.5 for k in ("tables", "inlined"))
            moved = float((np.abs(a.astype(int) - b8.astype(int)).max(axis=2) > 8).mean())
            same = moved < 0.01
        else:
            same = np.array_equal(images["tables"], images["inlined"])
        name = f"{name} {size[0]}x{size[1]}"
        chosen = "tables" if decider.plan_layout(scene, s.width, s.height).tables else "inlined"
        rows.append((name, len(scene.objects), plans, compile_s, render_s, same, chosen))
        print(f"{name}: " + ", ".join(f"{k} ({plans[k].key()}) compile {compile_s[k] * 1e3:.0f} ms render "
                                      f"{render_s[k]:.2f} s" for k in plans) + f"; images {'agree' if same else 'DIFFER'}")

    lines = ["# Object tables against inlined code", "",
             f"Made by `python bench/tables.py --runs {args.runs} --sizes {args.sizes}` on {machine()}, "
             f"{time.strftime('%Y-%m-%d')}. Cold compile: median of {args.runs} compiles without the kernel "
             f"cache (wall). Render: the compiled frame at the size shown, 2x2 samples as the scene says, one "
             f"thread, median of {args.runs} interleaved runs, CPU time. Cold total = compile + render (an "
             "edited scene); the render column alone is a re-render of an unchanged one (kernel cache hit).", "",
             "| scene | objects | plan | cold compile | render | cold total | images |",
             "| --- | ---: | --- | ---: | ---: | ---: | --- |"]
    for name, n, plans, c, r, same, _ in rows:
        for k in ("tables", "inlined"):
            lines.append(f"| {name} | {n} | {k}: `{plans[k].key()}` | {c[k] * 1e3:.0f} ms | {r[k]:.2f} s | "
                         f"{c[k] + r[k]:.2f} s | {'agree' if same else 'DIFFER'} |")
    lines += ["", "Tables against inlined (> 1: tables faster), and the decider's choice:", ""]
    for name, _, _, c, r, _, chosen in rows:
        total = (c["inlined"] + r["inlined"]) / (c["tables"] + r["tables"])
        right = (total > 1) == (chosen == "tables")
        lines.append(f"- {name}: compile {c['inlined'] / c['tables']:.1f}x, render {r['inlined'] / r['tables']:.2f}x, "
                     f"cold total {total:.2f}x; the decider takes {chosen} "
                     f"({'the faster cold total' if right else 'not the faster cold total'})")
    lines += ["", "The decider tables a scene of at least plan.TABLES_MIN_OBJECTS table-able objects in frames "
              "of at most plan.TABLES_MAX_SAMPLES camera samples (320x240 at 2x2 is 307,200; 640x480 is "
              "1,228,800), where the cold total favours tables.", ""]
    files.write_text(str(RESULTS / "tables.md"), "\n".join(lines))
    print(f"wrote {RESULTS / 'tables.md'}")
    return 0 if all(row[5] for row in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
