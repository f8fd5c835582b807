"""Rendering on Dask: throughput of 24-unit jobs and what each unit costs on top.

    python bench/distributed.py [--anim examples/anim_flythrough.sdf] [--scene examples/example_scene0.sdf]
                                [--runs 3] [--out FILE.md]

Throughput, three 24-unit jobs, each rendered
  - in one process with 2 render threads, the baseline (an animation: ``sdfc render
    ANIM -o out/frame_####.png --threads 2``'s path, ``animation.Sequence``, compiled
    once, frames one after another, each written; the others: ``render_unit`` in this
    process, the same code a worker runs, without Dask);
  - on a LocalCluster of 1 and of 2 worker processes, one thread each, through
    ``sdfc.distributed`` exactly as ``sdfc render --workers N`` does, every file
    written by the client:
  1. an animated sequence: frames 0..23 of ``--anim`` (the camera moves; every worker
     compiles the sequence's kernels once and evaluates the script per frame);
  2. a ``--vary`` sequence: the scene with background k/23 (a frame input: one compile
     per worker);
  3. 24 bands of one 16x larger image of the scene, assembled by the client.
Every cluster is started and warmed (each worker compiled each job once) before the
clock starts, so the throughput is the steady state; the configurations take turns
within each run, and each figure is the median over ``--runs`` runs.

Per-unit overhead, on a warmed 1-worker cluster, one unit at a time (medians of 24):
  - scheduling: the round trip of an empty task;
  - shipping: the round trip of a task that only returns a frame-sized array, as the
    float32 radiance and as the 8-bit codes a worker now ships for 8-bit outputs (also
    at 1920x1080), and the pickled bytes of job + unit and of a result;
  - per frame once compiled, animated and --vary: the client's round trip minus the
    worker's render, and the worker's own parts of it (evaluating the script at the
    frame, or the lookup of the planned scene; encoding the 8-bit codes);
  - the parameter block of an animated frame, computed per slot (as before this
    change) and once per primitive or ball (now), side by side;
  - compile: a fresh worker's first unit of a job, cold (a fresh disk cache) and with
    the kernels in the disk cache (a new worker, or another machine sharing a cache).
"""
from __future__ import annotations

import argparse
import os
import pickle
import statistics
import sys
import tempfile
import time
from pathlib import Path

# This file is named like Dask's package, and Python puts a script's folder first on
# sys.path: take it off, or `import distributed` would import this bench.
_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or os.getcwd()).resolve() != _HERE]


def _common():
    import importlib.util

    spec = importlib.util.spec_from_file_location("bench_common", _HERE / "common.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


_c = _common()
ROOT, machine = _c.ROOT, _c.machine

UNITS = 24


def anim_job(scene: str, width: int, height: int):
    from sdfc.distributed import SceneJob

    return SceneJob.from_path(scene, width=width, height=height)


def single_process_anim(scene: str, width: int, height: int, out_dir: str) -> float:
    """The baseline of an animation: `sdfc render ANIM -o out/frame_####.png --threads 2`."""
    from sdfc import image_io
    from sdfc.animation import Sequence, frame_path

    seq = Sequence(scene, width=width, height=height)
    seq.compiled()  # outside the clock, as the workers are warmed
    s = seq.settings
    t0 = time.perf_counter()
    for k in range(UNITS):
        res = seq.render_frame(k, threads=2)
        image_io.write_image(frame_path(os.path.join(out_dir, "a_####.png"), k), res.rgb, s.display, s.exposure)
    return time.perf_counter() - t0


def on_cluster_anim(client, job, out_dir: str, gaps: list) -> float:
    """The wall time; appends to ``gaps`` the worker time per frame not spent on a unit
    (wall x workers - the units' own prepare + render + encode, over the frames): the
    per-frame overhead of the sequence as it runs, units in flight."""
    from sdfc.distributed import render_animation

    workers = len(client.scheduler_info()["workers"])
    t0 = time.perf_counter()
    report = render_animation(job, os.path.join(out_dir, "b_####.png"), range(UNITS), client=client)
    wall = time.perf_counter() - t0
    busy = sum(sum(r.seconds.values()) for r in report.results)
    gaps.append((wall * workers - busy) / UNITS)
    return wall


def frames_job(scene: str, width: int, height: int):
    from sdfc.distributed import SceneJob

    job = SceneJob.from_path(scene, width=width, height=height)
    frames = [{"background": (k / (UNITS - 1), 0.3, 0.5)} for k in range(UNITS)]
    return job, frames


def single_process(job, frames, out_dir: str) -> float:
    """The baseline: one process, 2 threads, compiled once (the same in-process path a
    worker runs, without Dask), 24 frames written in turn."""
    from dataclasses import replace

    from sdfc import image_io
    from sdfc.distributed import Frame, frame_path, render_unit

    job2 = replace(job, threads=2)
    render_unit(job2, Frame(0))  # compile (and warm) outside the clock
    t0 = time.perf_counter()
    for k, changes in enumerate(frames):
        res = render_unit(job2, Frame(k, tuple(changes.items())))
        s = job2.scene(changes=tuple(changes.items())).settings
        image_io.write_image(frame_path(os.path.join(out_dir, "p_####.png"), k), res.rgb, s.display, s.exposure)
    return time.perf_counter() - t0


def single_process_bands(job) -> float:
    from dataclasses import replace

    from sdfc.distributed import Frame, render_unit

    job2 = replace(job, threads=2)
    render_unit(job2, Frame(0))
    t0 = time.perf_counter()
    render_unit(job2, Frame(0))
    return time.perf_counter() - t0


def on_cluster(client, job, frames, out_dir: str) -> float:
    from sdfc.distributed import render_frames

    t0 = time.perf_counter()
    render_frames(job, frames, os.path.join(out_dir, "d_####.png"), client=client)
    return time.perf_counter() - t0


def on_cluster_bands(client, job) -> float:
    from sdfc.distributed import render_bands

    t0 = time.perf_counter()
    render_bands(job, client=client, bands=UNITS)
    return time.perf_counter() - t0


def warm(client, job, animated: bool = False):
    """Every worker compiles the job (one unit each, pinned to it)."""
    from sdfc.distributed import Frame, render_unit

    workers = list(client.scheduler_info()["workers"])
    futs = [client.submit(render_unit, job, Frame(i, animated=animated), workers=[w], pure=False)
            for i, w in enumerate(workers)]
    return [f.result() for f in futs]


def overheads(client, job, anim, width: int, height: int) -> dict:
    import numpy as np

    from sdfc.distributed import Frame, render_unit

    def noop():
        return None

    def array(h, w, dtype):
        return np.zeros((h, w, 3), dtype=dtype)

    def round_trips(fn, *args):
        out = []
        for _ in range(UNITS):
            t0 = time.perf_counter()
            client.submit(fn, *args, pure=False).result()
            out.append(time.perf_counter() - t0)
        return statistics.median(out)

    out = {"schedule": round_trips(noop)}
    for label, (h, w) in (("", (height, width)), ("_hd", (1080, 1920))):
        out["ship_f32" + label] = round_trips(array, h, w, np.float32)
        out["ship_u8" + label] = round_trips(array, h, w, np.uint8)

    def per_frame(make):
        over, render, prepare, encode = [], [], [], []
        for k in range(UNITS):
            t0 = time.perf_counter()
            res = client.submit(render_unit, *make(k), pure=False).result()
            # the 8-bit codes are the display transform the client would run otherwise
            over.append(time.perf_counter() - t0 - res.seconds["render"] - res.seconds["encode"])
            render.append(res.seconds["render"])
            prepare.append(res.seconds["prepare"])
            encode.append(res.seconds["encode"])
        m = statistics.median
        return {"over": m(over), "render": m(render), "prepare": m(prepare), "encode": m(encode)}

    codes = ("filmic", 0.0)
    out["anim"] = per_frame(lambda k: (anim, Frame(k, (), "", animated=True, codes=codes)))
    out["vary"] = per_frame(lambda k: (job, Frame(k, (("background", (k / 23, 0.1, 0.2)),), "", codes=codes)))
    res = render_unit(job, Frame(0))
    out["job_bytes"] = len(pickle.dumps((job, Frame(0, (("background", (0.5, 0.1, 0.2)),), "out/f_0000.png"))))
    out["anim_job_bytes"] = len(pickle.dumps((anim, Frame(7, (), "out/f_0007.png", animated=True, codes=codes))))
    out["result_f32_bytes"] = len(pickle.dumps(res))
    out["result_u8_bytes"] = len(pickle.dumps(render_unit(job, Frame(0, codes=codes))))
    return out


def param_block(anim_path: str, width: int, height: int, runs: int = 24) -> dict:
    """An animated frame's parameter block: per slot (each slot recomputing its
    primitive's or ball's numbers, as before) against once per primitive or ball."""
    from sdfc.animation import Sequence

    seq = Sequence(anim_path, width=width, height=height)
    layout = seq.compiled().params
    scenes = [seq.scene(k) for k in range(runs)]
    per_slot, once = [], []
    for sc in scenes:  # side by side, frame by frame
        t0 = time.perf_counter()
        a = [float(slot.value(sc)) for slot in layout.slots]
        t1 = time.perf_counter()
        b = layout.values(sc)
        t2 = time.perf_counter()
        assert a == b
        per_slot.append(t1 - t0)
        once.append(t2 - t1)
    return {"slots": len(layout.slots), "per_slot": statistics.median(per_slot), "once": statistics.median(once)}


def compile_costs(scene_path: str, width: int, height: int, animated: bool = False) -> dict:
    """A fresh worker's first unit: cold (empty disk cache) and from the disk cache."""
    from sdfc.distributed import Frame, SceneJob, local_client, render_unit

    out = {}
    with tempfile.TemporaryDirectory() as cache:
        old = os.environ.get("SDFC_CACHE_DIR")
        os.environ["SDFC_CACHE_DIR"] = cache  # the workers started below inherit it
        try:
            job = SceneJob.from_path(scene_path, width=width, height=height)
            for label in ("cold", "disk_cache"):
                with local_client(1) as client:
                    res = client.submit(render_unit, job, Frame(0, animated=animated), pure=False).result()
                    # an animated unit's compile is in its render part (Sequence.render_frame)
                    out[label] = res.seconds["prepare"] + (res.seconds["render"] if animated else 0.0)
        finally:
            if old is None:
                del os.environ["SDFC_CACHE_DIR"]
            else:
                os.environ["SDFC_CACHE_DIR"] = old
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--anim", default=str(ROOT / "examples" / "anim_flythrough.sdf"))
    ap.add_argument("--scene", default=str(ROOT / "examples" / "example_scene0.sdf"))
    ap.add_argument("--width", type=int, default=160)
    ap.add_argument("--height", type=int, default=120)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "distributed.md"))
    args = ap.parse_args(argv)

    from sdfc.distributed import SceneJob, local_client

    started = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    load0 = os.getloadavg()
    w, h = args.width, args.height
    anim = anim_job(args.anim, w, h)
    job, frames = frames_job(args.scene, w, h)
    band_job = SceneJob.from_path(args.scene, width=w * 4, height=h * 4)
    names = ("1 process, 2 threads", "1 worker", "2 workers")
    anims, seq, bands = ({n: [] for n in names} for _ in range(3))
    cpu = {id(t): {n: [] for n in names} for t in (anims, seq, bands)}
    gaps = {1: [], 2: []}
    with tempfile.TemporaryDirectory() as out_dir, local_client(1) as one, local_client(2) as two:
        two.wait_for_workers(2)
        for c in (one, two):
            warm(c, anim, animated=True)
            warm(c, job)
            warm(c, band_job)
        def cpu_all() -> float:
            """CPU seconds of every process: this one (client, schedulers) and all workers."""
            return time.process_time() + sum(sum(c.run(time.process_time).values()) for c in (one, two))

        def timed(table, name, fn, *a):
            c0 = cpu_all()
            table[name].append(fn(*a))
            cpu[id(table)][name].append(cpu_all() - c0)

        for _ in range(args.runs):
            timed(anims, names[0], single_process_anim, args.anim, w, h, out_dir)
            timed(anims, names[1], on_cluster_anim, one, anim, out_dir, gaps[1])
            timed(anims, names[2], on_cluster_anim, two, anim, out_dir, gaps[2])
            timed(seq, names[0], single_process, job, frames, out_dir)
            timed(seq, names[1], on_cluster, one, job, frames, out_dir)
            timed(seq, names[2], on_cluster, two, job, frames, out_dir)
            timed(bands, names[0], single_process_bands, band_job)
            timed(bands, names[1], on_cluster_bands, one, band_job)
            timed(bands, names[2], on_cluster_bands, two, band_job)
        over = overheads(one, job, anim, w, h)
    block = param_block(args.anim, w, h)
    block_turntable = param_block(str(ROOT / "examples" / "anim_turntable.sdf"), w, h)
    comp = compile_costs(args.scene, w, h)
    comp_anim = compile_costs(args.anim, w, h, animated=True)
    load1 = os.getloadavg()

    ms = lambda v: f"{v * 1e3:.1f} ms"  # noqa: E731

    def table(title, runs, unit):
        """Medians, their ratio, and the median of the ratios within each run (the
        configurations ran back to back there, so a change of the machine's load
        between runs cancels)."""
        base = statistics.median(runs[names[0]])
        used = cpu[id(runs)]
        base_cpu = statistics.median(used[names[0]])
        lines = [f"### {title}", "", f"| configuration | median s | {unit}/s | vs 1 process, 2 threads: "
                 "of the medians | median of the per-run ratios | CPU s per unit, all processes | "
                 "CPU vs 1 process | runs s |", "|---|---|---|---|---|---|---|---|"]
        for name, ts in runs.items():
            m = statistics.median(ts)
            paired = statistics.median(b / t for b, t in zip(runs[names[0]], ts))
            c = statistics.median(used[name])
            lines.append(f"| {name} | {m:.3f} | {UNITS / m:.1f} | {base / m:.2f}x | {paired:.2f}x | "
                         f"{c / UNITS:.3f} | {base_cpu / c:.2f}x | " + ", ".join(f"{t:.3f}" for t in ts) + " |")
        return lines

    a, v = over["anim"], over["vary"]
    lines = [
        "# Rendering on Dask: throughput and per-unit overhead",
        "",
        f"`python bench/distributed.py --runs {args.runs}`, {started}, on {machine()};",
        f"animation `{Path(args.anim).name}` (frames 0..23), still scene `{Path(args.scene).name}`.",
        f"Load average {load0[0]:.1f} at the start, {load1[0]:.1f} at the end (a shared VM: other work",
        "was running, so the ratios, measured side by side with the configurations taking turns, say",
        "more than the seconds).",
        "",
        *table(f"24 frames of an animation, {w}x{h}, each written (PNG) by the client", anims, "frames"),
        "",
        f"Per-frame overhead as the sequence runs (units in flight: worker time per frame not spent in a "
        f"unit's prepare, render and encode, median of the runs): 1 worker {ms(statistics.median(gaps[1]))}, "
        f"2 workers {ms(statistics.median(gaps[2]))}.",
        "",
        *table(f"24 --vary frames of {w}x{h} (background k/23), each written by the client", seq, "frames"),
        "",
        *table(f"24 bands of one {w * 4}x{h * 4} image, assembled by the client", bands, "bands"),
        "",
        "### Per-unit overhead (warmed 1-worker cluster, one unit at a time, medians of 24)",
        "",
        "| what | animated frame | --vary frame |",
        "|---|---|---|",
        f"| per frame once compiled: round trip minus the worker's render and display transform | {ms(a['over'])} | {ms(v['over'])} |",
        f"| of which on the worker, before the render (`prepare`: the script evaluated at the frame / the planned scene looked up) | {ms(a['prepare'])} | {ms(v['prepare'])} |",
        f"| the display transform to 8-bit codes (filmic), on the worker (the client's work when floats are shipped) | {ms(a['encode'])} | {ms(v['encode'])} |",
        f"| the worker's render of one frame (1 thread; an animated one includes its parameter block) | {ms(a['render'])} | {ms(v['render'])} |",
        f"| job + unit sent per task (pickled) | {over['anim_job_bytes']:,} bytes | {over['job_bytes']:,} bytes |",
        f"| compile: a fresh worker's first unit, empty disk cache | {comp_anim['cold'] * 1e3:.0f} ms | {comp['cold'] * 1e3:.0f} ms |",
        f"| compile: a fresh worker's first unit, kernels in the disk cache | {comp_anim['disk_cache'] * 1e3:.0f} ms | {comp['disk_cache'] * 1e3:.0f} ms |",
        "",
        "| what | value |",
        "|---|---|",
        f"| scheduling: empty task round trip | {ms(over['schedule'])} |",
        f"| shipping: task returning a {w}x{h} RGB array, float32 / 8-bit codes | {ms(over['ship_f32'])} / {ms(over['ship_u8'])} |",
        f"| shipping: task returning a 1920x1080 RGB array, float32 / 8-bit codes | {ms(over['ship_f32_hd'])} / {ms(over['ship_u8_hd'])} |",
        f"| result sent back per {w}x{h} frame (pickled), float32 / 8-bit codes | {over['result_f32_bytes']:,} / {over['result_u8_bytes']:,} bytes |",
        f"| parameter block of a `{Path(args.anim).name}` frame ({block['slots']} slots): per slot (before) / once per primitive or ball (now) | {ms(block['per_slot'])} / {ms(block['once'])} ({block['per_slot'] / block['once']:.1f}x) |",
        f"| parameter block of an `anim_turntable.sdf` frame ({block_turntable['slots']} slots): per slot (before) / once per primitive or ball (now) | {ms(block_turntable['per_slot'])} / {ms(block_turntable['once'])} ({block_turntable['per_slot'] / block_turntable['once']:.1f}x) |",
        "",
    ]
    text = "\n".join(lines)
    print(text)
    if args.out:
        Path(args.out).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
