"""Where each paper scene's march work goes, by ray kind: the baseline every
"fewer evaluations" change (issue 16) is measured against.

    python bench/ray_kinds.py [--size 640x480] [--runs 3] [--out bench/results/ray_kinds.md] [--only a,b]

Per scene, one stats render (the decider's layout, 2x2 samples, one thread): for
primary, shadow and reflection rays their count, march steps per ray, object
evaluations per step and share of the tracing CPU time spent in their kernels (thread
CPU time, so the other core's load does not count; ``sdfc render --stats`` prints the
same table). Counters are exact and repeatable; the shares are of one render.

The second table is each part of issue 16 on and off (so far: cone-marched primary
starts, ``--cone``): primary steps per ray (the cones' own steps included) and
evaluations, and the median CPU time of --runs plain (no-stats) one-thread renders,
both builds timed in the same run, alternating.
"""
from __future__ import annotations

import argparse
import os
import sys

import statistics
import time

from common import ROOT, machine, seed_scenes

from sdfc.cli.report import kind_rows
from sdfc.compiler import decider, pipeline
from sdfc.compiler.frame import frame_spec
from sdfc.language import files, load
from sdfc.runtime.library import Runtime


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "ray_kinds.md"))
    ap.add_argument("--only", help="comma-separated scene names")
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    W, H = (int(v) for v in args.size.split("x"))
    rt = Runtime.load()
    load_before = os.getloadavg()[0]
    lines = [
        "# Paper scenes: march work by ray kind",
        "",
        f"Machine: {machine()}; load average {load_before:.1f} at the start. {W}x{H}, 2x2 samples, "
        "one thread, the decider's layout, one stats render per scene (`python bench/ray_kinds.py`). "
        "steps/ray: march iterations per ray of that kind; evals/step: object distance "
        "evaluations per iteration (culled objects not counted); CPU share: thread CPU time in "
        "that kind's kernels over the time tracing tiles (the rest is camera, normals and shading).",
        "",
        "| scene | layout | primary rays | primary steps/ray | primary evals/step | primary CPU | "
        "shadow rays | shadow steps/ray | shadow evals/step | shadow CPU | "
        "reflection rays | reflection steps/ray | reflection evals/step | reflection CPU | shading CPU |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    parts = []
    for path in seed_scenes():
        name = path.stem
        if args.only and name not in args.only.split(","):
            continue
        scene = load(str(path))
        plan = decider.plan_layout(scene, W, H)
        cs = pipeline.compile_scene(scene, plan.with_(stats=True))
        st = rt.render(frame_spec(cs, W, H), threads=1, collect=True).stats
        rows = kind_rows(st)
        cells = [name, plan.layout]
        for _, rays, steps, evals, share in rows:
            cells += [f"{rays:,d}", f"{steps / max(rays, 1):.2f}", f"{evals / max(steps, 1):.2f}", f"{share:.1%}"]
        cells.append(f"{1 - sum(r[4] for r in rows):.1%}")
        lines.append("| " + " | ".join(cells) + " |")
        print(" ".join(cells), flush=True)
        builds = {c: pipeline.compile_scene(scene, plan.with_(cone=c)) for c in (False, True)}
        counts = {c: rt.render(frame_spec(pipeline.compile_scene(scene, plan.with_(cone=c, stats=True)), W, H),
                               threads=1, collect=True).stats for c in (False, True)}
        specs = {c: frame_spec(cs, W, H) for c, cs in builds.items()}
        times = {False: [], True: []}
        for _ in range(args.runs):
            for c in (False, True):
                t0 = time.process_time()
                rt.render(specs[c], threads=1)
                times[c].append(time.process_time() - t0)
        med = {c: statistics.median(v) for c, v in times.items()}
        row = [name, plan.layout]
        for c in (False, True):
            st = counts[c]
            row += [f"{st['kind_steps'][0] / st['rays_primary']:.2f}", f"{st['kind_evals'][0] / 1e6:.1f}M",
                    f"{st['steps'] / 1e6:.1f}M", f"{med[c]:.3f}"]
        row.append(f"{med[False] / med[True]:.2f}x")
        parts.append("| " + " | ".join(row) + " |")
        print(" ".join(row), flush=True)
    lines += [
        "",
        f"## Cone-marched primary starts off and on (`--cone`), CPU time, median of {args.runs}",
        "",
        "Primary steps/ray include the cones' own steps (booked as primary work); evals: primary-ray "
        "object evaluations; all steps: every ray kind. The mixed layout has no cone kernel yet "
        "(same build on and off).",
        "",
        "| scene | layout | off: primary steps/ray | off: primary evals | off: all steps | off: CPU s | "
        "on: primary steps/ray | on: primary evals | on: all steps | on: CPU s | speedup |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
        *parts,
        "",
        f"Load average at the end: {os.getloadavg()[0]:.1f}.",
    ]
    os.makedirs(os.path.dirname(args.out), exist_ok=True)
    files.write_text(args.out, "\n".join(lines) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
