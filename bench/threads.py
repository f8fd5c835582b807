"""Per paper scene: the render on 1 thread against 2 (or --threads N) threads, by wall and CPU time.

    python bench/threads.py [--runs 7] [--size 640x480] [--threads 2] [--only a,b] [--out FILE]
                            [--lib NAME=PATH ...] [--tail]

Each scene is compiled once with the decider's plan; then 1-thread and N-thread renders
take turns, --runs of each (with several --lib runtime builds, every build's pair takes
its turn in each run, so an A/B of two runtimes sees the same drift), and the table
gives medians of:

- speedup: wall 1T / wall NT, run by run (goal: >= 1.85 at 2 threads, issue 16);
- CPU NT/1T: the N-thread render's CPU time, all threads summed, over the one thread's
  (1.00: sharing the frame added no work; cache traffic and false sharing raise it);
- busy: CPU NT / (N x wall NT), how much of the wall time the N threads ran (a tail of
  unequal last tiles, or other processes on the cores, lower it).

``--lib NAME=PATH``: a runtime shared library to time (default: the installed one); an
old build is made from its sources with the flags of runtime/cflags.py.

``--tail``: also renders every tile of each scene on its own (a region render, one
thread) and reports the dearest tile's CPU time, call overhead included, against one
thread's share of the 1-thread render: an upper bound on how long the last tile can
leave the other threads waiting (tiles are claimed one at a time from a counter, so an
idle worker waits at most one tile).

The machine is shared: the load average is printed per scene and written to the table,
and wall-clock ratios are only meaningful at a load below the core count.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

from common import machine, seed_scenes

from sdfc.compiler import pipeline
from sdfc.compiler.frame import frame_spec
from sdfc.language import files, load
from sdfc.runtime.library import Runtime


def load_average() -> float:
    return float(open("/proc/loadavg").read().split()[0])


def measure(libs: dict, spec, threads: int, runs: int) -> dict:
    """lib name -> (wall {1, N}, CPU {1, N}, median speedup), the builds interleaved."""
    walls = {name: {1: [], threads: []} for name in libs}
    cpus = {name: {1: [], threads: []} for name in libs}
    for rt in libs.values():
        rt.render(spec, threads=threads)  # warm: page in the code and the scratch
    for _ in range(runs):
        for name, rt in libs.items():
            for n in (1, threads):
                c0, t0 = time.process_time(), time.perf_counter()
                rt.render(spec, threads=n)
                walls[name][n].append(time.perf_counter() - t0)
                cpus[name][n].append(time.process_time() - c0)
    out = {}
    for name in libs:
        w, c = walls[name], cpus[name]
        ratios = [a / b for a, b in zip(w[1], w[threads])]  # run by run: drift cancels
        out[name] = ({k: statistics.median(v) for k, v in w.items()},
                     {k: statistics.median(v) for k, v in c.items()}, statistics.median(ratios))
    return out


def dearest_tile(rt, spec, tile: int):
    """(tiles, CPU seconds of the dearest tile rendered alone, median tile): each tile
    is the least of two renders (a single render can catch a page fault or a tick)."""
    costs = []
    for y in range(0, spec.height, tile):
        for x in range(0, spec.width, tile):
            region = (x, y, min(tile, spec.width - x), min(tile, spec.height - y))
            best = float("inf")
            for _ in range(2):
                c0 = time.process_time()
                rt.render(spec, threads=1, region=region)
                best = min(best, time.process_time() - c0)
            costs.append(best)
    return len(costs), max(costs), statistics.median(costs)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--only", help="comma-separated scene names")
    ap.add_argument("--out", help="write a markdown table here (e.g. bench/results/threads.md)")
    ap.add_argument("--lib", action="append", default=[], metavar="NAME=PATH",
                    help="a runtime build to time (repeat to compare builds, interleaved)")
    ap.add_argument("--tail", action="store_true", help="also time every tile alone: the dearest tile")
    args = ap.parse_args()
    w, h = (int(x) for x in args.size.split("x"))
    n = args.threads
    libs = {}
    for item in args.lib:
        name, _, path = item.partition("=")
        libs[name] = Runtime(path)
    if not libs:
        libs["installed"] = Runtime.load()
    rows = []
    la_start = load_average()
    for path in seed_scenes():
        name = path.stem
        if args.only and name not in args.only.split(","):
            continue
        scene = load(str(path), width=w, height=h)
        cs = pipeline.compile_scene(scene, pipeline.plan_for(scene))
        spec = frame_spec(cs, w, h)
        la0 = load_average()
        results = measure(libs, spec, n, args.runs)
        la = (la0 + load_average()) / 2
        tail = None
        if args.tail:
            tail = dearest_tile(next(iter(libs.values())), spec, cs.plan.tile)
        for lib, (wall, cpu, ratio) in results.items():
            row = dict(scene=name, lib=lib, layout=cs.plan.layout, target=cs.plan.target, wall1=wall[1],
                       walln=wall[n], speedup=ratio, cpu=cpu[n] / cpu[1], busy=cpu[n] / (n * wall[n]), load=la)
            if tail is not None:
                row.update(tiles=tail[0], dearest=tail[1], median_tile=tail[2], bound=tail[1] / (cpu[1] / n))
            rows.append(row)
            print(f"{name:34s} {lib:10s} {row['layout']:6s} {row['target']:6s} wall 1T {wall[1]:6.3f} s  "
                  f"{n}T {wall[n]:6.3f} s  speedup {ratio:4.2f}x  CPU {n}T/1T {row['cpu']:4.2f}  "
                  f"busy {row['busy']:4.2f}  load {la:.2f}"
                  + (f"  tiles: median {tail[2] * 1e3:.3f} ms, dearest {tail[1] * 1e3:.3f} ms (<= {row['bound']:.2%})"
                     if tail else ""), flush=True)
    summary = []
    for lib in libs:
        mine = [r for r in rows if r["lib"] == lib]
        gm = statistics.geometric_mean([r["speedup"] for r in mine])
        gc = statistics.geometric_mean([r["cpu"] for r in mine])
        summary.append(f"{lib}: geometric mean speedup {gm:.3f}x (lowest {min(r['speedup'] for r in mine):.2f}x), "
                       f"CPU {n}T/1T {gc:.3f}")
        print(summary[-1])
    if args.out:
        lines = [
            f"# Threads: {n} threads against 1 on the paper's scenes",
            "",
            f"Machine: {machine()}; {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; load average "
            f"{la_start:.2f} at the start, {load_average():.2f} at the end. {w}x{h}, 2x2 samples, the "
            f"decider's plan. Medians of {args.runs} runs, 1 and {n} threads"
            + (f" and the builds ({', '.join(libs)})" if len(libs) > 1 else "") + " taking turns; speedup = "
            f"median over runs of wall 1T / wall {n}T; CPU {n}T/1T = all threads' CPU time over the one "
            f"thread's; busy = CPU {n}T / ({n} x wall {n}T); load = the 1-minute load average around the "
            "scene (other sessions share the machine: at a load above the core count, wall ratios say more "
            "about them than about sdfc).",
            "",
            f"| scene | build | layout | target | wall 1T s | wall {n}T s | speedup | CPU {n}T/1T | busy | load |"
            + (" tiles | median tile ms | dearest tile ms | tail bound |" if args.tail else ""),
            "|---|---|---|---|---|---|---|---|---|---|" + ("---|---|---|---|" if args.tail else ""),
        ]
        for r in rows:
            lines.append(f"| {r['scene']} | {r['lib']} | {r['layout']} | {r['target']} | {r['wall1']:.3f} | "
                         f"{r['walln']:.3f} | {r['speedup']:.2f}x | {r['cpu']:.2f} | {r['busy']:.2f} | "
                         f"{r['load']:.2f} |"
                         + (f" {r['tiles']} | {r['median_tile'] * 1e3:.3f} | {r['dearest'] * 1e3:.3f} | {r['bound']:.2%} |"
                            if args.tail else ""))
        lines += [""] + summary
        os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
        files.write_text(args.out, "\n".join(lines) + "\n", force=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
