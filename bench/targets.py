"""Per paper scene: render time of each instruction set and vector width, AVX-512 against AVX2.

    python bench/targets.py [--runs 5] [--size 640x480] [--only a,b] [--json bench/results/targets.json]

The candidates are the decider's layout for the scene compiled for avx2 at widths 8 and
16 (16 = two ymm packets per loop, the avx2 default) and for avx512 at 8 (one ymm packet,
EVEX encoding and mask registers) and 16 (one zmm packet). Single thread; each time is
the median of --runs renders of the compiled scene, the process's CPU time, the builds
taking turns run after run so that the shared machine's drift falls on all of them
alike. Every build's image is compared with the avx2 default's (bit for bit, and the
largest difference). Needs an AVX-512 host; writes bench/results/targets.md and
targets.json (the decider's target rule is fitted to it: compiler/decider.py).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import time

from common import ROOT, machine, seed_scenes

from sdfc.compiler import decider, jit, pipeline
from sdfc.compiler.frame import frame_spec
from sdfc.language import files, load
from sdfc.runtime.library import Runtime

RESULTS = ROOT / "bench" / "results"
BUILDS = (("avx2", 8), ("avx2", 16), ("avx512", 8), ("avx512", 16))


def load_average() -> str:
    return open("/proc/loadavg").read().split()[0] if os.path.exists("/proc/loadavg") else "?"


def measure(rt, scene, w: int, h: int, runs: int):
    plan = decider.plan_layout(scene, w, h, target="avx2")
    specs = {}
    for target, width in BUILDS:
        cs = pipeline.compile_scene(scene, plan.with_(target=target, width=width))
        specs[(target, width)] = frame_spec(cs, w, h)
    images = {b: rt.render(spec, threads=1).rgb for b, spec in specs.items()}  # also warms up
    times = {b: [] for b in BUILDS}
    for _ in range(runs):
        for b in BUILDS:
            t0 = time.process_time()
            rt.render(specs[b], threads=1)
            times[b].append(time.process_time() - t0)
    base = images[("avx2", plan.width)]
    same = {b: hashlib.sha256(img.tobytes()).digest() == hashlib.sha256(base.tobytes()).digest()
            for b, img in images.items()}
    diff = {b: float(abs(img - base).max()) for b, img in images.items()}
    return plan, {b: statistics.median(ts) for b, ts in times.items()}, same, diff


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--only", help="comma-separated scene names")
    ap.add_argument("--json", default=str(RESULTS / "targets.json"))
    ap.add_argument("--out", default=str(RESULTS / "targets.md"))
    args = ap.parse_args()
    if not jit.host_has("avx512"):
        print("this host has no AVX-512: nothing to compare", file=sys.stderr)
        return 1
    w, h = (int(x) for x in args.size.split("x"))
    rt = Runtime.load()
    load0 = load_average()
    rows = []
    for path in seed_scenes():
        name = path.stem
        if args.only and name not in args.only.split(","):
            continue
        plan, t, same, diff = measure(rt, load(str(path), width=w, height=h), w, h, args.runs)
        rows.append({"scene": name, "layout": plan.layout, "default_width": plan.width,
                     "seconds": {f"{tg}/w{wd}": s for (tg, wd), s in t.items()},
                     "identical": {f"{tg}/w{wd}": v for (tg, wd), v in same.items()},
                     "max_diff": {f"{tg}/w{wd}": v for (tg, wd), v in diff.items()}})
        base = t[("avx2", plan.width)]
        print(f"{name:34s} {plan.layout:6s} " + "  ".join(
            f"{tg}/w{wd} {s:6.3f} s ({base / s:4.2f}x){'' if same[(tg, wd)] else ' DIFF %.2g' % diff[(tg, wd)]}"
            for (tg, wd), s in t.items()), flush=True)
    load1 = load_average()
    cpu = machine()
    meta = {"machine": cpu, "size": [w, h], "runs": args.runs, "load": [load0, load1],
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}
    if not args.only:
        files.write_text(args.json, json.dumps({"meta": meta, "rows": rows}, indent=1) + "\n", force=True)
        write_table(args.out, meta, rows)
        print(f"wrote {args.out} and {args.json}")
    return 0


def write_table(path: str, meta: dict, rows) -> None:
    keys = [f"{tg}/w{wd}" for tg, wd in BUILDS]
    lines = [
        "# Targets: AVX-512 against AVX2 on the paper's scenes",
        "",
        f"Machine: {meta['machine']}; load average {meta['load'][0]} before, {meta['load'][1]} after; "
        f"{meta['date']}. {meta['size'][0]}x{meta['size'][1]}, 2x2 samples, one thread; each figure is "
        f"the median CPU seconds of {meta['runs']} renders, the four builds taking turns. The layout is "
        "the decider's; the ratio is the avx2 default build's time over the build's (above 1: faster). "
        "'=' marks an image bit-identical to the avx2 default's.",
        "",
        "| scene | layout | " + " | ".join(keys) + " | avx512/w16 vs avx2/w16 |",
        "|---|---|" + "---|" * len(keys) + "---|",
    ]
    ratios = []
    for r in rows:
        s = r["seconds"]
        base = s[f"avx2/w{r['default_width']}"]
        cells = [f"{s[k]:.3f} ({base / s[k]:.2f}x){' =' if r['identical'][k] else ' diff %.2g' % r['max_diff'][k]}"
                 for k in keys]
        ratio = s["avx2/w16"] / s["avx512/w16"]
        ratios.append(ratio)
        lines.append(f"| {r['scene']} | {r['layout']} | " + " | ".join(cells) + f" | {ratio:.2f}x |")
    gm = statistics.geometric_mean(ratios)
    lines += ["", f"Geometric mean of avx2/w16 over avx512/w16: {gm:.3f}x."]
    files.write_text(path, "\n".join(lines) + "\n", force=True)


if __name__ == "__main__":
    sys.exit(main())
