"""Plan.skip_origin on the paper scenes: mirror and shadow rays leave the object they are
cast from out of their distance when it is convex (docs/numerics.md has the argument).

    python bench/skip_origin.py [--runs 5] [--only sphere_scene,room_scene] [--out bench/results/skip_origin.md]

Per scene, at 640x480 with 2x2 samples and the decider's plan: the counters of a stats
build with the skip off and on (steps per shadow and per mirror ray, all steps; exact),
how the 8-bit images differ (pixels, largest code difference, PSNR of one against the
other and of each against the paper's reference), and the render call's CPU time on one
thread, the two builds alternating, medians of --runs.
"""
from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import machine, seed_scenes  # noqa: E402

import numpy as np  # noqa: E402

from sdfc import api  # noqa: E402
from sdfc.compiler import codegen, pipeline  # noqa: E402
from sdfc.compiler.plan import SKIP_ORIGIN_MAX_OBJECTS  # noqa: E402
from sdfc.compiler.frame import frame_spec  # noqa: E402
from sdfc.image_io import read_image, to_8bit  # noqa: E402
from sdfc.language import files, load  # noqa: E402
from sdfc.runtime.library import Runtime  # noqa: E402

W, H = 640, 480


def psnr(a, b) -> float:
    mse = float(((a.astype(np.float64) - b.astype(np.float64)) ** 2).mean())
    return float("inf") if mse == 0 else 10 * math.log10(255.0 ** 2 / mse)


def per_ray(stats, kind: int, rays: str) -> float:
    return stats["kind_steps"][kind] / max(1, stats[rays])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--only", help="comma-separated scene names")
    ap.add_argument("--out", default="bench/results/skip_origin.md")
    args = ap.parse_args()
    rt = Runtime.load()
    load0 = os.getloadavg()[0]
    rows = []
    for path in seed_scenes():
        name = path.stem
        if args.only and name not in args.only.split(","):
            continue
        scene = api.kernel_scene(load(str(path)))
        plan = pipeline.plan_for(scene, width=W, height=H)  # the decider's, skip_origin as it chose
        if not codegen.has_skip_origin(plan.with_(skip_origin=True)):
            rows.append((name, plan, None))
            print(f"{name:34s} {plan.layout}: the layout has no skip", flush=True)
            continue
        builds = {on: plan.with_(skip_origin=on) for on in (False, True)}
        counters, images, specs = {}, {}, {}
        for on, p in builds.items():
            r = api.render_scene(scene, threads=0, plan=p, stats=True)
            counters[on], images[on] = r.stats, to_8bit(r.rgb)
            specs[on] = frame_spec(pipeline.compile_scene(scene, p), W, H)
        times = {False: [], True: []}
        for _ in range(args.runs):
            for on in (False, True):
                c0 = time.process_time()
                rt.render(specs[on], threads=1)
                times[on].append(time.process_time() - c0)
        ref_path = path.parent.parent / "reference" / f"{name}.png"
        ref = read_image(str(ref_path)) if ref_path.exists() else None
        diff = np.abs(images[True].astype(int) - images[False].astype(int)).max(axis=2)
        row = {
            "shadow": (per_ray(counters[False], 1, "rays_shadow"), per_ray(counters[True], 1, "rays_shadow")),
            "mirror": (per_ray(counters[False], 2, "rays_reflection"), per_ray(counters[True], 2, "rays_reflection")),
            "steps": (counters[False]["steps"], counters[True]["steps"]),
            "px": int((diff > 0).sum()), "max": int(diff.max()), "psnr": psnr(images[True], images[False]),
            "ref": (psnr(images[False], ref), psnr(images[True], ref)) if ref is not None else None,
            "time": (statistics.median(times[False]), statistics.median(times[True])),
        }
        rows.append((name, plan, row))
        print(f"{name:34s} {row}", flush=True)
    lines = ["# Mirror and shadow rays skip their own convex object (`python bench/skip_origin.py`)", "",
             f"Machine: {machine()}; load average {load0:.1f} at the start, {os.getloadavg()[0]:.1f} at the end. "
             f"640x480, 2x2 samples, the decider's plan with Plan.skip_origin off and on. Steps: exact counters "
             f"of a stats build. Images: 8-bit (the paper's linear conversion). Time: the render call's CPU "
             f"time on one thread, the two builds alternating, median of {args.runs}.", "",
             "| scene | layout | target | default | shadow steps/ray off -> on | mirror steps/ray off -> on | all steps off -> on "
             "| pixels that differ | largest code difference | on vs off dB | reference dB off -> on "
             "| render s off -> on | speedup |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    speedups = []
    for name, plan, row in rows:
        if row is None:
            lines.append(f"| {name} | {plan.layout} | {plan.target} | - | (no skip in this layout) "
                         "| | | | | | | | |")
            continue
        sp = row["time"][0] / row["time"][1]
        speedups.append(sp)
        ref = f"{row['ref'][0]:.2f} -> {row['ref'][1]:.2f}" if row["ref"] else "-"
        same = "inf" if math.isinf(row["psnr"]) else f"{row['psnr']:.1f}"
        lines.append(
            f"| {name} | {plan.layout} | {plan.target} | {'on' if plan.skip_origin else 'off'} "
            f"| {row['shadow'][0]:.2f} -> {row['shadow'][1]:.2f} "
            f"| {row['mirror'][0]:.2f} -> {row['mirror'][1]:.2f} "
            f"| {row['steps'][0] / 1e6:.1f}M -> {row['steps'][1] / 1e6:.1f}M | {row['px']} | {row['max']} "
            f"| {same} | {ref} | {row['time'][0]:.3f} -> {row['time'][1]:.3f} | {sp:.2f}x |")
    chosen = [sp for (_, plan, row), sp in zip([r for r in rows if r[2] is not None], speedups) if plan.skip_origin]
    if speedups:
        lines += ["", f"Speedup with the skip forced on: geometric mean {statistics.geometric_mean(speedups):.3f}x "
                  f"(lowest {min(speedups):.2f}x, highest {max(speedups):.2f}x). The decider turns it on up to "
                  f"{SKIP_ORIGIN_MAX_OBJECTS} objects (\"default\"; compiler/decider.choose_skip_origin)"
                  + (f": over those scenes {statistics.geometric_mean(chosen):.3f}x, the others unchanged."
                     if chosen else ".")]
    files.write_text(args.out, "\n".join(lines) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
