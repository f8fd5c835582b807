"""Rendering on Dask: throughput of a 24-unit job and what each unit costs on top.

    python bench/distributed.py [--scene examples/example_scene0.sdf] [--runs 3] [--out FILE.md]

Throughput: a 24-frame sequence (frame k: the scene with background k/23, a frame input,
so one compile per worker) and 24 bands of one 16x larger image, each rendered
  - in one process with 2 render threads (``render_scene``'s path: compile once, then
    the frames one after another), the baseline;
  - on a LocalCluster of 1 and of 2 worker processes, one thread each, through
    ``sdfc.distributed`` exactly as ``sdfc render --workers N`` does, every file
    written by the client for frames (bands: assembled, written once).
Every cluster is started and warmed (each worker compiled the scene once) before the
clock starts, so the throughput is the steady state; the configurations take turns
within each run, and each figure is the median over ``--runs`` runs.

Per-unit overhead, on a warmed 1-worker cluster, one unit at a time (median of 24):
  - scheduling: the round trip of an empty task;
  - shipping: bytes of the job + unit sent and of the result sent back, and the round
    trip of a task that only returns a frame-sized array;
  - compile: a worker's first unit of a scene, cold (a fresh disk cache) and with the
    disk cache warm (a new worker, another machine's case when caches are shared);
  - per frame once compiled: client round trip minus the worker's own render time.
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


def warm(client, job):
    """Every worker compiles the scene (one unit each, pinned to it)."""
    from sdfc.distributed import Frame, render_unit

    workers = list(client.scheduler_info()["workers"])
    futs = [client.submit(render_unit, job, Frame(i), workers=[w], pure=False) for i, w in enumerate(workers)]
    return [f.result() for f in futs]


def overheads(client, job, scene_path: str, width: int, height: int) -> dict:
    import numpy as np

    from sdfc.distributed import Frame, render_unit

    def noop():
        return None

    def array(h, w):
        return np.zeros((h, w, 3), dtype=np.float32)

    rt = []
    for _ in range(UNITS):
        t0 = time.perf_counter()
        client.submit(noop, pure=False).result()
        rt.append(time.perf_counter() - t0)
    ship = []
    for _ in range(UNITS):
        t0 = time.perf_counter()
        client.submit(array, height, width, pure=False).result()
        ship.append(time.perf_counter() - t0)
    per_unit, render_s, prepare_s = [], [], []
    for k in range(UNITS):
        unit = Frame(k, (("background", (k / 23, 0.1, 0.2)),))
        t0 = time.perf_counter()
        res = client.submit(render_unit, job, unit, pure=False).result()
        per_unit.append(time.perf_counter() - t0 - res.seconds["render"])
        render_s.append(res.seconds["render"])
        prepare_s.append(res.seconds["prepare"])
    res = render_unit(job, Frame(0))
    return {
        "schedule": statistics.median(rt),
        "ship_array": statistics.median(ship),
        "per_unit": statistics.median(per_unit),
        "prepare_warm": statistics.median(prepare_s),
        "render": statistics.median(render_s),
        "job_bytes": len(pickle.dumps((job, Frame(0, (("background", (0.5, 0.1, 0.2)),), "out/f_0000.png")))),
        "result_bytes": len(pickle.dumps(res)),
    }


def compile_costs(scene_path: str, width: int, height: int) -> dict:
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
                    res = client.submit(render_unit, job, Frame(0), pure=False).result()
                    out[label] = res.seconds["prepare"]
        finally:
            if old is None:
                del os.environ["SDFC_CACHE_DIR"]
            else:
                os.environ["SDFC_CACHE_DIR"] = old
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default=str(ROOT / "examples" / "example_scene0.sdf"))
    ap.add_argument("--width", type=int, default=160)
    ap.add_argument("--height", type=int, default=120)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "distributed.md"))
    args = ap.parse_args(argv)

    from sdfc.distributed import SceneJob, local_client

    load0 = os.getloadavg()
    job, frames = frames_job(args.scene, args.width, args.height)
    band_job = SceneJob.from_path(args.scene, width=args.width * 4, height=args.height * 4)
    seq = {"1 process, 2 threads": [], "1 worker": [], "2 workers": []}
    bands = {"1 process, 2 threads": [], "1 worker": [], "2 workers": []}
    with tempfile.TemporaryDirectory() as out_dir, local_client(1) as one, local_client(2) as two:
        two.wait_for_workers(2)
        for c in (one, two):
            warm(c, job)
            warm(c, band_job)
        for _ in range(args.runs):
            seq["1 process, 2 threads"].append(single_process(job, frames, out_dir))
            seq["1 worker"].append(on_cluster(one, job, frames, out_dir))
            seq["2 workers"].append(on_cluster(two, job, frames, out_dir))
            bands["1 process, 2 threads"].append(single_process_bands(band_job))
            bands["1 worker"].append(on_cluster_bands(one, band_job))
            bands["2 workers"].append(on_cluster_bands(two, band_job))
        over = overheads(one, job, args.scene, args.width, args.height)
    comp = compile_costs(args.scene, args.width, args.height)
    load1 = os.getloadavg()

    def table(title, runs, unit):
        base = statistics.median(runs["1 process, 2 threads"])
        lines = [f"### {title}", "", f"| configuration | median s | {unit}/s | vs 1 process, 2 threads | runs s |",
                 "|---|---|---|---|---|"]
        for name, ts in runs.items():
            m = statistics.median(ts)
            lines.append(f"| {name} | {m:.3f} | {UNITS / m:.1f} | {base / m:.2f}x | "
                         + ", ".join(f"{t:.3f}" for t in ts) + " |")
        return lines

    scene_name = Path(args.scene).name
    lines = [
        "# Rendering on Dask: throughput and per-unit overhead",
        "",
        f"`python bench/distributed.py --runs {args.runs}` on {machine()}; scene `{scene_name}`.",
        f"Load average {load0[0]:.1f} at the start, {load1[0]:.1f} at the end (a shared VM: other work",
        "was running, so the ratios, measured side by side with the configurations taking turns, say",
        "more than the seconds).",
        "",
        *table(f"24 frames of {args.width}x{args.height} (2x2 samples), each written by the client", seq,
               "frames"),
        "",
        *table(f"24 bands of one {args.width * 4}x{args.height * 4} image, assembled by the client", bands, "bands"),
        "",
        "### Per-unit overhead (warmed 1-worker cluster, one unit at a time, medians of 24)",
        "",
        "| what | value |",
        "|---|---|",
        f"| scheduling: empty task round trip | {over['schedule'] * 1e3:.1f} ms |",
        f"| shipping: task returning a {args.width}x{args.height} float32 RGB array | {over['ship_array'] * 1e3:.1f} ms |",
        f"| job + unit sent per task (pickled) | {over['job_bytes']:,} bytes |",
        f"| result sent back per frame (pickled) | {over['result_bytes']:,} bytes |",
        f"| per frame once compiled: round trip minus the worker's render | {over['per_unit'] * 1e3:.1f} ms |",
        f"| of which on the worker: scene lookup and frame inputs (`prepare`) | {over['prepare_warm'] * 1e3:.2f} ms |",
        f"| the worker's render of one frame (1 thread) | {over['render'] * 1e3:.1f} ms |",
        f"| compile: a fresh worker's first unit, empty disk cache | {comp['cold'] * 1e3:.0f} ms |",
        f"| compile: a fresh worker's first unit, kernels in the disk cache | {comp['disk_cache'] * 1e3:.0f} ms |",
        "",
    ]
    text = "\n".join(lines)
    print(text)
    if args.out:
        Path(args.out).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
