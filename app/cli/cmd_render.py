"""sdfc render: scene -> image file (format from the extension, written atomically)."""
from __future__ import annotations

import sys
import time

from sdfc.cli.options import add_scene_options, load_scene, plan_overrides

HELP = "render a scene to an image (.png, .exr, .tif, .jpg, .ppm)"


def add_arguments(p):
    add_scene_options(p)
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="output image")
    p.add_argument("--threads", type=int, default=0, help="worker threads (default: all cores)")
    p.add_argument("--stats", action="store_true", help="print ray, step and lane-utilization counters")
    p.add_argument("--timings", action="store_true", help="print the time of every stage")
    p.add_argument("--heatmap", metavar="OUT.png",
                   help="also write the image painted red where packets ran at <= 25%% live lanes (counts on)")
    p.add_argument("--quiet", action="store_true", help="print nothing on success")


class ProgressBar:
    """A one-line bar on a terminal, shown only once a render has run for a second."""

    def __init__(self, stream, delay: float = 1.0, width: int = 30):
        self.stream, self.delay, self.width = stream, delay, width
        self.start = time.perf_counter()
        self.shown = False

    def __call__(self, done: int, total: int) -> None:
        if total <= 0 or time.perf_counter() - self.start < self.delay:
            return
        fill = int(self.width * done / total)
        self.stream.write(f"\rrender [{'#' * fill}{'.' * (self.width - fill)}] {100 * done // total:3d}%")
        self.stream.flush()
        self.shown = True

    def close(self) -> None:
        if self.shown:
            self.stream.write("\r" + " " * (self.width + 16) + "\r")
            self.stream.flush()


def run(args) -> int:
    from sdfc import api, image_io
    from sdfc.language.errors import SdfcError

    t0 = time.perf_counter()
    image_io.check_writable(args.output)
    if args.heatmap:
        image_io.check_writable(args.heatmap)
    if args.threads < 0:
        raise SdfcError(f"--threads must be >= 0 (0: all cores), got {args.threads}")
    scene = load_scene(args)
    t1 = time.perf_counter()
    from sdfc.language.checks import Problem, march_budget

    try:
        budget = march_budget(scene.settings, len(scene.lights))
    except Problem as p:
        raise SdfcError(p.message) from None
    for w in scene.warnings + ((f"sdfc: warning: {budget}",) if budget else ()):
        if not args.quiet:
            print(w, file=sys.stderr)
    bar = ProgressBar(sys.stderr) if sys.stderr.isatty() and not args.quiet else None
    res = api.render_scene(scene, threads=args.threads, stats=args.stats or bool(args.heatmap),
                           specialize=not args.no_specialize, progress=bar, **plan_overrides(args))
    if bar is not None:
        bar.close()
    t2 = time.perf_counter()
    image_io.write_image(args.output, res.rgb)
    t3 = time.perf_counter()
    s = scene.settings
    tm = res.timings
    if args.stats:
        from sdfc.cli.report import print_stats

        print_stats(res.stats, res.plan)
    if args.heatmap:
        from sdfc.cli.report import write_heatmap

        write_heatmap(args.heatmap, res.rgb, res.lowlane, res.plan, quiet=args.quiet)
    if args.timings:
        from sdfc.cli.timings import print_timings

        print_timings({**tm, "parse": t1 - t0, "write": t3 - t2}, file=sys.stdout)
    if not args.quiet:
        mpix = s.width * s.height / max(tm["render"], 1e-9) / 1e6
        print(f"parse {(t1 - t0) * 1e3:.0f} ms, compile {tm['compile'] * 1e3:.0f} ms, "
              f"render {tm['render'] * 1e3:.0f} ms, {mpix:.2f} Mpix/s "
              f"({res.plan.layout}, {s.width}x{s.height}, {s.samples}x{s.samples} samples)")
    return 0
