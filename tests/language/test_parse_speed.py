"""The front end's speed bar: a generated 1,000-object script parses and checks in
under 50 ms (bench/parse.py prints the median; here the best of a few runs, so that a
busy machine does not fail the suite)."""
from __future__ import annotations

import importlib.util
import time
from pathlib import Path

from sdfc.language import parse_string

BENCH = Path(__file__).resolve().parents[2] / "bench" / "parse.py"


def load_bench():
    spec = importlib.util.spec_from_file_location("bench_parse", BENCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_thousand_objects_parse_under_50_ms():
    text = load_bench().generate_script(1000)
    assert len(parse_string(text).objects) == 1000
    best = min(_cpu_seconds(text) for _ in range(7))
    assert best < 0.050, f"parse+check took {best * 1e3:.1f} ms"


def _cpu_seconds(text):
    t0 = time.process_time()
    parse_string(text, "bench.sdf")
    return time.process_time() - t0
