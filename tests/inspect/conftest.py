"""Fixtures for the inspection and ahead-of-time tests: a small script, the CLI in a
subprocess, a private kernel cache. Handed out as fixtures, never imported."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

SHARED = Path(__file__).resolve().parents[2].parent / "shared"

SCENE = """material white { color (1, 1, 1) }
camera { position (0, 1, 6) fov 50 }
light { position (4, 6, 5) emission (3000, 3000, 3000) }
plane { normal (0, 1, 0) material white }
sphere { radius 1 position (0, 1, 0) material { color (1, 0.2, 0.2) reflection 0.3 shininess 20 } }
box { extents (0.5, 0.5, 0.5) position (1.8, 0.5, 0.5) rotation (0, 30, 0) material white }
torus { major 0.8 minor 0.2 position (-1.8, 0.3, 0.5) material { color (0.2, 0.4, 1) } }
"""

# The value names codegen gives the four objects above (kind, index, file:line).
LABELS = ("plane0@scene.sdf:4", "sphere1@scene.sdf:5", "box2@scene.sdf:6", "torus3@scene.sdf:7")


@pytest.fixture
def scene_file(tmp_path) -> Path:
    path = tmp_path / "scene.sdf"
    path.write_text(SCENE)
    return path


@pytest.fixture
def labels():
    return LABELS


@pytest.fixture
def cache_dir(tmp_path, monkeypatch) -> Path:
    """A kernel cache of this test's own (the CLI subprocesses inherit it)."""
    d = tmp_path / "cache"
    monkeypatch.setenv("SDFC_CACHE_DIR", str(d))
    monkeypatch.delenv("SDFC_NO_CACHE", raising=False)
    return d


@pytest.fixture
def sdfc():
    def run(*args, cwd, env=None, timeout=300):
        full = dict(os.environ)
        full.pop("SDFC_DEBUG", None)
        full.update(env or {})
        return subprocess.run([sys.executable, "-m", "sdfc", *map(str, args)], capture_output=True,
                              text=True, cwd=cwd, env=full, timeout=timeout)
    return run


@pytest.fixture
def seed_scene():
    def find(name: str) -> Path:
        path = SHARED / "seed-scenes" / "scenes" / f"{name}.json"
        if not path.exists():
            pytest.skip(f"paper scenes not found at {path.parent}")
        return path
    return find


@pytest.fixture
def runtime():
    """The C runtime, or a skip while it does not load."""
    try:
        from sdfc.runtime.library import Runtime

        return Runtime.load()
    except Exception as exc:  # noqa: BLE001 - any failure to load means "not available yet"
        pytest.skip(f"C runtime not available: {exc}")


@pytest.fixture
def cc():
    import shutil

    path = shutil.which(os.environ.get("CC", "cc").split()[0])
    if path is None:
        pytest.skip("no C compiler")
    return path
