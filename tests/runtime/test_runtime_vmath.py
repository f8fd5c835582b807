"""The runtime's branch-free pow (runtime/vmath.h), used for the specular highlight,
against double-precision pow: the vectorizable version must not move a pixel."""
from __future__ import annotations

import subprocess
from pathlib import Path

HERE = Path(__file__).resolve().parent


def test_pow_unit_matches_pow(tmp_path, c_compiler):
    exe = c_compiler(HERE / "vmath_check.c", tmp_path / "vmath_check", "-O2", "-std=c11", "-mavx2",
                     "-fno-math-errno")
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True, timeout=30).stdout.splitlines()
    errors = {float(f[1]): (float(f[2]), float(f[3])) for f in map(str.split, out) if f[0] == "exponent"}
    assert len(errors) == 10
    for y, (visible, anywhere) in errors.items():
        # ~10 float ulps where a highlight can show; below, log2's own rounding at
        # |log2 x| ~ 100 costs up to ~1e-5 of a value under 1e-3.
        assert visible < 2e-6 and anywhere < 3e-5, f"x^{y}: relative errors {visible}, {anywhere}"
    special = dict(line.split() for line in out if not line.startswith("exponent"))
    assert float(special["zero_to_zero"]) == 1.0  # powf's 0^0
    assert float(special["zero_to_two"]) == 0.0
    assert float(special["one_to_1000"]) == 1.0
    assert float(special["half_to_zero"]) == 1.0
    assert abs(float(special["above_one"]) - 1.0) < 1e-5
    assert float(special["select_nan"]) == 2.0
