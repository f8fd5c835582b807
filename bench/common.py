"""What every bench shares: the machine line, the paper's timings, medians, scene paths."""
from __future__ import annotations

import platform
import re
import statistics
import subprocess
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
SEED = SHARED / "seed-scenes"


def machine() -> str:
    model = platform.processor() or "unknown cpu"
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        m = re.search(r"Model name:\s*(.+)", out)
        if m:
            model = m.group(1).strip()
    except OSError:
        pass
    import os

    return f"{model}, {os.cpu_count()} cores, {platform.system()} {platform.release()}"


def median_time(fn, runs: int, clock=time.perf_counter) -> float:
    """Median of ``clock`` over ``runs`` calls: wall time, or pass time.process_time."""
    times = []
    for _ in range(runs):
        t0 = clock()
        fn()
        times.append(clock() - t0)
    return statistics.median(times)


def median_cpu_time(fn, runs: int) -> float:
    """Median of the process's CPU time over ``runs`` calls (single-threaded work)."""
    return median_time(fn, runs, time.process_time)


def interleaved_cpu_medians(runtime, specs: dict, runs: int) -> dict:
    """key -> median CPU seconds of one-thread renders of each spec, the specs taken in
    turn run by run (so a slow minute of a shared machine falls on all of them)."""
    times = {k: [] for k in specs}
    for _ in range(runs):
        for k, spec in specs.items():
            c0 = time.process_time()
            runtime.render(spec, threads=1)
            times[k].append(time.process_time() - c0)
    return {k: statistics.median(v) for k, v in times.items()}


def paper_times() -> dict:
    """scene -> {ray, object, mixed, best} seconds, from the seed README's table."""
    text = (SEED / "README.md").read_text()
    out = {}
    for line in text.splitlines():
        m = re.match(r"\|\s*(\w+)(?: \(paper: \w+\))?\s*\|\s*([\d.]+)\s*\|\s*([\d.]+)\s*\|\s*([\d.]+)\s*\|\s*(\w+)\s*\|", line)
        if m:
            name, ray, obj, mixed, best = m.groups()
            t = {"ray": float(ray), "object": float(obj), "mixed": float(mixed)}
            out[name] = {**t, "best": min(t.values()), "best_mode": best}
    return out


def seed_scenes():
    return sorted((SEED / "scenes").glob("*.json"))
