"""Every per-ray loop of the runtime (marked PER_RAY) is vectorized with 256-bit vectors
in every shading variant that contains it, under the flags setup.py builds with: the
shading is meant to run as packed AVX2, and a small edit (a ternary over a float
operation, a call to floorf) silently turns a loop scalar. The f64 units (shade_f64.c,
camera_f64.c: the same loops with REAL double, runtime/real.h) are checked too."""
from __future__ import annotations

import re
import shutil
import subprocess
from collections import defaultdict

import pytest

def build_flags() -> list:
    """The flags the shipped library is built with (runtime/cflags.py, read by setup.py)."""
    from sdfc.runtime import cflags

    return [*cflags.CFLAGS, *cflags.WARNINGS]


@pytest.mark.parametrize("unit", ["shade.c", "camera.c", "shade_f64.c", "camera_f64.c"])
def test_every_per_ray_loop_is_vectorized(tmp_path, header_path, unit):
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("needs gcc for -fopt-info")
    source = unit.replace("_f64", "")  # an f64 unit includes its f32 source
    path = header_path.parent / source
    lines = path.read_text().splitlines()
    loops = [i + 2 for i, line in enumerate(lines) if line.strip() == "PER_RAY"]  # 1-based, next line
    assert loops, f"no PER_RAY loop in {source}"
    cmd = [gcc, *build_flags(), "-fPIC", f"-I{path.parent}", "-c", str(header_path.parent / unit), "-o", str(tmp_path / "x.o"),
           "-fopt-info-vec-all"]
    done = subprocess.run(cmd, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-3000:]
    wide, missed = defaultdict(int), defaultdict(int)
    for m in re.finditer(rf"{re.escape(source)}:(\d+):\d+: (optimized: loop vectorized using 32 byte|missed: couldn't vectorize loop)",
                         done.stderr):
        (wide if m.group(2).startswith("optimized") else missed)[int(m.group(1))] += 1
    for line in loops:
        assert wide[line] > 0 and missed[line] == 0, (
            f"{unit}, {source}:{line} ({lines[line - 1].strip()}): vectorized in {wide[line]} copies, "
            f"scalar in {missed[line]}"
        )
