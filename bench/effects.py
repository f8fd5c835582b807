"""Per paper scene at 640x480: what effect specialization saves, specialized build against
the generic one (--no-specialize: every effect compiled in, object constants as data);
and what each opt-in effect costs (soft shadows, the ambient term, ambient occlusion),
each added to the scene alone and all together.

    python bench/effects.py [--runs 5] [--only a,b] [--part specialize|opt-in|both]
                            [--out bench/results/effects.md]   (opt-in alone: effects_opt_in.md)

Single thread, the scene's own 2x2 samples, compile excluded. The builds' renders are
interleaved (A, B, A, B, ...) so that drifting load on a shared machine hits them alike;
each time is the median of --runs renders, measured as the process's CPU time. Every
pair of specialized and generic images is checked to be bit-identical first; the
opt-in rows give the counters (shadow-ray steps) from a separate stats build.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import numpy as np
from common import ROOT, machine, seed_scenes

from dataclasses import replace

from sdfc.compiler import pipeline, decider
from sdfc.compiler.frame import frame_spec
from sdfc.language import files, load
from sdfc.runtime.library import Runtime

FX_NAMES = ((1, "shadows"), (2, "specular"), (4, "reflections"))


def left_out(flags: int) -> str:
    return ", ".join(name for bit, name in FX_NAMES if not flags & bit) or "-"


def interleaved_medians(fns, runs: int):
    times = [[] for _ in fns]
    for _ in range(runs):
        for k, fn in enumerate(fns):
            t0 = time.process_time()
            fn()
            times[k].append(time.process_time() - t0)
    return [statistics.median(t) for t in times]


#: The opt-in effects as the bench adds them: every light soft, an ambient light, every
#: material occluded (ao 1 at the default ao_radius).
SOFTNESS, AMBIENT = 0.05, (0.15, 0.15, 0.15)


def with_effects(scene, soft=False, ambient=False, ao=False):
    lights = tuple(replace(l, softness=SOFTNESS) for l in scene.lights) if soft else scene.lights
    settings = replace(scene.settings, ambient=AMBIENT) if ambient or ao else scene.settings
    objects = scene.objects
    if ao:
        objects = tuple(replace(o, material=replace(o.material, ao=1.0)) for o in scene.objects)
    return replace(scene, lights=list(lights) if isinstance(scene.lights, list) else lights,
                   settings=settings, objects=list(objects) if isinstance(scene.objects, list) else objects)


OPT_IN = (("base", {}), ("soft shadows", {"soft": True}), ("ambient", {"ambient": True}),
          ("ambient + ao", {"ao": True}), ("all three", {"soft": True, "ao": True}))


def opt_in_rows(rt, scenes, runs: int, W: int, H: int, lines: list):
    lines += [
        "", "## Opt-in effects: what each costs",
        "",
        f"Each effect added to the paper scene alone, then all three: soft shadows (every light "
        f"softness {SOFTNESS}), the ambient term (ambient {AMBIENT[0]}), ambient occlusion (ambient and "
        "every material ao 1, ao_radius 0.5). Render CPU time relative to the scene as it is (base), "
        "medians, all variants interleaved; shadow steps per shadow ray from a stats build (a soft "
        "shadow ray stops at its occluder like a hard one, at threshold max(shadow_epsilon, "
        "softness/256) t; occlusion's 5 distances per hit are not in the counters).",
        "",
        "| scene | base s | " + " | ".join(f"{name} x" for name, _ in OPT_IN[1:])
        + " | shadow steps/ray hard | soft |",
        "|---|---|" + "---|" * (len(OPT_IN) - 1) + "---|---|",
    ]
    for path, scene in scenes:
        variants = [with_effects(scene, **kw) for _, kw in OPT_IN]
        plans = [decider.plan_layout(v, W, H) for v in variants]
        compiled = [pipeline.compile_scene(v, p, use_cache=False) for v, p in zip(variants, plans)]
        specs = [frame_spec(cs, W, H) for cs in compiled]
        times = interleaved_medians([lambda s=s: rt.render(s, threads=1) for s in specs], runs)
        per_ray = []
        for k in (0, 1):
            cs = pipeline.compile_scene(variants[k], plans[k].with_(stats=True), use_cache=False)
            st = rt.render(frame_spec(cs, W, H), threads=1).stats
            per_ray.append(st["kind_steps"][1] / max(1, st["rays_shadow"]))
        ratios = " | ".join(f"{t / times[0]:.2f}" for t in times[1:])
        lines.append(f"| {path.stem} | {times[0]:.3f} | {ratios} | {per_ray[0]:.1f} | {per_ray[1]:.1f} |")
        print(lines[-1], flush=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--only", help="comma-separated scene names")
    ap.add_argument("--part", choices=("specialize", "opt-in", "both"), default="both")
    ap.add_argument("--out", help="default: bench/results/effects.md, or effects_opt_in.md for --part opt-in "
                                  "(so a partial run does not replace the other part's results)")
    args = ap.parse_args()
    if args.out is None:
        name = "effects_opt_in.md" if args.part == "opt-in" else "effects.md"
        args.out = str(ROOT / "bench" / "results" / name)
    if args.runs < 3:
        ap.error("--runs must be at least 3")
    load_before = os.getloadavg()[0]
    rt = Runtime.load()
    W, H = 640, 480
    rows = []
    loaded = []
    for path in seed_scenes():
        name = path.stem
        if args.only and name not in args.only.split(","):
            continue
        scene = load(str(path), width=W, height=H)
        loaded.append((path, scene))
        if args.part == "opt-in":
            continue
        plan = decider.plan_layout(scene, W, H)
        # The compiled scenes own the machine code the specs point at: keep them alive.
        compiled = [pipeline.compile_scene(scene, plan.with_(specialize=s), use_cache=False) for s in (True, False)]
        specs = [frame_spec(cs, W, H) for cs in compiled]
        images = [rt.render(spec, threads=1).rgb for spec in specs]
        if not np.array_equal(images[0].view(np.uint32), images[1].view(np.uint32)):
            print(f"{name}: specialized and generic images differ", file=sys.stderr)
            return 1
        special, generic = interleaved_medians([lambda s=s: rt.render(s, threads=1) for s in specs], args.runs)
        eff = plan.effects
        rows.append((name, plan.layout, left_out(eff.runtime_flags), eff.rotated, special, generic))
        print(f"{name:34s} {plan.layout:6s} specialized {special:7.3f} s  generic {generic:7.3f} s  "
              f"saving {1 - special / generic:6.1%}", flush=True)
    body = []
    if args.part != "opt-in":
        body += special_section(rows, args.runs)
    if args.part != "specialize":
        opt_in_rows(rt, loaded, args.runs, W, H, body)
    lines = [
        "# Effects: specialization's saving, and the opt-in effects' cost", "",
        f"Machine: {machine()}; load average {load_before:.1f} before the run, "
        f"{os.getloadavg()[0]:.1f} at the end. 640x480, 2x2 samples, one thread, "
        "render only (compile excluded).", "",
    ] + body
    files.write_text(args.out, "\n".join(lines) + "\n")
    print(f"wrote {args.out}")
    return 0


def special_section(rows, runs: int) -> list:
    lines = [
        "## Effect specialization: specialized build against the generic build",
        "",
        f"Median process CPU time of {runs} renders per build, the two builds interleaved; "
        "saving = 1 - specialized / generic. The generic build (`--no-specialize`) has every "
        "effect compiled in and switched off by data, and reads object constants from data "
        "(every box/boxframe/torus does the full matrix multiply). Images are bit-identical. "
        "Every light of every paper scene casts shadows, so no row leaves shadows out; the "
        "_no_reflections scenes leave out specular and reflections, and the rest of the saving "
        "is geometry (unrotated boxes multiplying by an identity matrix, constants loaded).",
        "",
        "| scene | layout | runtime effects left out | rotated primitives | specialized s | generic s | saving |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, layout, out, rotated, special, generic in rows:
        lines.append(f"| {name} | {layout} | {out} | {rotated} | {special:.3f} | {generic:.3f} | "
                     f"{1 - special / generic:.1%} |")
    total_s = sum(r[4] for r in rows)
    total_g = sum(r[5] for r in rows)
    if rows:
        lines.append(f"| **all scenes** | | | | {total_s:.3f} | {total_g:.3f} | {1 - total_s / total_g:.1%} |")
    return lines


if __name__ == "__main__":
    sys.exit(main())
