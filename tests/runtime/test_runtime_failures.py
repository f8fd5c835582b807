"""Allocation failure and thread-start failure, under AddressSanitizer and UBSan.

alloc_driver.c links the runtime's C sources directly and wraps the allocators and
pthread_create, so every allocation a render makes is made to fail in turn. Built at
-O0: the eight always-inlined shading variants take ~8 s to build under the sanitizers
at -O1, and the failure paths do not depend on the optimizer."""
from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
RUNTIME_SOURCES = ["sdfc_runtime.c", "pool.c", "camera.c", "scratch.c", "shade.c"]
WRAPS = "-Wl,--wrap=malloc,--wrap=calloc,--wrap=aligned_alloc,--wrap=pthread_create"
BASE_FLAGS = ["-O0", "-g", "-std=c11", "-mavx2", "-mfma", "-fno-math-errno", "-pthread"]
SANITIZE = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer"]


@pytest.fixture(scope="module")
def driver(tmp_path_factory, c_compiler, header_path):
    out = tmp_path_factory.mktemp("alloc") / "alloc_driver"
    sources = [str(header_path.parent / s) for s in RUNTIME_SOURCES]
    sources += [str(HERE / "c_kernels.c"), WRAPS]
    try:
        return c_compiler(HERE / "alloc_driver.c", out, *BASE_FLAGS, *SANITIZE, *sources)
    except AssertionError:  # no sanitizer runtime here: still check the failure paths
        return c_compiler(HERE / "alloc_driver.c", out, *BASE_FLAGS, *sources)


@pytest.mark.parametrize("threads", [1, 3])
def test_every_allocation_failure_returns_minus_one(driver, threads):
    env = dict(os.environ, ASAN_OPTIONS="detect_leaks=1:abort_on_error=0", UBSAN_OPTIONS="print_stacktrace=1")
    done = subprocess.run([str(driver), str(threads)], capture_output=True, text=True, env=env, timeout=60)
    assert done.returncode == 0, done.stderr[-4000:]
    assert "Sanitizer" not in done.stderr and "runtime error" not in done.stderr, done.stderr[-4000:]
    lines = done.stdout.split("\n")
    renders = [tuple(map(int, line.split())) for line in lines if line and not line.startswith("threads")]
    assert len(renders) >= 5  # camera table, worker arrays, one scratch per worker
    assert all(status == -1 for _, status, _ in renders[:-1])
    assert renders[-1][1] == 0
    assert "threads 0 1" in lines  # no thread could start: same image from the caller alone
