"""Big scenes: what loading, compiling and rendering cost from 10 to 10^5 objects.

Four families of generated scenes, each at 10, 10^2, 10^3, 10^4 and 10^5 objects:

- ``grid``: a square grid of spheres on a floor, seen from straight above by a camera
  at a fixed height, so every pixel sees about the same few spheres whatever the count
  (the grid grows outwards, past the frame);
- ``cloud``: a random cloud of mixed shapes (spheres, boxes, tori, box frames, rotated)
  at constant density in a cube that grows with the count, seen from one face;
- ``tori``: a pile of randomly turned tori on a floor, footprint growing with the count,
  seen from above at an angle;
- ``loop``: ``grid`` written as two nested ``for`` loops (a square of k x k spheres, k the
  root of the count), so the evaluator makes every shape, not the front end's rows.

Per scene: load (lex, parse, evaluate, check: ``parse_string`` of the generated text),
plan, IR build, the LLVM stages (verify, optimize, codegen, load), all wall time of a
cold compile without the kernel cache; the render at 320x240, one sample, one thread,
CPU time, median of ``--runs``; and from a render with counters (``--stats``), steps
and distance evaluations per primary ray (every ray's, shadow rays included, divided by
the primary rays). Memory: the peak resident size of a child process that loads,
compiles and renders the largest grid scene.

    python bench/scale.py [--runs 3] [--counts 10,100,1000,10000,100000] [--only grid,cloud,tori,loop]

Writes bench/results/scale.md and bench/results/scale.png (cost against n, log axes).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
from common import ROOT, machine

from sdfc.compiler import pipeline
from sdfc.compiler.frame import frame_spec
from sdfc.language import parse_string
from sdfc.runtime.library import Runtime

RESULTS = ROOT / "bench" / "results"
COUNTS = (10, 100, 1000, 10_000, 100_000)
WIDTH, HEIGHT = 320, 240
HEAD = [f"render {{ width {WIDTH} height {HEIGHT} samples 1 }}",
        "material m { color (0.8, 0.7, 0.6) shininess 20 }",
        "material f { color (0.3, 0.35, 0.4) }",
        "light { position (30, 60, 40) emission (40000, 40000, 40000) }"]


def grid_text(n: int) -> str:
    """The floor and n - 2 spheres of radius 0.4, spacing 1, filling a k x k square row
    by row (k * k >= n - 2), centred on the origin; the camera 12 above the centre,
    looking straight down."""
    n -= 2  # the floor and the light count (a scene holds at most 10^5 shapes and lights)
    k = max(1, math.isqrt(n - 1) + 1) if n > 1 else 1
    out = HEAD + ["camera { position (0.31, 12, 0.17)  rotation (-90, 0, 0)  fov 50 }",
                  "plane { normal (0, 1, 0) material f }"]
    half = (k - 1) / 2
    count = 0
    for i in range(k):
        for j in range(k):
            if count == n:
                break
            out.append(f"sphere {{ radius 0.4 position ({i - half:.1f}, 0.4, {j - half:.1f}) material m }}")
            count += 1
    return "\n".join(out) + "\n"


def cloud_text(n: int) -> str:
    """n - 1 shapes (and the light), one of four kinds each, uniform in a cube of side 2 * n^(1/3),
    every one but the spheres turned at random (a sphere's rotation would only earn it a
    warning: 25,000 of them at 10^5 shapes, a sixth of the load)."""
    rng = np.random.default_rng(n)
    n -= 1  # the light
    side = 2.0 * n ** (1 / 3)
    out = HEAD + [f"camera {{ position (0, 0, {side / 2 + 6:.3f})  fov 60 }}"]
    for i in range(n):
        x, y, z = rng.uniform(-side / 2, side / 2, 3)
        rx, ry, rz = rng.uniform(0, 180, 3)
        pos = f"position ({x:.3f}, {y:.3f}, {z:.3f}) rotation ({rx:.1f}, {ry:.1f}, {rz:.1f}) material m"
        kind = i % 4
        if kind == 0:
            out.append(f"sphere {{ radius {rng.uniform(0.2, 0.5):.3f} position ({x:.3f}, {y:.3f}, {z:.3f}) material m }}")
        elif kind == 1:
            out.append(f"box {{ extents ({rng.uniform(0.2, 0.4):.3f}, {rng.uniform(0.2, 0.4):.3f}, 0.3) {pos} }}")
        elif kind == 2:
            out.append(f"torus {{ major 0.35 minor {rng.uniform(0.05, 0.12):.3f} {pos} }}")
        else:
            out.append(f"boxframe {{ extents (0.4, 0.3, 0.35) thickness 0.05 {pos} }}")
    return "\n".join(out) + "\n"


def tori_text(n: int) -> str:
    """The floor and n - 2 tori (major 0.5, minor 0.15), randomly turned, in a pile of height ~2 over a
    square of side 1.6 * sqrt(n / 4); the camera above the centre, looking down at 60
    degrees."""
    rng = np.random.default_rng(n + 7)
    side = 1.6 * math.sqrt(max(n, 4) / 4)
    n -= 2  # the floor and the light
    out = HEAD + ["camera { position (0.1, 10, 6)  rotation (-60, 0, 0)  fov 50 }",
                  "plane { normal (0, 1, 0) material f }"]
    for _ in range(n):
        x, z = rng.uniform(-side / 2, side / 2, 2)
        y = rng.uniform(0.15, 2.0)
        rx, ry = rng.uniform(0, 180, 2)
        out.append(f"torus {{ major 0.5 minor 0.15 position ({x:.3f}, {y:.3f}, {z:.3f}) "
                   f"rotation ({rx:.1f}, {ry:.1f}, 0) material m }}")
    return "\n".join(out) + "\n"


def loop_text(n: int) -> str:
    """``grid`` as a user writes it: the floor and two nested loops making k x k spheres
    (k = isqrt(n - 2), so up to n - 2 of them), evaluated one by one."""
    k = max(1, math.isqrt(n - 2))
    half = (k - 1) / 2
    out = HEAD + ["camera { position (0.31, 12, 0.17)  rotation (-90, 0, 0)  fov 50 }",
                  "plane { normal (0, 1, 0) material f }",
                  f"for i in 0..{k} {{", f"  for j in 0..{k} {{",
                  f"    sphere {{ radius 0.4 position (i - {half}, 0.4, j - {half}) material m }}", "  }", "}"]
    return "\n".join(out) + "\n"


FAMILIES = {"grid": grid_text, "cloud": cloud_text, "tori": tori_text, "loop": loop_text}


def measure(family: str, n: int, runs: int, rt) -> dict:
    text = FAMILIES[family](n)
    t0 = time.perf_counter()
    scene = parse_string(text, f"{family}{n}.sdf")
    load_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    plan = pipeline.plan_for(scene, width=WIDTH, height=HEIGHT)
    plan_s = time.perf_counter() - t0
    # A user's cold compile: through the kernel cache, into an empty one, so the key
    # (every object's geometry hashed) and the store are timed with the build.
    with tempfile.TemporaryDirectory() as cache_dir:
        os.environ["SDFC_CACHE_DIR"] = cache_dir
        try:
            t0 = time.perf_counter()
            cs = pipeline.compile_scene(scene, plan, use_cache=True)
            compile_s = time.perf_counter() - t0
        finally:
            del os.environ["SDFC_CACHE_DIR"]
    assert not cs.cache_hit
    spec = frame_spec(cs, WIDTH, HEIGHT)
    rt.render(spec, threads=1)  # warm
    times = []
    for _ in range(runs):
        c0 = time.process_time()
        rt.render(spec, threads=1)
        times.append(time.process_time() - c0)
    stats_plan = plan.with_(stats=True)
    scs = pipeline.compile_scene(scene, stats_plan, use_cache=False)
    st = rt.render(frame_spec(scs, WIDTH, HEIGHT), threads=1).stats
    prim = max(1, st["rays_primary"])
    tm = cs.timings
    llvm_s = sum(tm.get(k, 0.0) for k in ("verify", "optimize", "codegen", "load"))
    return {"family": family, "count": n, "n": len(scene.objects), "plan": plan.key(), "load": load_s, "plan_s": plan_s,
            "ir": tm.get("ir", 0.0), "llvm": llvm_s, "compile": compile_s,
            "other": compile_s - tm.get("ir", 0.0) - llvm_s,
            "render": statistics.median(times), "steps": st["steps"] / prim, "evals": st["evals"] / prim}


def peak_rss_mib() -> float:
    """This process's peak resident size: VmHWM, the high-water mark of its own memory
    map. Not ru_maxrss, which Linux keeps across exec: a child forked from this bench,
    which holds the earlier scenes, would report the parent's size."""
    try:
        for line in open("/proc/self/status"):
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def memory_child(family: str, n: int) -> None:
    """Load, compile and render one scene; print the peak resident size in MiB."""
    rt = Runtime.load()
    scene = parse_string(FAMILIES[family](n), f"{family}{n}.sdf")
    cs = pipeline.compile_scene(scene, pipeline.plan_for(scene, width=WIDTH, height=HEIGHT), use_cache=False)
    rt.render(frame_spec(cs, WIDTH, HEIGHT), threads=1)
    print(json.dumps({"maxrss_mib": peak_rss_mib()}))


def plot(rows, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    for fam in dict.fromkeys(r["family"] for r in rows):
        rs = [r for r in rows if r["family"] == fam]
        ns = [r["n"] for r in rs]
        axes[0].plot(ns, [r["render"] for r in rs], "o-", label=f"{fam} render")
        axes[1].plot(ns, [r["load"] for r in rs], "o-", label=f"{fam} load")
        axes[1].plot(ns, [r["compile"] for r in rs], "s--", label=f"{fam} compile")
        axes[2].plot(ns, [r["evals"] for r in rs], "o-", label=f"{fam} evals/ray")
        axes[2].plot(ns, [r["steps"] for r in rs], "s--", label=f"{fam} steps/ray")
    for ax, title in zip(axes, ("render s (320x240, 1 thread, CPU)", "load and compile s (wall)",
                                "per primary ray")):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("objects")
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--counts", default=",".join(str(c) for c in COUNTS))
    ap.add_argument("--only", default=",".join(FAMILIES))
    ap.add_argument("--memory", metavar="FAMILY:N", help=argparse.SUPPRESS)  # the child process
    ap.add_argument("--no-write", action="store_true", help="print only")
    args = ap.parse_args()
    if args.memory:
        fam, n = args.memory.split(":")
        memory_child(fam, int(n))
        return 0
    counts = [int(c) for c in args.counts.split(",")]
    rt = Runtime.load()
    rows = []
    for fam in args.only.split(","):
        for n in counts:
            r = measure(fam, n, args.runs, rt)
            rows.append(r)
            print(f"{fam:5} n={r['n']:>6} load {r['load']:.3f} s, plan {r['plan_s']:.3f}, ir {r['ir']:.3f}, "
                  f"llvm {r['llvm']:.3f}, key+inputs+store {r['other']:.3f}, render {r['render']:.3f} s; steps/ray {r['steps']:.1f}, "
                  f"evals/ray {r['evals']:.1f} [{r['plan']}]", flush=True)
    big = max(counts)
    child = subprocess.run([sys.executable, __file__, "--memory", f"grid:{big}"], capture_output=True, text=True)
    mem = json.loads(child.stdout.strip().splitlines()[-1])["maxrss_mib"] if child.returncode == 0 else None
    print(f"peak RSS of a grid {big} load+compile+render process: {mem} MiB")
    if args.no_write:
        return 0
    lines = ["# Big scenes: cost against object count", "",
             f"Made by `python bench/scale.py --runs {args.runs} --counts {args.counts} --only {args.only}` on "
             f"{machine()}, {time.strftime('%Y-%m-%d')}. Load: `parse_string` of the generated text (lex, "
             "parse, evaluate, check), wall. Plan: the decider, wall. Compile: `compile_scene`, wall, a cold "
             "compile into an empty kernel cache, as a user's first render: `ir` builds the IR, `llvm` "
             "verifies, optimizes, generates and loads machine code, `other` is the rest (the kernel "
             "objects, the cache key, the cache store). Render: "
             f"{WIDTH}x{HEIGHT}, one sample, one thread, CPU time, median of {args.runs}. Steps and evals: "
             "every ray's (shadow rays included) per primary ray, from a render with counters.", "",
             "| scene | objects | plan | load s | plan s | ir s | llvm s | other s | load+plan+compile s | render s "
             "| steps/ray | evals/ray |",
             "| --- | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for r in rows:
        lines.append(f"| {r['family']} | {r['n']} | `{r['plan']}` | {r['load']:.3f} | {r['plan_s']:.3f} | "
                     f"{r['ir']:.3f} | {r['llvm']:.3f} | {r['other']:.3f} | "
                     f"{r['load'] + r['plan_s'] + r['compile']:.3f} | {r['render']:.3f} | "
                     f"{r['steps']:.1f} | {r['evals']:.1f} |")
    lines += ["", "Goals (issue 21):", ""]
    # by the count asked for: a scene of n holds n - 1 or n - 2 objects (the light, the floor)
    grid = {r["count"]: r for r in rows if r["family"] == "grid"}
    if 100 in grid:
        for n, bar in ((10_000, 2.0), (100_000, 3.0)):
            if n in grid:
                ratio = grid[n]["render"] / grid[100]["render"]
                lines.append(f"- render of grid {n} / grid 100: {ratio:.2f}x (goal: at most {bar:.0f}x) "
                             f"{'met' if ratio <= bar else 'NOT met'}")
    for r in rows:
        if r["count"] >= 100_000:
            total = r["load"] + r["plan_s"] + r["compile"]
            lines.append(f"- load + check + compile of {r['family']} {r['n']}: {total:.2f} s (goal: under 2 s) "
                         f"{'met' if total < 2 else 'NOT met'}")
    if mem is not None:
        lines.append(f"- peak resident memory of a grid {big} load + compile + render process: {mem:.0f} MiB "
                     f"(goal: under 1024) {'met' if mem < 1024 else 'NOT met'}")
    lines += ["", "![cost against objects](scale.png)", ""]
    (RESULTS / "scale.md").write_text("\n".join(lines))
    plot(rows, RESULTS / "scale.png")
    print(f"wrote {RESULTS / 'scale.md'} and scale.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
