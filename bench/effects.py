"""Per paper scene at 640x480: what effect specialization saves, specialized build against
the generic one (--no-specialize: every effect compiled in, object constants as data).

    python bench/effects.py [--runs 5] [--only a,b] [--out bench/results/effects.md]

Single thread, the scene's own 2x2 samples, compile excluded. The two builds' renders
are interleaved (specialized, generic, specialized, ...) so that drifting load on a
shared machine hits both alike; each time is the median of --runs renders, measured as
the process's CPU time. Every pair of images is checked to be bit-identical first.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np
from common import ROOT, machine, seed_scenes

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


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--only", help="comma-separated scene names")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "effects.md"))
    args = ap.parse_args()
    if args.runs < 3:
        ap.error("--runs must be at least 3")
    rt = Runtime.load()
    W, H = 640, 480
    rows = []
    for path in seed_scenes():
        name = path.stem
        if args.only and name not in args.only.split(","):
            continue
        scene = load(str(path), width=W, height=H)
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
    lines = [
        "# Effect specialization: specialized build against the generic build",
        "",
        f"Machine: {machine()}. 640x480, 2x2 samples, one thread, render only (compile excluded). "
        f"Median process CPU time of {args.runs} renders per build, the two builds interleaved; "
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
    files.write_text(args.out, "\n".join(lines) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
