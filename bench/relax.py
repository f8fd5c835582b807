"""Over-relaxed sphere tracing (Plan.relax, ``--relax``) on the paper's scenes: what it saves
in steps and what it costs in time.

Per scene: the decider's plan with plain steps and with each factor, compiled side by
side; steps per ray kind (primary, shadow, reflection) from counter builds; the render
call at 640x480, 2x2 samples, one thread, CPU time, the builds interleaved run by run,
median of ``--runs``; and the share of pixels whose 8-bit value moved by more than 8.

    python bench/relax.py [--runs 3] [--factors 1.2,1.4,1.6]

Writes bench/results/relax.md.
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np
from common import ROOT, interleaved_cpu_medians, machine, seed_scenes

from sdfc import api, load
from sdfc.compiler import pipeline
from sdfc.compiler.frame import frame_spec
from sdfc.image_io import to_8bit
from sdfc.runtime.library import Runtime

WIDTH, HEIGHT = 640, 480


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--factors", default="1.2,1.4,1.6")
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args()
    factors = [float(f) for f in args.factors.split(",")]
    rt = Runtime.load()
    load0 = os.getloadavg()[0]
    rows = []
    for path in seed_scenes():
        scene = load(str(path))
        base = pipeline.plan_for(scene, width=WIDTH, height=HEIGHT)
        specs, counts, images = {}, {}, {}
        for f in [0.0] + factors:
            plan = base.with_(relax=f)
            specs[f] = frame_spec(pipeline.compile_scene(scene, plan, use_cache=False), WIDTH, HEIGHT)
            r = api.render_scene(scene, plan=plan, threads=2, stats=True)
            counts[f] = r.stats["kind_steps"][:3]
            images[f] = to_8bit(r.rgb).astype(int)
        times = interleaved_cpu_medians(rt, specs, args.runs)
        off = times[0.0]
        row = {"scene": path.stem, "plan": base.key(), "off": off}
        for f in factors:
            t = times[f]
            row[f] = (t, off / t, [c / max(1, c0) for c, c0 in zip(counts[f], counts[0.0])],
                      float((np.abs(images[f] - images[0.0]).max(axis=2) > 8).mean()))
        rows.append(row)
        print(path.stem, f"off {off:.3f} s", "  ".join(f"{f}: {row[f][0]:.3f} s ({row[f][1]:.2f}x), steps "
                                                      + "/".join(f"{x:.2f}" for x in row[f][2]) for f in factors),
              flush=True)
    if args.no_write:
        return 0
    head = "| scene | plain s | " + " | ".join(f"relax {f:g}: s, speed-up, steps P/S/R, moved" for f in factors) + " |"
    lines = ["# Over-relaxed sphere tracing on the paper's scenes", "",
             f"Made by `python bench/relax.py --runs {args.runs} --factors {args.factors}` on {machine()}, "
             f"{time.strftime('%Y-%m-%d')}; load average {load0:.1f} at the start, {os.getloadavg()[0]:.1f} at the "
             f"end. The decider's plan with plain steps and with `relax` set, {WIDTH}x{HEIGHT}, 2x2 samples: the "
             "render call on one thread, CPU time, builds interleaved run by run, median of "
             f"{args.runs}; steps per ray kind (primary / shadow / reflection) of the relaxed build over the "
             "plain one, from counter builds; moved: share of pixels whose 8-bit value changed by more "
             "than 8.", "", head, "|---|---:|" + "---|" * len(factors)]
    for r in rows:
        cells = [f"{r[f][0]:.3f}, {r[f][1]:.2f}x, " + "/".join(f"{x:.2f}" for x in r[f][2]) + f", {r[f][3]:.2%}"
                 for f in factors]
        lines.append(f"| {r['scene']} | {r['off']:.3f} | " + " | ".join(cells) + " |")
    for f in factors:
        sp = [r[f][1] for r in rows]
        gm = float(np.exp(np.mean(np.log(sp))))
        lines.append("")
        lines.append(f"relax {f:g}: render speed-up geometric mean {gm:.3f}x, range {min(sp):.2f}-{max(sp):.2f}x; "
                     f"primary steps {min(r[f][2][0] for r in rows):.2f}-{max(r[f][2][0] for r in rows):.2f} of plain.")
    (ROOT / "bench" / "results" / "relax.md").write_text("\n".join(lines) + "\n")
    print("wrote bench/results/relax.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
