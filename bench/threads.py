"""Per paper scene: the render on 1 thread against 2 (or --threads N) threads, by wall and CPU time.

    python bench/threads.py [--runs 7] [--size 640x480] [--threads 2] [--only a,b] [--out FILE]

Each scene is compiled once with the decider's plan; then 1-thread and N-thread renders
take turns, --runs of each, and the table gives medians of:

- wall 1T / wall NT: the speedup (goal: >= 1.85 at 2 threads, issue 16);
- CPU NT / CPU 1T: the work the N-thread render does, all threads' CPU time summed,
  against the one thread's (1.00 = no work added by sharing: cache traffic, false
  sharing and waiting would push it up);
- busy: CPU NT / (N x wall NT), how much of the wall time the N threads ran (a tail of
  unequal last tiles, or another process on the cores, lowers it).

The machine is shared: the load average is printed per scene and written to the table,
and wall-clock ratios are only meaningful at a load below the core count.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

from common import ROOT, machine, seed_scenes

from sdfc.compiler import pipeline
from sdfc.compiler.frame import frame_spec
from sdfc.language import files, load
from sdfc.runtime.library import Runtime


def load_average() -> float:
    return float(open("/proc/loadavg").read().split()[0])


def measure(rt, spec, threads: int, runs: int):
    walls = {1: [], threads: []}
    cpus = {1: [], threads: []}
    rt.render(spec, threads=threads)  # warm: page in the code and the scratch
    for _ in range(runs):
        for n in (1, threads):
            c0, t0 = time.process_time(), time.perf_counter()
            rt.render(spec, threads=n)
            walls[n].append(time.perf_counter() - t0)
            cpus[n].append(time.process_time() - c0)
    med = {k: statistics.median(v) for k, v in walls.items()}
    cpu = {k: statistics.median(v) for k, v in cpus.items()}
    ratios = [a / b for a, b in zip(walls[1], walls[threads])]  # run by run: drift cancels
    return med, cpu, statistics.median(ratios)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--only", help="comma-separated scene names")
    ap.add_argument("--out", help="write a markdown table here (e.g. bench/results/threads.md)")
    ap.add_argument("--label", default="", help="a line saying which build this is, for the table")
    args = ap.parse_args()
    w, h = (int(x) for x in args.size.split("x"))
    n = args.threads
    rt = Runtime.load()
    rows = []
    for path in seed_scenes():
        name = path.stem
        if args.only and name not in args.only.split(","):
            continue
        scene = load(str(path), width=w, height=h)
        cs = pipeline.compile_scene(scene, pipeline.plan_for(scene))
        spec = frame_spec(cs, w, h)
        la0 = load_average()
        wall, cpu, ratio = measure(rt, spec, n, args.runs)
        la1 = load_average()
        row = (name, cs.plan.layout, cs.plan.target, wall[1], wall[n], ratio, cpu[n] / cpu[1],
               cpu[n] / (n * wall[n]), (la0 + la1) / 2)
        rows.append(row)
        print(f"{name:34s} {row[1]:6s} {row[2]:6s} wall 1T {wall[1]:6.3f} s  {n}T {wall[n]:6.3f} s  "
              f"speedup {ratio:4.2f}x  CPU {n}T/1T {row[6]:4.2f}  busy {row[7]:4.2f}  load {row[8]:.2f}",
              flush=True)
    ratios = [r[5] for r in rows]
    gm = statistics.geometric_mean(ratios) if ratios else float("nan")
    print(f"geometric mean speedup {gm:.3f}x, lowest {min(ratios):.2f}x")
    if args.out:
        lines = [
            f"# Threads: {n} threads against 1 on the paper's scenes",
            "",
            f"Machine: {machine()}; {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}. {w}x{h}, "
            f"2x2 samples, the decider's plan. {args.label}",
            f"Medians of {args.runs} interleaved runs; speedup = median over runs of wall 1T / wall {n}T; "
            f"CPU {n}T/1T = all threads' CPU time over the one thread's; busy = CPU {n}T / ({n} x wall {n}T); "
            "load = the 1-minute load average around the scene (other sessions share the machine).",
            "",
            f"| scene | layout | target | wall 1T s | wall {n}T s | speedup | CPU {n}T/1T | busy | load |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for r in rows:
            lines.append(f"| {r[0]} | {r[1]} | {r[2]} | {r[3]:.3f} | {r[4]:.3f} | {r[5]:.2f}x | {r[6]:.2f} | "
                         f"{r[7]:.2f} | {r[8]:.2f} |")
        lines += ["", f"Geometric mean speedup {gm:.3f}x, lowest {min(ratios):.2f}x."]
        os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
        files.write_text(args.out, "\n".join(lines) + "\n", force=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
