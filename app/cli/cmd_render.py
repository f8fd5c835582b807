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
from sdfc.formats import DISPLAYS, format_list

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
    p.add_argument("--frames", metavar="A..B",
                   help="render frames A to B (both included) of an animated scene; OUT names each "
                        "frame with a run of '#' (frame_####.png -> frame_0007.png)")
    p.add_argument("--frame", type=int, metavar="N", help="render frame N (time = N / fps)")
    p.add_argument("--time", type=float, metavar="T", help="render the scene at time T seconds")
    p.add_argument("--resume", action="store_true", help="with a sequence (--frames, --vary): skip frames whose output file exists already")
    d = p.add_argument_group("distributed (Dask; docs/distributed.md)")
    d.add_argument("--workers", type=int, metavar="N",
                   help="render on a local Dask cluster of N worker processes (on 127.0.0.1)")
    d.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="render on the workers of an existing Dask scheduler")
    d.add_argument("--bands", type=int, metavar="K",
                   help="units of one image: K bands of rows (default: 4 per worker)")
    d.add_argument("--worker-writes", action="store_true",
                   help="with a sequence on Dask: each worker writes its frames itself (the output folder "
                        "must be shared by the workers and this machine); no pixels come back")
    d.add_argument("--vary", metavar="NAME=V1,V2,...",
                   help="a sequence: one frame per value of a render setting, written to OUT's "
                        "'####' (frame_####.png); on Dask with --workers/--scheduler, else here")


def exposure_hint(image, display: str, exposure: float):
    """A one-line hint when the 8-bit image is mostly black (> 95%) or mostly clipped (> 40%).
    ``image``: its codes (image_io.Codes), or the render's float image to encode."""
    from sdfc.image_io import Codes, encode_8bit

    codes = image if isinstance(image, Codes) else encode_8bit(image, display, exposure)
    black, clipped = codes.black, codes.clipped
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


class UnitProgress:
    """Units done over units total, with an ETA, on one line of a terminal."""

    def __init__(self, stream, what: str):
        self.stream, self.what, self.shown = stream, what, False

    def __call__(self, done: int, total: int, eta) -> None:
        left = "" if eta is None else f", ETA {eta:.0f} s"
        self.stream.write(f"\rrender {done}/{total} {self.what}{left}   ")
        self.stream.flush()
        self.shown = True

    def close(self) -> None:
        if self.shown:
            self.stream.write("\r" + " " * 48 + "\r")
            self.stream.flush()


def parse_vary(text: str):
    """``NAME=V1,V2,...`` -> [{NAME: V1}, {NAME: V2}, ...] (values parsed like --set;
    commas inside parentheses belong to a vector: background=(0, 0, 0),(1, 1, 1))."""
    import re

    from sdfc.cli.options import parse_value
    from sdfc.language.errors import SdfcError
    from sdfc.language.model import SETTING_NAMES

    name, eq, values = text.partition("=")
    name = name.strip()
    if not eq or not values.strip():
        raise SdfcError(f"--vary expects NAME=V1,V2,..., got '{text}'")
    if name not in SETTING_NAMES:
        raise SdfcError(f"--vary: unknown setting '{name}'")
    return [{name: parse_value(name, v.strip())} for v in re.split(r",(?![^()]*\))", values)]


def run_distributed(args, frames) -> int:
    """--workers / --scheduler / --vary: units on Dask (or, for --vary alone, here)."""
    from sdfc import distributed
    from sdfc.cli.options import apply_cache_option, overrides_from, plan_overrides
    from sdfc.language.errors import SdfcError

    if args.stats or args.heatmap or args.aov or args.timings:
        raise SdfcError("--stats, --heatmap, --aov and --timings are for one image in one process: "
                        "leave out --workers/--scheduler/--vary")
    if args.threads < 0:
        raise SdfcError(f"--threads must be >= 0 (0: all cores), got {args.threads}")
    if args.workers is not None and args.scheduler:
        raise SdfcError("give --workers (a local cluster) or --scheduler (an existing one), not both")
    if args.workers is not None and args.workers < 1:
        raise SdfcError(f"--workers must be at least 1, got {args.workers}")
    if args.bands is not None and (args.bands < 1 or frames is not None):
        raise SdfcError("--bands must be at least 1, and is for one image (not with --vary)")
    if args.scheduler:
        distributed.check_address(args.scheduler)
    apply_cache_option(args)
    opts = plan_overrides(args)
    opts["specialize"] = not args.no_specialize
    t0 = time.perf_counter()
    here = frames is not None and args.workers is None and not args.scheduler
    # On a cluster a unit renders on one thread of its worker unless --threads says more;
    # here, a sequence's frames use every core like a single render.
    job = distributed.SceneJob.from_path(args.scene, plan_options=opts,
                                         threads=args.threads if here else (args.threads or 1),
                                         use_cache=False if args.no_cache else None,
                                         include_path=args.include_path, **overrides_from(args))
    scene = job.scene()
    animated = frames is None and is_sequence(args, scene)
    if args.worker_writes and frames is None and not animated:
        raise SdfcError("--worker-writes is for a sequence of frames; the bands of one image come back "
                        "to this machine, which writes the image")
    if args.bands is not None and animated:
        raise SdfcError("--bands is for one still image; this is a sequence of frames (an animated scene, "
                        "--frames/--frame/--time or a '#' in the output name)")
    if args.resume and frames is None and not animated:
        raise SdfcError("--resume skips the frames of a sequence (an animated scene, --frames, or --vary); "
                        "this is one still image")
    if not args.quiet:
        for w in scene.warnings:
            print(w, file=sys.stderr)
    where = dict(workers=args.workers, scheduler=args.scheduler)
    bar = UnitProgress(sys.stderr, "frames" if frames is not None or animated else "bands") \
        if sys.stderr.isatty() and not args.quiet else None
    try:
        if animated:
            picked, at = chosen_frames(args, scene.settings)
            report = distributed.render_animation(job, args.output, None if at is not None else picked, time=at,
                                                  resume=args.resume, progress=bar,
                                                  worker_writes=args.worker_writes, **where)
            what = f"{len(report.written)} frames" + (f", {len(report.skipped)} already on disk" if report.skipped else "")
        elif frames is not None:
            report = distributed.render_frames(job, frames, args.output, resume=args.resume, progress=bar,
                                               here=here, worker_writes=args.worker_writes, **where)
            what = f"{len(report.written)} frames" + (f", {len(report.skipped)} already on disk" if report.skipped else "")
        else:
            _, report = distributed.render_bands(job, bands=args.bands, output=args.output, progress=bar, **where)
            what = f"{len(report.results)} bands"
    finally:
        if bar is not None:
            bar.close()
    if not args.quiet:
        workers = {r.worker for r in report.results}
        compiles = sum(r.compiled for r in report.results)
        print(f"rendered {what} on {len(workers)} worker(s) in {time.perf_counter() - t0:.2f} s "
              f"({compiles} compile(s) or cache loads)")
    return 0


def run(args) -> int:
    from sdfc.language import files

    with files.replacing_read_only(args.force):
        return _run(args)


def _run(args) -> int:
    from sdfc import aov as aovs
    from sdfc import api, image_io
    from sdfc.language.errors import SdfcError

    frames = parse_vary(args.vary) if args.vary else None
    if getattr(args, "worker_writes", False) and args.workers is None and not args.scheduler:
        raise SdfcError("--worker-writes is for a sequence on Dask (--workers or --scheduler)")
    if frames is not None or args.workers is not None or args.scheduler or args.bands:
        return run_distributed(args, frames)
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
    if is_sequence(args, scene):
        return run_sequence(args, scene)
    if args.resume:
        raise SdfcError("--resume skips the frames of a sequence (an animated scene, --frames, or --vary); "
                        "this is one still image")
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
    res = api.render_scene(scene, threads=args.threads, while_rendering=image_io.warm_up,
                           stats=args.stats or bool(args.heatmap) or "steps" in wanted,
                           specialize=not args.no_specialize, progress=bar, aov=wanted,
                           warn=None if args.quiet else (lambda m: print(f"sdfc: warning: {m}", file=sys.stderr)),
                           **plan_overrides(args))
    if bar is not None:
        bar.close()
    t2 = time.perf_counter()
    s = scene.settings
    codes = None if image_io.holds_floats(args.output) else image_io.encode_8bit(res.pixels, s.display, s.exposure)
    aovs.write_outputs(args.output, res, wanted, s.display, s.exposure, aov_paths, codes=codes)
    t3 = time.perf_counter()
    if not args.quiet:
        hint = exposure_hint(codes if codes is not None else res.pixels, s.display, s.exposure)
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
              f"({res.plan.layout}, {res.plan.target}, {s.width}x{s.height}, {s.samples}x{s.samples} samples)")
    return 0


def is_sequence(args, scene) -> bool:
    """The render is frames of an animation (``run_sequence``, or on Dask
    ``distributed.render_animation``), not one still image."""
    return (scene.animation is not None or args.frames is not None or args.frame is not None
            or args.time is not None or "#" in args.output)


def chosen_frames(args, settings):
    """(frame numbers, None) of a sequence, or ((), T) for ``--time T``: ``--frame N``,
    ``--frames A..B``, the script's range when OUT has a '#', else its first frame."""
    from sdfc.animation import parse_frames
    from sdfc.language.errors import SdfcError

    given = [name for name, v in (("--frames", args.frames), ("--frame", args.frame), ("--time", args.time))
             if v is not None]
    if len(given) > 1:
        raise SdfcError(f"give one of --frames, --frame and --time, not {' and '.join(given)}")
    if args.time is not None:
        return (), args.time
    if args.frame is not None:
        if args.frame < 0:
            raise SdfcError(f"--frame must be >= 0, got {args.frame}")
        return [args.frame], None
    if args.frames:
        return list(parse_frames(args.frames)), None
    if "#" in args.output:
        return list(range(settings.frame_first, settings.frame_last + 1)), None
    return [settings.frame_first], None


def run_sequence(args, scene) -> int:
    """Frames of an animated scene, compiled once: each written atomically as it is done,
    with a progress line; ``--resume`` skips the frames already written."""
    from sdfc import image_io
    from sdfc.animation import Sequence, frame_path
    from sdfc.cli.options import overrides_from
    from sdfc.language.errors import SdfcError

    if args.heatmap or args.stats or args.aov:
        raise SdfcError("--stats, --heatmap and --aov are for still scenes; an animated scene's frames "
                        "are rendered without them")
    t0 = time.perf_counter()
    seq = Sequence(args.scene, include_path=args.include_path, specialize=not args.no_specialize,
                   **plan_overrides(args), **overrides_from(args))
    for w in scene.warnings:
        if not args.quiet:
            print(w, file=sys.stderr)
    picked, at = chosen_frames(args, seq.settings)
    jobs = [(None, at)] if at is not None else [(k, None) for k in picked]
    if len(jobs) > 1 and "#" not in args.output:
        raise SdfcError(f"-o {args.output}: {len(jobs)} frames need a run of '#' in the output name for "
                        "the frame number (e.g. frame_####.png)")
    if args.time is not None:
        from sdfc.language import frame_and_time

        shown = frame_and_time(None, args.time, seq.settings.fps)[0]
        paths = [frame_path(args.output, shown)]
    else:
        paths = [frame_path(args.output, k) for k, _ in jobs]
    image_io.check_writable(paths[0])
    tty = sys.stderr.isatty()
    done = skipped = 0
    render_s = 0.0
    for i, ((frame, at), path) in enumerate(zip(jobs, paths)):
        import os

        if args.resume and os.path.exists(path):
            skipped += 1
            continue
        res = seq.render_frame(frame, time=at, threads=args.threads)
        s = seq.settings
        image_io.write_image(path, res.pixels, s.display, s.exposure)
        done += 1
        render_s += res.timings["render"]
        if not args.quiet:
            line = (f"frame {res.frame} [{i + 1}/{len(jobs)}] t={res.time:.3f}s "
                    f"render {res.timings['render'] * 1e3:.0f} ms -> {path}")
            print(("\r" + line + "\033[K") if tty else line, end="" if tty else "\n", file=sys.stderr, flush=True)
    if tty and not args.quiet and done:
        print(file=sys.stderr)
    if args.timings:
        from sdfc.cli.timings import print_timings

        print_timings({**seq.compiled().timings, "render": render_s}, file=sys.stdout)
    if not args.quiet:
        cs = seq.compiled() if done else None
        what = "kernels from the cache" if cs is not None and cs.cache_hit else "kernels compiled once"
        print(f"{done} frame(s) written" + (f", {skipped} already there (--resume)" if skipped else "")
              + (f" in {time.perf_counter() - t0:.2f} s, {what}, render {render_s:.2f} s "
                 f"({seq.plan.layout}, {seq.settings.width}x{seq.settings.height})" if done else ""))
    return 0
