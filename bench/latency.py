"""Edit-to-image latency, in one run, medians of --runs: what a person iterating waits for.

1. Start-up of a cache-hit `sdfc render` of sphere_scene (640x480, one thread): the
   process's imports (``python -X importtime``: every top-level import's cumulative
   time, by package), and process start to first tile (the whole process's wall time
   minus the render and write stages that ``--timings`` prints).
2. Cold compile (kernel cache off) of each paper scene and showcase, in one warm process
   (imports done, LLVM initialized), with the stage breakdown and the process CPU time
   beside the wall time (on a loaded machine the closer estimate of the quiet wall time).
3. Whole-process `sdfc render` of each paper scene at 640x480 on one thread: cold (an
   empty kernel cache) and warm (the kernels cached), against the paper binary's
   whole-process time (../shared/seed-scenes/README.md, same machine type).
4. `sdfc watch` of example_scene0 at 640x480 on 2 threads: from an edit's write (an
   atomic rename, as editors save) to the new image's rename, for a light edit, a render
   setting edit and an added object (each run adds one more, so each is a new geometry).

    python bench/latency.py [--runs 5] [--scenes sphere_scene,easy_scene] [--whole sphere_scene]
                            [--out bench/results/latency.md]
"""
from __future__ import annotations

import argparse
import os
import re
import resource
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import ROOT, SEED, machine, paper_times

PY = sys.executable
IMPORT_KEYS = ("numpy", "llvmlite", "OpenImageIO", "sdfc and the rest", "total", "before the render")
SHOWCASES = sorted((ROOT / "examples").glob("showcase_*.sdf"))


def med(xs):
    return statistics.median(xs) if xs else float("nan")


#: The installed ``sdfc`` command beside this interpreter (what a user types: its entry
#: point imports sdfc.cli.main directly, where ``python -m sdfc`` first loads runpy and
#: importlib.util, ~15 ms here), else ``python -m sdfc``.
_SCRIPT = Path(PY).with_name("sdfc")
SDFC = [str(_SCRIPT)] if _SCRIPT.is_file() and os.access(_SCRIPT, os.X_OK) else [PY, "-m", "sdfc"]


def sdfc_cmd(*args):
    return [*SDFC, *map(str, args)]


def env_with(cache_dir):
    env = dict(os.environ)
    env["SDFC_CACHE_DIR"] = str(cache_dir)
    env.pop("SDFC_DEBUG", None)
    # Modules load from their cached bytecode, as an installed package's do: with
    # PYTHONDONTWRITEBYTECODE set (some shells and CI images set it) an edited module
    # would be compiled from source in every process and inflate every start-up figure.
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def parse_timings(stdout: str) -> dict:
    out = {}
    for line in stdout.splitlines():
        m = re.match(r"(\S[\w+ ]*?)\s+([\d.]+) ms", line)
        if m:
            out[m.group(1).strip()] = float(m.group(2)) / 1e3
    return out


#: `sdfc render` with a line on stderr when the render starts, so the -X importtime rows
#: before it are the imports the render waited for (what is imported after overlaps it:
#: image_io.warm_up loads OpenImageIO while the render runs).
MARK = "sdfc-bench: the render starts"
MARKED_MAIN = (
    "import sys\n"
    "import sdfc.api as api\n"
    "run = api._render_interruptible\n"
    "def marked(*args, **kwargs):\n"
    f"    sys.stderr.write({MARK!r} + '\\n')\n"
    "    sys.stderr.flush()\n"
    "    return run(*args, **kwargs)\n"
    "api._render_interruptible = marked\n"
    "from sdfc.cli.main import main\n"
    "sys.exit(main(sys.argv[1:]))\n"
)


def whole_render(scene, out, cache_dir, extra=(), importtime=False):
    """(wall s, CPU s, --timings stages, stderr) of one `sdfc render` process; with
    ``importtime``, -X importtime and MARK on stderr where the render starts."""
    start = [PY, "-X", "importtime", "-c", MARKED_MAIN] if importtime else SDFC
    cmd = [*start, "render", str(scene), "-o", str(out),
           "--width", "640", "--height", "480", "--threads", "1", "--timings", *extra]
    t0, c0 = time.perf_counter(), child_cpu()
    r = subprocess.run(cmd, capture_output=True, text=True, env=env_with(cache_dir))
    wall, cpu = time.perf_counter() - t0, child_cpu() - c0
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{r.stderr}")
    return wall, cpu, parse_timings(r.stdout), r.stderr


def import_breakdown(stderr: str) -> dict:
    """Seconds of the process's imports (-X importtime, cumulative): in all, and the part
    of each big package (its outermost imports, wherever they happen)."""
    rows = []
    before_render = 0.0
    for line in stderr.splitlines():
        if line.strip() == MARK:
            before_render = sum(cum for depth, _, cum in rows if depth == 0)
        m = re.match(r"import time:\s+\d+ \|\s+(\d+) \| ( *)(\S+)$", line)
        if m:
            rows.append((len(m.group(2)) // 2, m.group(3), int(m.group(1)) / 1e6))
    out = {"numpy": 0.0, "llvmlite": 0.0, "OpenImageIO": 0.0}
    total = 0.0
    stack = []  # (depth, package) of the lines after this one: its parent is the nearest shallower
    for depth, name, cum in reversed(rows):
        while stack and stack[-1][0] >= depth:
            stack.pop()
        top = name.split(".")[0]
        parent = stack[-1][1] if stack else None
        if depth == 0:
            total += cum
        if top in out and parent != top:
            out[top] += cum
        stack.append((depth, top))
    out["sdfc and the rest"] = total - sum(out.values())
    out["total"] = total
    out["before the render"] = before_render
    return out


def child_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def bench_startup(runs, cache_dir, tmp):
    scene = SEED / "scenes" / "sphere_scene.json"
    out = tmp / "startup.png"
    whole_render(scene, out, cache_dir)  # fills the cache
    imports, first_tile, walls, cpus = [], [], [], []
    for _ in range(runs):
        _, _, _, err = whole_render(scene, out, cache_dir, importtime=True)
        imports.append(import_breakdown(err))
        wall, cpu, tm, _ = whole_render(scene, out, cache_dir)
        walls.append(wall)
        cpus.append(cpu)
        first_tile.append(wall - tm.get("render", 0) - tm.get("write", 0))
    return {k: med([i[k] for i in imports]) for k in IMPORT_KEYS}, med(first_tile), med(walls), med(cpus)


def bench_cold_compile(runs, paths):
    from sdfc.compiler import pipeline
    from sdfc.language import load

    rows = []
    for path in paths:
        scene = load(str(path), width=640, height=480)
        plan = pipeline.plan_for(scene)
        pipeline.compile_scene(scene, plan, use_cache=False)  # warm-up: LLVM initialized, modules loaded
        walls, cpus, stages = [], [], {}
        for _ in range(runs):
            t0, c0 = time.perf_counter(), time.process_time()
            cs = pipeline.compile_scene(scene, plan, use_cache=False)
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
            for k, v in cs.timings.items():
                stages.setdefault(k, []).append(v)
        rows.append((path.stem, len(scene.objects), cs.plan.layout, cs.plan.tables, med(walls), med(cpus),
                     {k: med(v) for k, v in stages.items()}))
    return rows


def bench_whole(runs, names, tmp):
    rows = []
    for name in names:
        scene = SEED / "scenes" / f"{name}.json"
        out = tmp / f"{name}.png"
        cold, warm, cold_cpu, warm_cpu = [], [], [], []
        for _ in range(runs):
            cache_dir = Path(tempfile.mkdtemp(dir=tmp))
            wall, cpu, _, _ = whole_render(scene, out, cache_dir)
            cold.append(wall)
            cold_cpu.append(cpu)
            wall, cpu, _, _ = whole_render(scene, out, cache_dir)
            warm.append(wall)
            warm_cpu.append(cpu)
            shutil.rmtree(cache_dir, ignore_errors=True)
        rows.append((name, med(cold), med(warm), med(cold_cpu), med(warm_cpu)))
    return rows


class Watch:
    def __init__(self, scene, out, cache_dir):
        # SIGINT back to its default in the child: a bench started in the background of a
        # non-interactive shell inherits it ignored, and the watch could not be stopped
        self.p = subprocess.Popen(sdfc_cmd("watch", scene, "-o", out, "--width", 640, "--height", 480,
                                           "--threads", 2), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                  text=True, env=env_with(cache_dir),
                                  preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        self.out = out

    def line(self):
        while True:
            line = self.p.stdout.readline()
            if not line:
                raise SystemExit("sdfc watch ended")
            if line.startswith("["):
                return line.rstrip()

    def stop(self):
        self.p.send_signal(2)
        self.p.wait(timeout=60)


def bench_watch(runs, tmp):
    src = (ROOT / "examples" / "example_scene0.sdf").read_text()
    folder = tmp / "watch"
    folder.mkdir()
    scene, out = folder / "scene.sdf", folder / "out.png"
    scene.write_text(src)
    w = Watch(scene, out, folder / "cache")
    w.line()
    light = "light { position (0, 100, 0)  emission (200000, 200000, 200000) }"
    settings = "render { display linear }"  # the example's one render block: a setting edit goes in it
    assert light in src and settings in src
    results = {}
    extra_objects = []

    def edit(kind, i):
        text = src
        if kind == "light":
            text = text.replace(light, light.replace("200000, 200000, 200000", f"{150000 + 1000 * (i % 2)}, "
                                                     "200000, 200000"))
        elif kind == "setting":
            text = text.replace(settings, settings.replace(" }", f"  background ({0.1 + 0.1 * (i % 2)}, 0, 0) }}"))
        else:
            extra_objects.append(f"sphere {{ radius 0.4  position ({-3 + 0.5 * len(extra_objects)}, -2.6, -10)  "
                                 "material green }")
            text = text + "\n".join(extra_objects) + "\n"
        return text

    for kind in ("light", "setting", "object"):
        times, lines = [], []
        for i in range(runs):
            text = edit(kind, i)
            before = os.stat(out).st_ino
            tmpf = folder / ".scene.sdf.tmp"
            tmpf.write_text(text)
            t0 = time.perf_counter()
            os.replace(tmpf, scene)
            while True:
                try:
                    if os.stat(out).st_ino != before:
                        break
                except FileNotFoundError:
                    pass
                if time.perf_counter() - t0 > 120:  # the edit made no image (a bad edit: see the watch's line)
                    w.stop()
                    raise SystemExit(f"sdfc watch wrote no image within 120 s of the {kind} edit")
                time.sleep(0.001)
            times.append(time.perf_counter() - t0)
            lines.append(w.line())
            time.sleep(0.3)
        results[kind] = (med(times), lines[-1])
        # back to the original text, so each kind starts from the same scene
        if kind != "object":
            tmpf = folder / ".scene.sdf.tmp"
            tmpf.write_text(src)
            os.replace(tmpf, scene)
            w.line()
            time.sleep(0.3)
    w.stop()
    return results


PNG_SCENES = ("sphere_scene", "example_scene0", "showcase_still_life", "showcase_pavilion")


def bench_png(runs, tmp):
    """Write time (median) and size of each scene's 640x480 8-bit PNG with libpng's default
    row filters (all five tried per row) and with the Sub filter alone (image_io's choice)."""
    import OpenImageIO as oiio

    import sdfc
    from sdfc import image_io

    rows = []
    for name in PNG_SCENES:
        path = ROOT / "examples" / f"{name}.sdf"
        scene = sdfc.load(str(path), width=640, height=480)
        codes = image_io.encode_8bit(sdfc.render(scene), scene.settings.display, scene.settings.exposure)
        base = image_io._attributes(".png", image_io.colour_space(".png", codes.display))
        out = {}
        for label, filt in (("default", 0), ("sub", image_io.PNG_FILTER_SUB)):
            attrs = dict(base, **{"png:filter": filt})
            dest = tmp / f"{name}.{label}.png"
            times = []
            for _ in range(runs):
                t0 = time.perf_counter()
                image_io._write_with_oiio(str(dest), str(dest), codes.buffer(), (480, 640, 3), ["R", "G", "B"],
                                          oiio.UINT8, attrs)
                times.append(time.perf_counter() - t0)
            out[label] = (med(times), dest.stat().st_size)
        rows.append((name, out))
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--scenes", help="comma-separated paper scenes to measure (default: all)")
    ap.add_argument("--whole", help="comma-separated paper scenes for the whole-process table only (default: --scenes)")
    ap.add_argument("--out", help="also write the report here (markdown)")
    args = ap.parse_args()
    paper = paper_times()
    names = args.scenes.split(",") if args.scenes else sorted(p.stem for p in (SEED / "scenes").glob("*.json"))
    lines = [f"# Edit-to-image latency (`python bench/latency.py --runs {args.runs}`)", "",
             f"Machine: {machine()}. Load average at the start: {os.getloadavg()[0]:.1f} "
             f"(2 cores shared with other work, so wall times are medians of {args.runs} and CPU times "
             "are printed beside where the work is single-threaded).", ""]
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        imports, first_tile, wall, cpu = bench_startup(args.runs, tmp / "startup-cache", tmp)
        lines += ["## Start-up of a cache-hit `sdfc render` (sphere_scene, 640x480, 1 thread)", "",
                  "| what | ms |", "|---|---|"]
        for k in IMPORT_KEYS:
            lines.append(f"| imports: {k} | {imports[k] * 1e3:.0f} |")
        lines += [f"| process start to first tile | {first_tile * 1e3:.0f} |",
                  f"| whole process, wall | {wall * 1e3:.0f} |", f"| whole process, CPU | {cpu * 1e3:.0f} |", ""]
        print("\n".join(lines), flush=True)

        part = ["## PNG filters: write of the 640x480 8-bit image (OpenImageIO, zlib level 6)", "",
                "| scene | default filters ms | Sub ms | time ratio | default KiB | Sub KiB | size ratio |",
                "|---|---|---|---|---|---|---|"]
        for name, out in bench_png(args.runs, tmp):
            (td, sd), (ts, ss) = out["default"], out["sub"]
            part.append(f"| {name} | {td * 1e3:.1f} | {ts * 1e3:.1f} | {ts / td:.2f}x | {sd / 1024:.1f} | "
                        f"{ss / 1024:.1f} | {ss / sd:.2f}x |")
        lines += part + [""]
        print("\n".join(part), flush=True)

        rows = bench_cold_compile(args.runs, [SEED / "scenes" / f"{n}.json" for n in names] + SHOWCASES)
        part = ["## Cold compile (kernel cache off, warm process)", "",
                "| scene | objects | layout | tables | wall ms | CPU ms | IR | verify | optimize | codegen | load |",
                "|---|---|---|---|---|---|---|---|---|---|---|"]
        for name, n, layout, tables, w, c, st in rows:
            part.append(f"| {name} | {n} | {layout} | {'on' if tables else 'off'} | {w * 1e3:.0f} | {c * 1e3:.0f} | "
                        + " | ".join(f"{st.get(k, 0) * 1e3:.0f}" for k in ("ir", "verify", "optimize", "codegen", "load"))
                        + " |")
        lines += part + [""]
        print("\n".join(part), flush=True)

        whole = bench_whole(args.runs, args.whole.split(",") if args.whole else names, tmp)
        part = ["## Whole-process `sdfc render`, 640x480, 1 thread", "",
                "| scene | cold s | warm s | cold CPU s | warm CPU s | paper binary s (best mode) | warm / paper "
                "| warm CPU / paper |", "|---|---|---|---|---|---|---|---|"]
        for name, cold, warm, cold_cpu, warm_cpu in whole:
            p = paper.get(name, {}).get("best")
            ratio = f"{warm / p:.2f}x | {warm_cpu / p:.2f}x" if p else "- | -"
            part.append(f"| {name} | {cold:.3f} | {warm:.3f} | {cold_cpu:.3f} | {warm_cpu:.3f} | {p or '-'} | {ratio} |")
        lines += part + [""]
        print("\n".join(part), flush=True)

        watch = bench_watch(args.runs, tmp)
        part = ["## `sdfc watch` edit-to-image, example_scene0, 640x480, 2 threads", "",
                "| edit | ms | the watch's last line |", "|---|---|---|"]
        for kind, (t_med, line) in watch.items():
            part.append(f"| {kind} | {t_med * 1e3:.0f} | `{re.sub(r' -> [^ ]*$', '', line)}` |")
        lines += part + [""]
        print("\n".join(part), flush=True)
    if args.out:
        Path(args.out).write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
