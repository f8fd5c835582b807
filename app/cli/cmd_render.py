"""sdfc render: scene -> image file (format from the extension, written atomically).

8-bit formats go through the display transform (``--display``, ``--exposure``, or the
scene's ``render { display ... exposure ... }``); float formats hold linear radiance.
``--aov`` adds depth, normal, object id and step counts of the primary hits as extra
EXR channels, or as separate files beside an 8-bit image (sdfc/aov.py).
"""
from __future__ import annotations

import sys
import time

from sdfc.cli.options import add_scene_options, load_scene, plan_overrides
from sdfc.image_io import DISPLAYS, format_list

HELP = "render a scene to an image (%s)" % format_list()


def add_arguments(p):
    add_scene_options(p)
    p.add_argument("-o", "--output", required=True, metavar="OUT",
                   help="output image; the extension picks the format: %s (.exr and .hdr hold "
                        "linear float radiance, the rest 8 bits through --display); a device such "
                        "as /dev/null gets PNG" % format_list())
    p.add_argument("--display", choices=DISPLAYS,
                   help="how radiance becomes 8-bit values: linear (the paper's conversion, default for "
                        "its .json scenes), srgb, or filmic (default for .sdf scripts); docs/language.md")
    p.add_argument("--exposure", type=float, metavar="EV",
                   help="brighten (+) or darken (-) by EV stops before the display transform")
    p.add_argument("--aov", metavar="LIST",
                   help="extra outputs of the primary hits, comma separated: depth, normal, object, steps "
                        "(EXR: channels Z, N.X N.Y N.Z, id, steps; other formats: OUT.<name>.<ext> pictures; steps "
                        "turns the counters on, which costs some render time)")
    p.add_argument("--force", action="store_true", help="replace a read-only output file")
    p.add_argument("--threads", type=int, default=0, help="worker threads (default: all cores)")
    p.add_argument("--stats", action="store_true", help="print ray, step and lane-utilization counters")
    p.add_argument("--timings", action="store_true", help="print the time of every stage")
    p.add_argument("--heatmap", metavar="OUT.png",
                   help="also write the image painted red where packets ran at <= 25%% live lanes (counts on)")
    p.add_argument("--quiet", action="store_true", help="print nothing on success")


def exposure_hint(rgb, display: str, exposure: float):
    """A one-line hint when the 8-bit image is mostly black (> 95%) or mostly clipped (> 40%)."""
    from sdfc.image_io import to_8bit

    px = to_8bit(rgb, display, exposure)
    n = max(1, px.shape[0] * px.shape[1])
    black = float((px.max(axis=2) == 0).sum()) / n
    clipped = float((px.max(axis=2) == 255).sum()) / n
    if black > 0.95:
        return (f"hint: {black:.0%} of the image is black: is the camera inside a solid or facing away "
                f"(camera {{ position ... look_at ... }}), is there a light, is its emission enough for "
                f"its distance (docs/language.md, 'Light units'), or try --exposure 3")
    if clipped > 0.40:
        return (f"hint: {clipped:.0%} of the pixels are clipped at full brightness: lower the exposure "
                f"(--exposure -2) or the lights' emission, or use --display filmic")
    return None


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
    from sdfc.language import files

    with files.replacing_read_only(args.force):
        return _run(args)


def _run(args) -> int:
    from sdfc import aov as aovs
    from sdfc import api, image_io
    from sdfc.language.errors import SdfcError

    t0 = time.perf_counter()
    image_io.check_writable(args.output)
    if args.heatmap:
        image_io.check_writable(args.heatmap)
    if args.threads < 0:
        raise SdfcError(f"--threads must be >= 0 (0: all cores), got {args.threads}")
    wanted = aovs.parse_list(args.aov) if args.aov else ()
    aov_paths = aovs.output_paths(args.output, wanted)
    for path in aov_paths.values():
        image_io.check_writable(path)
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
    res = api.render_scene(scene, threads=args.threads,
                           stats=args.stats or bool(args.heatmap) or "steps" in wanted,
                           specialize=not args.no_specialize, progress=bar, aov=wanted, **plan_overrides(args))
    if bar is not None:
        bar.close()
    t2 = time.perf_counter()
    s = scene.settings
    aovs.write_outputs(args.output, res, wanted, s.display, s.exposure, aov_paths)
    t3 = time.perf_counter()
    if not args.quiet:
        hint = exposure_hint(res.rgb, s.display, s.exposure)
        if hint:
            print(hint, file=sys.stderr)
    tm = res.timings
    if args.stats:
        from sdfc.cli.report import print_stats

        print_stats(res.stats, res.plan)
    if args.heatmap:
        from sdfc.cli.report import write_heatmap

        write_heatmap(args.heatmap, res.rgb, res.lowlane, res.plan, quiet=args.quiet, display=s.display,
                      exposure=s.exposure)
    if args.timings:
        from sdfc.cli.timings import print_timings

        print_timings({**tm, "parse": t1 - t0, "write": t3 - t2}, file=sys.stdout)
    if not args.quiet:
        mpix = s.width * s.height / max(tm["render"], 1e-9) / 1e6
        print(f"parse {(t1 - t0) * 1e3:.0f} ms, compile {tm['compile'] * 1e3:.0f} ms, "
              f"render {tm['render'] * 1e3:.0f} ms, {mpix:.2f} Mpix/s "
              f"({res.plan.layout}, {s.width}x{s.height}, {s.samples}x{s.samples} samples)")
    return 0
