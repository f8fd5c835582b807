"""sdfc compile: a scene ahead of time, as an object file, a shared library or a program.

The output's name says what to write (compiler/aot.py): ``OUT.o`` (kernels, baked
frame, entry points; ``OUT.h`` beside it declares them), ``OUT.so`` (with the runtime
linked in) or ``OUT`` (a program: ``./OUT -o image.ppm [--width W --height H
--threads N]`` renders the image ``sdfc render`` renders, without Python). Scene
options (--width, --spp, --set, --mode, --target ...) are baked in as they would
apply to a render.
"""
from __future__ import annotations

import sys
import time

from sdfc.cli.options import add_scene_options, load_scene, overrides_from, plan_overrides

HELP = "compile a scene ahead of time: OUT.o, OUT.so or an executable OUT"


def add_arguments(p):
    add_scene_options(p)
    p.add_argument("-o", "--output", required=True, metavar="OUT",
                   help="OUT.o (object file + OUT.h), OUT.so (shared library) or OUT (executable)")
    p.add_argument("--timings", action="store_true", help="print the time of every stage (to stderr)")
    p.add_argument("--quiet", action="store_true", help="print nothing on success")
    p.add_argument("--force", action="store_true", help="replace read-only output files")


def run(args) -> int:
    from sdfc.compiler import aot, pipeline

    from sdfc.language import files

    aot.output_kind(args.output)  # a bad name fails before any work
    files.check_target(args.output, args.force)
    t0 = time.perf_counter()
    scene = load_scene(args)
    t1 = time.perf_counter()
    for w in scene.warnings:
        if not args.quiet:
            print(w, file=sys.stderr)
    if scene.animation is not None:
        # The standalone program renders one image: the scene's first frame, every
        # constant folded (it has no parameter block to fill per frame).
        import dataclasses

        from sdfc.language import load

        scene = dataclasses.replace(load(args.scene, frame=scene.settings.frame_first, **overrides_from(args)),
                                    animation=None)
        if not args.quiet:
            print(f"{args.scene}: an animated scene; compiling its frame {scene.settings.frame_first} "
                  "as a still image", file=sys.stderr)
    # portable: the program or library may run on another host, so --target auto is the
    # baseline (--target native or avx512 builds for this one)
    plan = pipeline.plan_for(scene, specialize=not args.no_specialize, portable=True, **plan_overrides(args))
    t2 = time.perf_counter()
    from sdfc.language import files

    with files.replacing_read_only(args.force):
        res = aot.compile_aot(scene, plan, args.output)
    if args.timings:
        from sdfc.cli.timings import print_timings

        print_timings({"parse": t1 - t0, "plan": t2 - t1, **res.timings})
    if not args.quiet:
        s = scene.settings
        print(f"wrote {' and '.join(res.outputs)} ({res.kind}; {res.plan.layout}, {res.plan.target}, "
              f"{s.width}x{s.height}, {s.samples}x{s.samples} samples)")
    return 0
