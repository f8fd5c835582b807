"""Render time of the 14 paper scenes under two installed builds of sdfc, side by side.

    python bench/versions.py --build before=/path/to/venvA/bin/python --build after=/path/to/venvB/bin/python
                             [--runs 5] [--renders 3] [--only a,b] [--precision f64] [--clock cpu]
                             [--instructions WxH] [--out bench/results/versions.md]

For each scene and each of --runs rounds, each build's interpreter renders the scene at
640x480 on one thread (its own kernel cache, warmed by one render first) --renders times
in a fresh process and reports the median render time; the builds take turns within a
round, so drifting load hits both alike. The figure per build is the median over rounds,
the ratio is after / before, and the images are checked to be bit-identical (a digest of
the float pixels). Build each version in its own virtual environment (``pip install .``
of a checkout of it). ``--precision f64`` renders the scenes with ``precision f64`` (the
images then may differ between builds that change f64); ``--clock cpu`` times the
runtime's render call alone in process CPU time (the compiled scene's frame handed to
``Runtime.render``), steadier than wall time on a shared machine.

``--instructions WxH`` counts instead of timing: each build renders each scene once at
WxH (one thread, after a render that warms its kernel cache) under callgrind, collecting
only inside the runtime's tile tracing (``trace_tile_fx*``: camera, kernels, shading),
so the figure is the instructions a render executes, the same on every run and
unaffected by load; Python, the compile and the image write are not counted.
"""
from __future__ import annotations

import argparse
import math
import os
import statistics
import subprocess
import sys
import tempfile

from common import ROOT, SEED, machine

CHILD = r"""
import hashlib, statistics, sys, time
from sdfc import api
from sdfc.language import load
scene = load(sys.argv[1], width=640, height=480)
if sys.argv[3] != "-":
    scene = scene.with_settings(precision=sys.argv[3])
times = []
if sys.argv[4] == "cpu":
    from sdfc.compiler import pipeline
    from sdfc.compiler.frame import frame_spec
    from sdfc.runtime.library import Runtime
    cs = pipeline.compile_scene(scene, pipeline.plan_for(scene))
    spec = frame_spec(cs, 640, 480)
    rt = Runtime.load()
    r = rt.render(spec, threads=1)
    for _ in range(int(sys.argv[2])):
        t0 = time.process_time()
        r = rt.render(spec, threads=1)
        times.append(time.process_time() - t0)
else:
    r = api.render_scene(scene, threads=1)
    for _ in range(int(sys.argv[2])):
        r = api.render_scene(scene, threads=1)
        times.append(r.timings["render"])
print(statistics.median(times), hashlib.sha256(r.rgb.tobytes()).hexdigest())
"""

COUNT_CHILD = r"""
import hashlib, sys
from sdfc import api
from sdfc.language import load
w, h = (int(v) for v in sys.argv[2].split("x"))
scene = load(sys.argv[1], width=w, height=h)
if sys.argv[3] != "-":
    scene = scene.with_settings(precision=sys.argv[3])
r = api.render_scene(scene, threads=1)
print(hashlib.sha256(r.rgb.tobytes()).hexdigest())
"""


def count_instructions(python: str, scene: str, size: str, env: dict, precision: str = "-") -> tuple:
    """(instructions executed inside trace_tile_fx*, image digest) of one render."""
    import re

    subprocess.run([python, "-c", COUNT_CHILD, scene, size, precision], capture_output=True, env=env, check=True,
                   cwd=tempfile.gettempdir())  # warm the kernel cache outside valgrind
    with tempfile.TemporaryDirectory() as tmp:
        out = subprocess.run(["valgrind", "--tool=callgrind", "--toggle-collect=trace_tile_fx*",
                              f"--callgrind-out-file={tmp}/cg.out", python, "-c", COUNT_CHILD, scene, size,
                              precision],
                             capture_output=True, text=True, env=env, cwd=tmp)
    if out.returncode != 0:
        raise RuntimeError(out.stderr[-2000:])
    m = re.search(r"Collected : (\d+)", out.stderr)
    return int(m.group(1)), out.stdout.split()[-1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", action="append", required=True, metavar="NAME=PYTHON",
                    help="a build: its name and its interpreter (give two)")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--renders", type=int, default=3)
    ap.add_argument("--only", help="comma-separated scene names")
    ap.add_argument("--precision", choices=("f32", "f64"), help="render with this precision (default: the scene's)")
    ap.add_argument("--clock", choices=("wall", "cpu"), default="wall",
                    help="wall: the API's render timing; cpu: process CPU time of the runtime's render call")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "versions.md"))
    ap.add_argument("--instructions", metavar="WxH",
                    help="count the instructions of one render at WxH under callgrind instead of timing")
    args = ap.parse_args()
    builds = [b.split("=", 1) for b in args.build]
    if len(builds) != 2 or any(len(b) != 2 or not os.path.exists(b[1]) for b in builds):
        ap.error("give two --build NAME=PYTHON, each an existing interpreter")
    load0 = os.getloadavg()[0]
    scenes = sorted((SEED / "scenes").glob("*.json"))
    if args.only:
        scenes = [s for s in scenes if s.stem in args.only.split(",")]
    caches = {name: tempfile.mkdtemp(prefix=f"sdfc-versions-{name}-") for name, _ in builds}
    if args.instructions:
        return count_main(args, builds, scenes, caches, load0)
    rows = []
    for path in scenes:
        times = {name: [] for name, _ in builds}
        digests = {name: set() for name, _ in builds}
        for _ in range(args.runs):
            for name, python in builds:
                env = dict(os.environ, SDFC_CACHE_DIR=caches[name])
                out = subprocess.run([python, "-c", CHILD, str(path), str(args.renders), args.precision or "-",
                                      args.clock], capture_output=True,
                                     text=True, env=env, cwd=tempfile.gettempdir())
                if out.returncode != 0:
                    print(out.stderr, file=sys.stderr)
                    return 1
                t, digest = out.stdout.split()
                times[name].append(float(t))
                digests[name].add(digest)
        (a, _), (b, _) = builds
        ta, tb = statistics.median(times[a]), statistics.median(times[b])
        same = digests[a] == digests[b] and len(digests[a]) == 1
        rows.append((path.stem, ta, tb, tb / ta, same))
        print(f"{path.stem:34s} {a} {ta:.3f} s  {b} {tb:.3f} s  {tb / ta:.3f}x  {'same image' if same else 'IMAGES DIFFER'}",
              flush=True)
    (a, pa), (b, pb) = builds
    lines = [
        f"# Render time under two builds: {a} and {b}", "",
        f"`python bench/versions.py --build {a}=... --build {b}=... --runs {args.runs} --renders {args.renders}"
        + (f" --precision {args.precision}" if args.precision else "") + f" --clock {args.clock}"
        + (f" --only {args.only}" if args.only else "") + "`",
        "",
        f"Machine: {machine()}; load average {load0:.1f} before the run, {os.getloadavg()[0]:.1f} after. "
        f"640x480, the scenes' 2x2 samples, one thread"
        + (f", precision {args.precision}" if args.precision else "")
        + ("; process CPU time of the runtime's render call" if args.clock == "cpu" else "; the API's render time")
        + f"; each figure is the median over {args.runs} rounds of a "
        f"process's median of {args.renders} renders, the builds taking turns in every round.",
        "",
    ]
    return write_report(args.out, lines, rows, a, b, "s", "{:.3f}", 3)


def write_report(out: str, lines, rows, a: str, b: str, unit: str, fmt: str, digits: int) -> int:
    """The table of (scene, figure a, figure b, b / a, same image) rows under ``lines``, its
    geometric mean, written to ``out``."""
    geo = math.exp(statistics.fmean(math.log(r[3]) for r in rows)) if rows else float("nan")
    lines = list(lines) + [f"| scene | {a} {unit} | {b} {unit} | {b} / {a} | images |", "|---|---|---|---|---|"]
    for name, fa, fb, ratio, same in rows:
        lines.append(f"| {name} | {fmt.format(fa)} | {fmt.format(fb)} | {ratio:.{digits}f} | "
                     f"{'identical' if same else 'differ'} |")
    lines += ["", f"Geometric mean of {b} / {a}: {geo:.{digits}f}."]
    from sdfc.language import files

    files.write_text(out, "\n".join(lines) + "\n")
    print(f"geometric mean {b}/{a} {geo:.{digits}f}; wrote {out}")
    return 0


def count_main(args, builds, scenes, caches, load0) -> int:
    (a, _), (b, _) = builds
    rows = []
    for path in scenes:
        got = {}
        for name, python in builds:
            env = dict(os.environ, SDFC_CACHE_DIR=caches[name])
            got[name] = count_instructions(python, str(path), args.instructions, env, args.precision or "-")
        (ia, da), (ib, db) = got[a], got[b]
        rows.append((path.stem, ia, ib, ib / ia, da == db))
        print(f"{path.stem:34s} {a} {ia:,}  {b} {ib:,}  {ib / ia:.4f}x  {'same image' if da == db else 'IMAGES DIFFER'}",
              flush=True)
    lines = [
        f"# Instructions of a render under two builds: {a} and {b}", "",
        f"`python bench/versions.py --build {a}=... --build {b}=... --instructions {args.instructions}"
        + (f" --precision {args.precision}" if args.precision else "") + "`", "",
        f"Machine: {machine()}; load average {load0:.1f} before the run (counts do not depend on it). "
        f"One render per scene at {args.instructions}, the scenes' samples, one thread, under callgrind, "
        "counting only inside the runtime's tile tracing (`trace_tile_fx*`: camera, kernels, shading).", "",
    ]
    return write_report(args.out, lines, rows, a, b, "instructions", "{:,}", 4)


if __name__ == "__main__":
    sys.exit(main())
