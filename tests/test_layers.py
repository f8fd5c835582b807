"""The layer rules of pyproject.toml's [tool.importlinter] contracts hold for the installed
package: language imports no compiler, runtime or app module; the runtime's Python face
no compiler or app module; the compiler no app module; no import cycles inside compiler/.
"""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def lint_imports() -> str:
    exe = Path(sys.executable).with_name("lint-imports")
    if not exe.exists():
        found = shutil.which("lint-imports")
        if found is None:
            pytest.fail("lint-imports (import-linter, a test extra) is not installed")
        exe = Path(found)
    return str(exe)


def test_import_contracts_are_kept(tmp_path):
    # From a folder without sdfc/ in it, so the installed package is what is analysed.
    done = subprocess.run([lint_imports(), str(ROOT / "pyproject.toml")], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    assert "4 kept, 0 broken" in done.stdout
