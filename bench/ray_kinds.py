"""Where each paper scene's march work goes, by ray kind: the baseline every
"fewer evaluations" change (issue 16) is measured against.

    python bench/ray_kinds.py [--size 640x480] [--out bench/results/ray_kinds.md] [--only a,b]

Per scene, one stats render (the decider's layout, 2x2 samples, one thread): for
primary, shadow and reflection rays their count, march steps per ray, object
evaluations per step and share of the tracing CPU time spent in their kernels (thread
CPU time, so the other core's load does not count; ``sdfc render --stats`` prints the
same table). Counters are exact and repeatable; the shares are of one render.
"""
from __future__ import annotations

import argparse
import os
import sys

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
    lines += ["", f"Load average at the end: {os.getloadavg()[0]:.1f}."]
    os.makedirs(os.path.dirname(args.out), exist_ok=True)
    files.write_text(args.out, "\n".join(lines) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
