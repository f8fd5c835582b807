"""sdfc tradeoff: a short accuracy sweep on the user's own scene, printed as one table.

The study of docs/accuracy.md, cut down to a few settings per knob at a small image
size: each knob moves alone from the scene's settings (after --quality and --set),
and each row says what that costs in single-thread render time and what it buys in
PSNR against the converged render (app/accuracy.py), so anyone can see the price of
accuracy for their scene before committing to a full-size render.
"""
from __future__ import annotations

import sys
import time

from sdfc.cli.options import add_scene_options, load_scene, plan_overrides

HELP = "time a short sweep of the accuracy settings on a scene and print time against PSNR"

_SIZE = 160  # default width; height keeps the scene's aspect ratio


def add_arguments(p):
    add_scene_options(p)
    p.add_argument("--knob", action="append", default=[], metavar="NAME",
                   help="sweep only this knob (repeatable): hit_epsilon, max_steps, max_distance, sampling, "
                        "normal_method, normal_epsilon, shadow_t_start, shadow_epsilon, t_start, "
                        "reflection_depth, precision")
    p.add_argument("--runs", type=int, default=3, help="timed renders per setting; the median is shown (default 3)")
    p.add_argument("--threads", type=int, default=1, help="render threads (default 1, like the study)")
    p.add_argument("--reference-samples", type=int, default=8, metavar="N",
                   help="the reference render's N x N midpoint samples (default 8)")
    p.add_argument("--no-presets", action="store_true", help="leave the quality presets out of the table")


def _fmt_psnr(p) -> str:
    if p is None:
        return "-"
    return "inf" if p == float("inf") else f"{p:.1f}"


def run(args) -> int:
    from sdfc import accuracy as A
    from sdfc.language.errors import SdfcError
    from sdfc.language.quality import PRESETS

    if args.runs < 1:
        raise SdfcError(f"--runs must be at least 1, got {args.runs}")
    if args.threads < 0:
        raise SdfcError(f"--threads must be >= 0 (0: all cores), got {args.threads}")
    if not 1 <= args.reference_samples <= 64:
        raise SdfcError(f"--reference-samples must be in 1..64, got {args.reference_samples}")
    scene = load_scene(args)
    s = scene.settings
    if args.width is None and args.height is None:
        scene = scene.with_settings(width=_SIZE, height=max(1, round(_SIZE * s.height / s.width)))
    elif args.width is None or args.height is None:
        raise SdfcError("give both --width and --height, or neither (default: 160 wide, the scene's aspect)")
    for name in args.knob:
        if name not in A.KNOB_NAMES:
            raise SdfcError(f"--knob: unknown knob '{name}' (expected {', '.join(A.KNOB_NAMES)})")
    knobs = [A.knob(n) for n in args.knob] if args.knob else A.applicable_knobs(scene)
    presets = {} if args.no_presets or args.knob else {k: v for k, v in PRESETS.items()
                                                      if k in ("draft", "high")}
    configs = A.sweep_configs(scene, knobs, short=True, presets=presets)
    opts = plan_overrides(args)
    opts = {"mode": opts["mode"], "target": opts["target"], "specialize": not args.no_specialize}

    def progress(msg):
        print(msg, file=sys.stderr, flush=True)

    s = scene.settings
    t0 = time.perf_counter()
    progress(f"reference: {args.reference_samples}x{args.reference_samples} samples, f64, "
             f"{s.width}x{s.height} ...")
    truth = A.render_truth(scene, threads=0, samples=args.reference_samples)
    matched = A.render_matched_reference(scene, threads=0)
    progress(f"{len(configs)} settings x ({args.runs} timed + 2) renders ...")
    results = A.measure_all(scene, configs, args.runs, threads=args.threads, **opts)
    # One thread: CPU time, which other processes' load moves least; more: wall time.
    ms = (lambda m: m.ms) if args.threads == 1 else (lambda m: m.wall_ms)
    base = ms(results[0])
    rows = []
    for m in results:
        e = A.image_error(m.rgb, truth)
        em = A.image_error(m.rgb, matched) if A.has_matched_error(m.config.change_dict) else None
        rows.append((m.config.knob, m.config.label, f"{ms(m):.1f}", f"{ms(m) / base:.2f}",
                     _fmt_psnr(e.psnr), _fmt_psnr(em.psnr if em else None), f"{100 * e.share_off:.1f}%",
                     f"{m.steps_per_ray:.1f}", f"{m.exhausted:,}"))
    head = ("knob", "setting", "ms", "x default", "PSNR", "PSNR matched", ">1/255", "steps/ray", "capped")
    widths = [max(len(str(r[i])) for r in rows + [head]) for i in range(len(head))]
    clock = "CPU" if args.threads == 1 else "wall"
    print(f"{scene.source}: {s.width}x{s.height}, {args.threads} thread(s), {clock} ms, median of "
          f"{args.runs}; default {base:.1f} ms")
    print("PSNR: dB against the converged render (f64, thresholds 1e-7, "
          f"{args.reference_samples}x{args.reference_samples} midpoint samples); PSNR matched: against the "
          "converged render at the scene's own samples, pattern and max_distance")
    for r in [head] + rows:
        print("  ".join(str(c).rjust(w) if i >= 2 else str(c).ljust(w) for i, (c, w) in enumerate(zip(r, widths))))
    progress(f"done in {time.perf_counter() - t0:.1f} s")
    return 0
