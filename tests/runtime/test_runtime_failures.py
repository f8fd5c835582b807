"""Allocation failure and thread-start failure, under AddressSanitizer and UBSan.

alloc_driver.c links the runtime's C sources directly and wraps the allocators and
pthread_create, so every allocation a render makes is made to fail in turn. Built at
-O0, and shade.c and shade_f64.c (36 always-inlined shading variants each, slow under
UBSan at -O1) with AddressSanitizer only: the failure paths depend on neither."""
from __future__ import annotations

import os
import shutil
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
def _runtime_sources():
    from sdfc.runtime import cflags

    return list(cflags.SOURCES)


RUNTIME_SOURCES = _runtime_sources()
WRAPS = "-Wl,--wrap=malloc,--wrap=calloc,--wrap=aligned_alloc,--wrap=pthread_create"
BASE_FLAGS = ["-O0", "-g", "-std=c11", "-mavx2", "-mfma", "-fno-math-errno", "-pthread"]
ASAN = ["-fsanitize=address", "-fno-omit-frame-pointer"]
UBSAN = ["-fsanitize=undefined", "-fno-sanitize-recover=all"]


def _build(folder: Path, header_dir: Path, sanitize: bool) -> Path:
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    sources = [header_dir / s for s in RUNTIME_SOURCES] + [HERE / "c_kernels.c", HERE / "alloc_driver.c"]

    def compile_one(src: Path) -> Path:
        extra = (ASAN + ([] if src.name in ("shade.c", "shade_f64.c") else UBSAN)) if sanitize else []
        obj = folder / (src.stem + ".o")
        cmd = [cc, *BASE_FLAGS, *extra, f"-I{header_dir}", "-c", str(src), "-o", str(obj)]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)}\n{done.stderr}")
        return obj

    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        objects = list(pool.map(compile_one, sources))
    exe = folder / "alloc_driver"
    link = [cc, *BASE_FLAGS, *((ASAN + UBSAN) if sanitize else []), *map(str, objects), WRAPS, "-lm",
            "-o", str(exe)]
    done = subprocess.run(link, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(link)}\n{done.stderr}")
    return exe


@pytest.fixture(scope="module")
def driver(tmp_path_factory, header_path):
    folder = tmp_path_factory.mktemp("alloc")
    try:
        return _build(folder, header_path.parent, sanitize=True)
    except RuntimeError:  # no sanitizer runtime here: still check the failure paths
        return _build(folder, header_path.parent, sanitize=False)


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
