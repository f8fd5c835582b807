"""Animated scenes: what reading per-frame parameters costs a frame, and what compiling
once saves a sequence.

    python bench/animation.py [--runs 5] [--frames 48] [--width 320 --height 240 --samples 2]
                              [--seq-width 160 --seq-height 120 --seq-samples 1]
                              [--out bench/results/animation.md]

For each animated example (a turntable of the pavilion, a bouncing ball, a camera
fly-through):

- **frame**: the render time of frames rendered by the sequence's one build (what
  varies read from the parameter block) against the same frames compiled static (the
  frame's scene with every constant folded, the same layout), one thread, CPU time,
  the two builds interleaved, median of --runs; the images are checked bit-identical.
  Goal: at most 15% slower.
- **sequence**: --frames frames end to end (evaluate, compile, render; no kernel
  cache), once with the sequence's one compile, once recompiling every frame as a still
  scene (what sdfc did before), at a preview size (--seq-width/--seq-height/--seq-samples),
  where compile time is what a sequence is made of; at big frames the render dominates
  both and the ratio tends to 1. One thread, CPU time, one run each. Goal: the sequence
  at least 5x faster.
"""
from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time

import numpy as np
from common import ROOT, machine

from sdfc.animation import Sequence
from sdfc.compiler import pipeline
from sdfc.compiler.frame import frame_spec
from sdfc.runtime.library import Runtime

SCENES = ("anim_turntable", "anim_bouncing_ball", "anim_flythrough")


def static_build(seq: Sequence, frame: int):
    scene = dataclasses.replace(seq.scene(frame), animation=None)
    return scene, pipeline.compile_scene(scene, seq.plan, use_cache=False)


def frame_cost(rt, seq: Sequence, frames, runs: int):
    """(parameterized s, static s) per frame: medians of interleaved runs over ``frames``."""
    param_specs, static_specs, keep = [], [], []
    s = seq.settings
    for k in frames:
        param_specs.append(frame_spec(seq.compiled(), s.width, s.height, scene=seq.scene(k)))
        scene, cs = static_build(seq, k)
        keep.append(cs)
        static_specs.append(frame_spec(cs, s.width, s.height))
        a = rt.render(param_specs[-1], threads=1).rgb
        b = rt.render(static_specs[-1], threads=1).rgb
        if not np.array_equal(a, b):
            raise SystemExit(f"{seq.path} frame {k}: the parameterized frame differs from the static one")
    tp, ts = [], []
    for _ in range(runs):
        for specs, out in ((param_specs, tp), (static_specs, ts)):
            t0 = time.process_time()
            for spec in specs:
                rt.render(spec, threads=1)
            out.append((time.process_time() - t0) / len(specs))
    return statistics.median(tp), statistics.median(ts)


def sequence_cost(path, n: int, size: dict, sample: int):
    """(one compile s, per-frame recompiles s, compiles counted) for n frames end to end;
    the recompiling baseline is timed on ``sample`` evenly spaced frames and scaled to n
    (every frame of it costs the same work: evaluate, compile, render)."""
    t0 = time.process_time()
    before = pipeline.COMPILES[0]
    seq = Sequence(path, use_cache=False, **size)
    for k in range(n):
        seq.render_frame(k, threads=1)
    once = time.process_time() - t0
    compiles = pipeline.COMPILES[0] - before
    rt = Runtime.load()
    picked = sorted({k * n // sample for k in range(sample)})
    t0 = time.process_time()
    for k in picked:
        scene, cs = static_build(seq, k)
        rt.render(frame_spec(cs, scene.settings.width, scene.settings.height), threads=1)
    each = (time.process_time() - t0) * n / len(picked)
    return once, each, compiles


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--frames", type=int, default=48)
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=240)
    ap.add_argument("--samples", type=int, default=2)
    ap.add_argument("--seq-width", type=int, default=160)
    ap.add_argument("--seq-height", type=int, default=120)
    ap.add_argument("--seq-samples", type=int, default=1)
    ap.add_argument("--recompile-frames", type=int, default=48,
                    help="time the recompiling baseline on this many of the frames, scaled to --frames")
    ap.add_argument("--only", help="comma-separated scene names")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "animation.md"))
    args = ap.parse_args()
    if args.runs < 3:
        ap.error("--runs must be at least 3")
    size = dict(width=args.width, height=args.height, samples=args.samples)
    rt = Runtime.load()
    rows = []
    for name in SCENES:
        if args.only and name not in args.only.split(","):
            continue
        path = ROOT / "examples" / f"{name}.sdf"
        seq = Sequence(path, **size)
        n = len(seq.frames)
        frames = sorted({0, n // 3, 2 * n // 3})
        tp, ts = frame_cost(rt, seq, frames, args.runs)
        print(f"{name}: frame {tp:.4f} s vs static {ts:.4f} s ({tp / ts - 1:+.1%})", flush=True)
        once, each, compiles = sequence_cost(path, args.frames, dict(
            width=args.seq_width, height=args.seq_height, samples=args.seq_samples),
            min(args.recompile_frames, args.frames))
        slots = len(seq.compiled().params) if seq.compiled().params else 0
        rows.append((name, seq.plan.layout, slots, tp, ts, once, each, compiles))
        print(f"{name}: frame {tp:.3f} s vs static {ts:.3f} s ({tp / ts - 1:+.1%}); "
              f"{args.frames} frames {once:.2f} s vs {each:.2f} s recompiling ({each / once:.1f}x), "
              f"{compiles} compile(s)", flush=True)
    lines = [
        "# Animation: per-frame parameters against static frames, one compile against one per frame",
        "",
        f"Machine: {machine()}. `python bench/animation.py --runs {args.runs} --frames {args.frames} "
        f"--width {args.width} --height {args.height} --samples {args.samples} --seq-width {args.seq_width} "
        f"--seq-height {args.seq_height} --seq-samples {args.seq_samples} --recompile-frames "
        f"{args.recompile_frames}`, measured "
        f"{time.strftime('%Y-%m-%d')}. One thread, CPU time (the machine is a shared 2-core VM).",
        "",
        f"**frame** ({args.width}x{args.height}, {args.samples}x{args.samples} samples): seconds per frame "
        "(mean over frames 0, n/3, 2n/3 of the script's range), "
        f"median of {args.runs} interleaved runs; the parameterized frames are bit-identical to the "
        "static ones. Goal: at most 15% slower.",
        f"**sequence** ({args.seq_width}x{args.seq_height}, {args.seq_samples}x{args.seq_samples} samples): "
        f"{args.frames} frames end to end (evaluate + compile + render, no kernel cache), "
        f"one run each; the recompiling baseline timed on {min(args.recompile_frames, args.frames)} evenly "
        f"spaced frames and scaled to {args.frames}. Goal: at least 5x faster.",
        "",
        "| scene | layout | slots | frame s (params) | frame s (static) | cost | sequence s (one compile) "
        "| sequence s (recompile each) | speedup | compiles |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, layout, slots, tp, ts, once, each, compiles in rows:
        lines.append(f"| {name} | {layout} | {slots} | {tp:.4f} | {ts:.4f} | {tp / ts - 1:+.1%} | {once:.2f} "
                     f"| {each:.2f} | {each / once:.1f}x | {compiles} |")
    with open(args.out, "w", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
