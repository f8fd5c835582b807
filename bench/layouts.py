"""Per paper scene and image size: render time of every layout, speedup over scalar, and
whether the decider's choice was within 5% of the fastest (the paper's Figure 1).

    python bench/layouts.py [--runs 5] [--sizes 160x120,640x480] [--only a,b] [--decide measure]

Single thread; each time is the median of --runs renders of an already compiled scene
(compile excluded; the layouts take turns run after run), measured as the process's CPU
time so that other load on a shared machine inflates it less than wall time would. Writes bench/results/layouts.md (table),
layouts.png (bar chart) and layouts.json (raw times, which the decider's static rules
were fitted to).
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time

from common import ROOT, machine, seed_scenes

from sdfc.compiler import pipeline, decider
from sdfc.compiler.frame import frame_spec
from sdfc.compiler.layouts import NAMES as LAYOUTS
from sdfc.language import files, load
from sdfc.runtime.library import Runtime

RESULTS = ROOT / "bench" / "results"
TOLERANCE = 0.05


def measure(rt, scene, layouts, runs: int) -> dict:
    """Median CPU seconds per layout; the layouts take turns, run after run, so that the
    machine's drift (other load, clock) falls on all of them alike."""
    s = scene.settings
    specs = {}
    for layout in layouts:
        cs = pipeline.compile_scene(scene, decider.plan_layout(scene, s.width, s.height, layout=layout))
        specs[layout] = (cs, frame_spec(cs, s.width, s.height))
        rt.render(specs[layout][1], threads=1)  # warm: page in the code and the scratch
    times = {layout: [] for layout in layouts}
    for _ in range(runs):
        for layout in layouts:
            t0 = time.process_time()
            rt.render(specs[layout][1], threads=1)
            times[layout].append(time.process_time() - t0)
    return {layout: statistics.median(ts) for layout, ts in times.items()}


def run_cases(args):
    rt = Runtime.load()
    sizes = [tuple(int(x) for x in sz.split("x")) for sz in args.sizes.split(",")]
    out = []
    for path in seed_scenes():
        name = path.stem
        if args.only and name not in args.only.split(","):
            continue
        for w, h in sizes:
            scene = load(str(path), width=w, height=h)
            runs = args.runs if w * h <= 160 * 120 else max(1, args.runs - 2)
            times = measure(rt, scene, args.layouts.split(","), runs)
            plan = decider.plan_layout(scene, w, h, decide=args.decide)
            case = {"scene": name, "width": w, "height": h, "times": times, "choice": plan.layout,
                    "reasons": list(plan.reasons)}
            out.append(case)
            best = min(times, key=times.get)
            print(f"{name:34s} {w}x{h}  " + "  ".join(f"{k} {v * 1e3:8.1f} ms" for k, v in times.items())
                  + f"  best {best}, decider {plan.layout}", flush=True)
    return out


def within(case) -> bool:
    t = case["times"]
    return t[case["choice"]] <= min(t.values()) * (1 + TOLERANCE)


def write_markdown(cases, path, decide: str) -> None:
    layouts = [lay for lay in LAYOUTS if lay in cases[0]["times"]]
    hits = sum(within(c) for c in cases)
    lines = [
        "# Layouts: render time per paper scene and size",
        "",
        f"Machine: {machine()}. Single thread, 2x2 samples; render only (compile excluded), "
        "CPU seconds of the render call, median of several runs. Speedup is over the scalar layout. "
        f"The decider ran with `--decide {decide}`; 'ok' means its choice is within "
        f"{TOLERANCE:.0%} of the fastest layout.",
        "",
        "| scene | size | " + " | ".join(f"{lay} ms" for lay in layouts) + " | "
        + " | ".join(f"{lay} speedup" for lay in layouts if lay != "scalar")
        + " | fastest | decider | ok |",
        "|---|---|" + "---|" * (2 * len(layouts) - ("scalar" in layouts)) + "---|---|---|",
    ]
    for c in cases:
        t = c["times"]
        best = min(t, key=t.get)
        cells = [f"{t[lay] * 1e3:.1f}" for lay in layouts]
        sp = [f"{t['scalar'] / t[lay]:.2f}x" if "scalar" in t else "-" for lay in layouts if lay != "scalar"]
        ok = "yes" if within(c) else f"no (+{t[c['choice']] / t[best] - 1:.0%})"
        lines.append(f"| {c['scene']} | {c['width']}x{c['height']} | " + " | ".join(cells + sp)
                     + f" | {best} | {c['choice']} | {ok} |")
    lines += ["", f"Decider within {TOLERANCE:.0%} of the fastest in {hits} of {len(cases)} cases "
              f"({hits / len(cases):.0%}).", ""]
    if "ray" in layouts and "mixed" in layouts:
        close = sum(abs(c["times"]["ray"] - c["times"]["mixed"]) <= TOLERANCE * min(c["times"]["ray"], c["times"]["mixed"])
                    for c in cases)
        lines += [f"Ray and mixed are within {TOLERANCE:.0%} of each other in {close} of {len(cases)} cases, "
                  "which is about the run-to-run spread on this shared machine: there the choice between "
                  "them matters little, and the rules pick mixed only where it was ahead at both sizes (many objects).", ""]
    misses = [c for c in cases if not within(c)]
    if misses:
        lines.append("Misses:")
        lines.append("")
        for c in misses:
            t = c["times"]
            best = min(t, key=t.get)
            lines.append(f"- {c['scene']} {c['width']}x{c['height']}: chose {c['choice']} "
                         f"({t[c['choice']] * 1e3:.1f} ms), fastest {best} ({t[best] * 1e3:.1f} ms); "
                         f"decider said: {'; '.join(c['reasons'][:1])}")
        lines.append("")
    files.write_text(str(path), "\n".join(lines))


def write_chart(cases, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    layouts = [lay for lay in LAYOUTS if lay in cases[0]["times"] and lay != "scalar"]
    sizes = sorted({(c["width"], c["height"]) for c in cases})
    fig, axes = plt.subplots(len(sizes), 1, figsize=(12, 4.2 * len(sizes)), squeeze=False)
    colors = {"object": "#4c72b0", "ray": "#dd8452", "mixed": "#55a868"}
    for ax, size in zip(axes[:, 0], sizes):
        cs = [c for c in cases if (c["width"], c["height"]) == size]
        x = np.arange(len(cs))
        bw = 0.8 / len(layouts)
        for i, lay in enumerate(layouts):
            sp = [c["times"]["scalar"] / c["times"][lay] for c in cs]
            bars = ax.bar(x + (i - (len(layouts) - 1) / 2) * bw, sp, bw, label=lay, color=colors.get(lay))
            for bar, c in zip(bars, cs):
                if c["choice"] == lay:
                    ax.annotate("*", (bar.get_x() + bar.get_width() / 2, bar.get_height()),
                                ha="center", va="bottom", fontsize=12)
        ax.set_xticks(x)
        ax.set_xticklabels([c["scene"].replace("_scene", "").replace("_no_reflections", " (no refl.)")
                            for c in cs], rotation=30, ha="right", fontsize=8)
        ax.set_ylabel("speedup over scalar")
        ax.set_title(f"{size[0]}x{size[1]}, single thread (* = decider's choice)")
        ax.axhline(1.0, color="gray", lw=0.5)
        ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.suptitle(f"sdfc layouts on {machine()}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--sizes", default="160x120,640x480")
    ap.add_argument("--only", help="comma-separated scene names")
    ap.add_argument("--layouts", default=",".join(LAYOUTS))
    ap.add_argument("--decide", default="static", choices=("static", "measure"))
    ap.add_argument("--rechoose", action="store_true",
                    help="keep the times in layouts.json, only ask the decider again")
    ap.add_argument("--out", default=str(RESULTS / "layouts"))
    args = ap.parse_args()
    RESULTS.mkdir(parents=True, exist_ok=True)
    raw = ROOT / f"{args.out}.json"
    if args.rechoose:
        cases = json.loads(raw.read_text())["cases"]
        for c in cases:
            scene = load(str(next(p for p in seed_scenes() if p.stem == c["scene"])), width=c["width"], height=c["height"])
            plan = decider.plan_layout(scene, c["width"], c["height"], decide=args.decide)
            c["choice"], c["reasons"] = plan.layout, list(plan.reasons)
    else:
        cases = run_cases(args)
    files.write_text(str(raw), json.dumps({"machine": machine(), "cases": cases}, indent=1))
    write_markdown(cases, ROOT / f"{args.out}.md", args.decide)
    write_chart(cases, ROOT / f"{args.out}.png")
    hits = sum(within(c) for c in cases)
    print(f"decider within {TOLERANCE:.0%} of the fastest in {hits}/{len(cases)} cases; wrote {args.out}.md/.png/.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
