"""The front end on the speed bench's own script: bench/parse.py times a generated
1,000-object script against its 50 ms bar (a wall-clock figure, so it lives in the bench,
not here); this checks that the script it times parses to what it claims."""
from __future__ import annotations

import importlib.util
from pathlib import Path

from sdfc.language import parse_string

BENCH = Path(__file__).resolve().parents[2] / "bench" / "parse.py"


def load_bench():
    spec = importlib.util.spec_from_file_location("bench_parse", BENCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_bench_script_has_a_thousand_objects():
    text = load_bench().generate_script(1000)
    scene = parse_string(text, "bench.sdf")
    assert len(scene.objects) == 1000
    assert len({o.span.line for o in scene.objects}) > 1  # spread over the script, not one line
