"""The short fuzz budget CI runs (about 30 s): every generated script or JSON scene
loads to a finite, valid model or fails with a well-formed positioned SdfcError, within
the hang limit; a few that check ok are rendered at 8x6 and must have finite pixels.
bench/fuzz.py runs the same generators for a long campaign."""
from __future__ import annotations

import os
import tempfile

from hypothesis import HealthCheck, given, settings

from oracle import check_case, render_case
from strategies import extreme_vector_cases, include_cases, json_cases, sdf_cases

FAST = settings(max_examples=int(os.environ.get("SDFC_FUZZ_EXAMPLES", "150")), deadline=None,
                suppress_health_check=list(HealthCheck), derandomize=True)


def run(case, render: bool = False):
    with tempfile.TemporaryDirectory() as folder:
        os.mkfifo(os.path.join(folder, "fifo.sdf"))
        os.symlink("/dev/zero", os.path.join(folder, "zero.sdf"))
        res = check_case(case, folder)
    assert res.outcome in ("ok", "error"), (res.outcome, res.detail, case)
    if render and res.outcome == "ok":
        r = render_case(res.scene)
        assert r.outcome in ("ok", "error"), (r.outcome, r.detail, case)
    return res


@FAST
@given(sdf_cases())
def test_scripts(case):
    run(case)


@FAST
@given(json_cases())
def test_json_scenes(case):
    run(case)


@settings(FAST, max_examples=40)
@given(include_cases())
def test_include_graphs(case):
    run(case)


@FAST
@given(extreme_vector_cases())
def test_extremes_inside_vectors(case):
    run(case)


@settings(FAST, max_examples=6)
@given(sdf_cases())
def test_what_checks_ok_renders_finite_pixels(case):
    run(case, render=True)
