"""Per paper scene at 640x480 (2x2 samples): compile ms, render Mpix/s on 1 thread and on
all threads, and the ratio to the paper's best single-thread time on this machine type.

    python bench/seed_scenes.py [--runs 3] [--out bench/results/seed_scenes.md]

Render times are medians of --runs renders of the compiled scene (the paper's figures
are whole-process; its start-up, JSON load and PPM write cost about 7 ms of them); the
single-thread one is the process's CPU time, which other load on a shared machine
moves less than wall time, the all-threads one wall time. The
whole-process column runs `sdfc render` once per scene, Python start-up included.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

from common import ROOT, machine, median_cpu_time, median_time, paper_times, seed_scenes

from sdfc.compiler import pipeline, decider
from sdfc.compiler.frame import frame_spec
from sdfc.language import files, load
from sdfc.runtime.library import Runtime


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "seed_scenes.md"))
    ap.add_argument("--only", help="comma-separated scene names")
    args = ap.parse_args()
    rt = Runtime.load()
    paper = paper_times()
    rows = []
    W, H = 640, 480
    cores = os.cpu_count()
    for path in seed_scenes():
        name = path.stem
        if args.only and name not in args.only.split(","):
            continue
        scene = load(str(path))
        plan = decider.plan_layout(scene, W, H)
        t0 = time.perf_counter()
        cs = pipeline.compile_scene(scene, plan, use_cache=False)  # cold: the kernel cache is off
        compile_ms = (time.perf_counter() - t0) * 1e3
        spec = frame_spec(cs, W, H)
        t1 = median_cpu_time(lambda: rt.render(spec, threads=1), args.runs)
        tn = median_time(lambda: rt.render(spec, threads=cores), args.runs)
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "sdfc", "render", str(path), "-o", os.path.join(tmp, "x.png"),
                            "--threads", "1", "--quiet"], check=True, cwd=tmp)
            whole = time.perf_counter() - t0
        best = paper.get(name, {}).get("best")
        rows.append((name, plan.layout, compile_ms, W * H / t1 / 1e6, W * H / tn / 1e6, t1, whole, best))
        print(f"{name:34s} {plan.layout:6s} compile {compile_ms:6.1f} ms  1T {t1:6.3f} s  "
              f"{cores}T {tn:6.3f} s  whole {whole:6.3f} s  paper best {best} s", flush=True)
    lines = [
        "# Paper scenes: sdfc against the paper's renderer",
        "",
        f"Machine: {machine()}. 640x480, 2x2 samples. Median of {args.runs} renders (1T: CPU time; "
        f"{cores}T and whole process: wall time); "
        "speedup = paper's best single-thread whole-process time / sdfc's single-thread render time "
        "(and / sdfc's whole-process time including Python start-up and JIT compile).",
        "",
        f"| scene | layout | compile ms | Mpix/s 1T | Mpix/s {cores}T | render 1T s | whole process 1T s | paper best s | speedup (render) | speedup (whole) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, layout, cms, m1, mn, t1, whole, best in rows:
        sp = f"{best / t1:.2f}x" if best else "-"
        spw = f"{best / whole:.2f}x" if best else "-"
        lines.append(f"| {name} | {layout} | {cms:.0f} | {m1:.2f} | {mn:.2f} | {t1:.3f} | {whole:.3f} | {best} | {sp} | {spw} |")
    os.makedirs(os.path.dirname(args.out), exist_ok=True)
    files.write_text(args.out, "\n".join(lines) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
