"""What accuracy costs in time: every accuracy knob of every study scene, against ground truth.

    python bench/accuracy.py                 # the full study (about an hour on 2 cores)
    python bench/accuracy.py --report-only   # tables and plots again from accuracy.json

For each scene: the ground truth (sdfc/accuracy.py: f64, thresholds 1e-7, no step
cap, 8 x 8 midpoint samples) is rendered once and kept as a float EXR in
bench/results/truth/; the matched reference is rendered each time. Then every setting
of every knob, one at a time from the scene's own settings, and every quality preset
is rendered on one thread: median time of --runs interleaved renders, error against
both references, and steps and step-capped rays from a stats build. Writes
bench/results/accuracy.json (every number), accuracy.md (tables) and one PNG per knob
(error against time, Pareto front marked) under bench/results/accuracy/. A last table
times f64 kernels at 4 and 8 lanes against f32 at 8 (what one ymm holds, and two).
"""
from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

from common import ROOT, machine

from sdfc import accuracy as A
from sdfc import image_io
from sdfc.language import files, load
from sdfc.language.quality import PRESETS

RESULTS = ROOT / "bench" / "results"
SCENES = {  # short name -> example script
    "basic": "example_scene0.sdf",
    "room": "room_scene.sdf",
    "box": "vec_box_scene.sdf",
    "massive": "massive_scene.sdf",
    "grazing": "grazing.sdf",
}
PSNR_CAP = 100.0  # identical images: shown as "> 100" and plotted at 100 dB


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def reference_images(name: str, scene, fresh: bool, threads: int):
    """Ground truth (kept in truth/, rendered when missing or ``fresh``) and the matched
    reference (cheap: rendered every time, not kept)."""
    s = scene.settings
    folder = RESULTS / "truth"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}_{s.width}x{s.height}.exr"
    if path.exists() and not fresh:
        truth = image_io.read_image(str(path), float_pixels=True)
    else:
        t0 = time.perf_counter()
        truth = A.render_truth(scene, threads=threads)
        image_io.write_image(str(path), truth)
        log(f"  {path.relative_to(ROOT)}: {time.perf_counter() - t0:.1f} s")
    return truth, A.render_matched_reference(scene, threads=threads)


def row_of(m: A.Measurement, truth, matched, default_ms: float) -> dict:
    ch = m.config.change_dict
    e = A.image_error(m.rgb, truth)
    row = {
        "knob": m.config.knob, "setting": m.config.label, "changes": ch,
        "ms": m.ms, "times_ms": [t * 1e3 for t in m.times], "ratio": m.ms / default_ms,
        "wall_ms": m.wall_ms, "plan": m.plan,
        "psnr": e.psnr, "max_abs": e.max_abs, "share_off": e.share_off,
        "steps_per_ray": m.steps_per_ray, "primary_steps_per_ray": m.primary_steps_per_ray,
        "rays": m.rays, "exhausted": m.exhausted,
    }
    if A.has_matched_error(ch):
        em = A.image_error(m.rgb, matched)
        row.update(psnr_matched=em.psnr, max_abs_matched=em.max_abs, share_off_matched=em.share_off)
    return row


def study_scene(name: str, args) -> dict:
    path = ROOT / "examples" / SCENES[name]
    scene = load(str(path), width=args.width, height=args.height)
    log(f"{name}: {path.name}")
    truth, matched = reference_images(name, scene, args.fresh_truth, args.truth_threads)
    knobs = [A.knob(k) for k in args.knobs.split(",")] if args.knobs else A.KNOBS
    presets = {k: v for k, v in PRESETS.items() if k != "default"}
    configs = A.sweep_configs(scene, knobs, short=args.short, presets=presets)
    t0 = time.perf_counter()
    ms = A.measure_all(scene, configs, args.runs, threads=1, progress=log)
    default_ms = ms[0].ms
    rows = [row_of(m, truth, matched, default_ms) for m in ms]
    log(f"  {len(configs)} settings in {time.perf_counter() - t0:.0f} s")
    return {"scene": name, "file": f"examples/{SCENES[name]}", "rows": rows,
            "settings": {k: getattr(scene.settings, k) for k in ("samples", "pattern", "max_distance",
                                                                   "hit_epsilon", "max_steps", "precision")}}


def study_widths(name: str, args) -> dict:
    """CPU ms of f32 at 8 and 16 lanes (one and two ymm) and f64 at 4 and 8 (one and two
    ymm of doubles), interleaved like the sweep."""
    from sdfc.runtime.library import Runtime

    scene = load(str(ROOT / "examples" / SCENES[name]), width=args.width, height=args.height)
    f64 = scene.with_settings(precision="f64")
    cases = {"f32/w8": (scene, 8), "f32/w16": (scene, 16), "f64/w4": (f64, 4), "f64/w8": (f64, 8)}
    rt = Runtime.load()
    # (compiled scene, spec): the compiled scene owns the machine code the spec points at.
    frames = {k: A.compile_frame(sc, width=w) for k, (sc, w) in cases.items()}
    times = {k: [] for k in cases}
    for _ in range(args.runs):
        for k, (_, spec) in frames.items():
            c0 = time.process_time()
            rt.render(spec, threads=1)
            times[k].append(time.process_time() - c0)
    out = {k: statistics.median(v) * 1e3 for k, v in times.items()}
    log(f"{name}: " + ", ".join(f"{k} {v:.0f} ms" for k, v in out.items()))
    return {"scene": name, "plan": frames["f32/w8"][0].plan.layout, **out}


# -- the report -------------------------------------------------------------------------


def fmt_psnr(p) -> str:
    if p is None:
        return "—"
    return f"> {PSNR_CAP:.0f}" if p > PSNR_CAP else f"{p:.1f}"


def capped(p: float) -> float:
    return min(p, PSNR_CAP)


def fmt_share(x) -> str:
    return "—" if x is None else f"{100 * x:.2f}%"


def scene_table(study: dict) -> list:
    lines = [
        "| knob | setting | CPU ms | × default | PSNR | max err | > 1/255 | PSNR matched | > 1/255 matched "
        "| steps/ray | capped rays |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in study["rows"]:
        lines.append(
            f"| {r['knob']} | {r['setting']} | {r['ms']:.0f} | {r['ratio']:.2f} | {fmt_psnr(r['psnr'])} "
            f"| {r['max_abs']:.3f} | {fmt_share(r['share_off'])} | {fmt_psnr(r.get('psnr_matched'))} "
            f"| {fmt_share(r.get('share_off_matched'))} | {r['steps_per_ray']:.1f} | {r['exhausted']:,} |")
    return lines


def summary_table(studies: list) -> list:
    """Per knob setting: geometric-mean time ratio and mean PSNR change across scenes."""
    keyed = {}
    for st in studies:
        base = st["rows"][0]
        for r in st["rows"][1:]:
            k = (r["knob"], r["setting"])
            d_t = capped(r["psnr"]) - capped(base["psnr"])
            d_m = None
            if "psnr_matched" in r:
                d_m = capped(r["psnr_matched"]) - capped(base["psnr_matched"])
            keyed.setdefault(k, []).append((st["scene"], r["ratio"], d_t, d_m))
    lines = [
        "| knob | setting | scenes | time × default (geo-mean) | ΔPSNR vs truth, dB (mean) "
        "| ΔPSNR matched, dB (mean) | worst scene (ΔPSNR matched) |",
        "| --- | --- | ---: | ---: | ---: | ---: | --- |",
    ]
    for (knob, setting), vals in keyed.items():
        geo = math.exp(sum(math.log(v[1]) for v in vals) / len(vals))
        dt = sum(v[2] for v in vals) / len(vals)
        dms = [v for v in vals if v[3] is not None]
        dm = f"{sum(v[3] for v in dms) / len(dms):+.1f}" if dms else "—"
        worst = min(dms, key=lambda v: v[3]) if dms else None
        w = f"{worst[0]} {worst[3]:+.1f}" if worst else "—"
        lines.append(f"| {knob} | {setting} | {len(vals)} | {geo:.2f} | {dt:+.1f} | {dm} | {w} |")
    return lines


def write_report(data: dict) -> None:
    meta, studies = data["meta"], data["studies"]
    lines = [
        "# Accuracy against time",
        "",
        f"Made by `{meta['command']}` on {meta['machine']}, {meta['date']}.",
        f"Images are {meta['width']}x{meta['height']} (reduced from the paper's 640x480 so the sweep "
        f"finishes in reasonable time); every time is the median of {meta['runs']} single-thread renders of "
        "the compiled frame, interleaved over all settings of a scene, measured as the process's CPU time "
        "(the machine is shared with other test runs: CPU time moves far less with their load than wall "
        "time, which accuracy.json keeps too; ratios measured in one run mean more than absolute "
        "milliseconds). Prose: [docs/accuracy.md](../../docs/accuracy.md).",
        "",
        "- **PSNR**, **max err**, **> 1/255**: against the ground truth (f64, hit and shadow thresholds "
        "1e-7 of t, no step cap, 8 x 8 midpoint samples, 10 x max_distance, reflection depth 8; "
        "bench/results/truth/*.exr), on displayed values (linear RGB clipped to [0, 1]).",
        "- **matched**: against the same converged render at the scene's own samples, pattern and "
        "max_distance: what the marching and shading knobs cost without the aliasing of the sample "
        "pattern or the scene's far limit (not defined for rows that change those).",
        "- **steps/ray**: march steps over all rays (primary, shadow, mirror); **capped rays**: rays "
        "that ran out of max_steps.",
        "",
        "## Summary across scenes",
        "",
        "ΔPSNR is the change from the scene's default settings (positive: closer to the reference); "
        f"a PSNR above {PSNR_CAP:.0f} dB counts as {PSNR_CAP:.0f}.",
        "",
        *summary_table(studies),
        "",
        "Plots of error against time per knob, with each scene's Pareto front over all settings: "
        + ", ".join(f"[{k.name}](accuracy/{k.name}.png)" for k in A.KNOBS) + ", [presets](accuracy/preset.png).",
        "",
    ]
    if data.get("widths"):
        lines += [
            "## Lanes per loop, f32 and f64",
            "",
            "CPU ms at the scene's default settings, one thread, median of interleaved runs. A ymm holds 8 "
            "floats or 4 doubles; 16 f32 or 8 f64 lanes are two ymm per value, two independent march "
            "chains per loop. The decider's ray layout takes two chains (f32 16, f64 8), the mixed layout "
            "(massive) one register (f32 8, f64 4).",
            "",
            "| scene | f32, 8 | f32, 16 | f64, 4 | f64, 8 | f32 16 ÷ 8 | f64 8 ÷ 4 | f64 ÷ f32 (decider's widths) |",
            "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
        ]
        for w in data["widths"]:
            two = w["plan"] == "ray"
            f32, f64 = (w["f32/w16"], w["f64/w8"]) if two else (w["f32/w8"], w["f64/w4"])
            lines.append(f"| {w['scene']} ({w['plan']}) | {w['f32/w8']:.0f} | {w['f32/w16']:.0f} | {w['f64/w4']:.0f} "
                         f"| {w['f64/w8']:.0f} | {w['f32/w16'] / w['f32/w8']:.2f} | {w['f64/w8'] / w['f64/w4']:.2f} "
                         f"| {f64 / f32:.2f} |")
        lines.append("")
    for st in studies:
        base = st["rows"][0]
        lines += [
            f"## {st['scene']} ({st['file']})",
            "",
            f"Default: {base['ms']:.0f} ms CPU ({base['wall_ms']:.0f} ms wall), plan {base['plan']}, PSNR {fmt_psnr(base['psnr'])} dB against the truth, "
            f"{fmt_psnr(base.get('psnr_matched'))} dB against the matched reference, "
            f"{base['steps_per_ray']:.1f} steps per ray.",
            "",
            *scene_table(st),
            "",
        ]
    files.write_text(str(RESULTS / "accuracy.md"), "\n".join(lines))


def write_plots(data: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    studies = data["studies"]
    folder = RESULTS / "accuracy"
    folder.mkdir(parents=True, exist_ok=True)
    for knob in [k.name for k in A.KNOBS] + ["preset"]:
        rows_kinds = [("psnr", "PSNR vs truth, dB")]
        if knob not in ("sampling", "max_distance", "preset"):
            rows_kinds.append(("psnr_matched", "PSNR vs matched ref, dB"))
        fig, axes = plt.subplots(len(rows_kinds), len(studies), figsize=(3.2 * len(studies), 2.8 * len(rows_kinds)),
                                 squeeze=False, constrained_layout=True)
        for col, st in enumerate(studies):
            for row, (key, ylabel) in enumerate(rows_kinds):
                ax = axes[row][col]
                # The reference preset (tens of times the default) would squash every other
                # knob's points into the left of the axis; it has its own plot.
                rows = [r for r in st["rows"] if key in r
                        and (knob == "preset" or r["setting"] != "reference")]
                pts = [(r["ms"], capped(r[key])) for r in rows]
                front = A.pareto_front(pts)
                ax.scatter([p[0] for p in pts], [p[1] for p in pts], s=6, c="#c8c8c8", zorder=1)
                fx = [pts[i][0] for i in front]
                fy = [pts[i][1] for i in front]
                ax.step(fx, fy, where="post", color="#888888", lw=0.8, ls="--", zorder=2)
                mine = [(r, p, i in front) for i, (r, p) in enumerate(zip(rows, pts))
                        if r["knob"] in (knob, "default")]
                for r, p, on_front in mine:
                    is_def = r["knob"] == "default"
                    ax.scatter([p[0]], [p[1]], s=28 if is_def else 16, marker="*" if is_def else "o",
                               c="black" if is_def else ("#d62728" if on_front else "#1f77b4"), zorder=3)
                    ax.annotate("default" if is_def else r["setting"].replace(f"{knob}=", ""), p, fontsize=5.5,
                                xytext=(2, 2), textcoords="offset points")
                ax.set_xscale("log")
                ax.xaxis.set_minor_formatter(NullFormatter())
                ax.tick_params(labelsize=6)
                if row == 0:
                    ax.set_title(st["scene"], fontsize=8)
                if row == len(rows_kinds) - 1:
                    ax.set_xlabel("CPU ms, 1 thread", fontsize=7)
                if col == 0:
                    ax.set_ylabel(ylabel, fontsize=7)
        fig.suptitle(f"{knob}: red = on the Pareto front (dashed), star = default", fontsize=8)
        fig.savefig(folder / f"{knob}.png", dpi=72, pil_kwargs={"optimize": True})
        plt.close(fig)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default=",".join(SCENES), help="comma-separated: " + ", ".join(SCENES))
    ap.add_argument("--knobs", help="comma-separated subset of: " + ", ".join(A.KNOB_NAMES))
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=240)
    ap.add_argument("--runs", type=int, default=5, help="timed renders per setting (median)")
    ap.add_argument("--short", action="store_true", help="the short sweep of sdfc tradeoff")
    ap.add_argument("--truth-threads", type=int, default=0, help="threads for the ground truth (0: all)")
    ap.add_argument("--fresh-truth", action="store_true", help="render the references again")
    ap.add_argument("--only", choices=("sweep", "widths"),
                    help="run one part and keep the other's numbers from accuracy.json")
    ap.add_argument("--report-only", action="store_true", help="rewrite tables and plots from accuracy.json")
    args = ap.parse_args()
    out = RESULTS / "accuracy.json"
    names = args.scenes.split(",")
    if args.report_only:
        data = json.loads(out.read_text())
    else:
        data = json.loads(out.read_text()) if args.only else {}
        if args.only != "widths":
            data["studies"] = [study_scene(name, args) for name in names]
            command = "python bench/accuracy.py" + "".join(f" {a}" for a in sys.argv[1:])
            data["meta"] = {"command": command, "machine": machine(), "date": time.strftime("%Y-%m-%d"),
                            "width": args.width, "height": args.height, "runs": args.runs}
        if args.only != "sweep":
            data["widths"] = [study_widths(name, args) for name in names]
        files.write_text(str(out), json.dumps(data, indent=1))
    write_report(data)
    write_plots(data)
    log(f"wrote {(RESULTS / 'accuracy.md').relative_to(ROOT)} and plots in bench/results/accuracy/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
