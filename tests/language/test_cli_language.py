"""sdfc check / import / dump in a subprocess: exit codes, one-line-headed messages,
never a traceback."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from sdfc.language import load, scene_difference

ROOT = Path(__file__).resolve().parents[2]
SCENES = ROOT / ".." / "shared" / "seed-scenes" / "scenes"
GOOD = "camera { fov 50 }\nlight { position (0, 5, 5)  emission (100, 100, 100) }\nsphere { radius 1  material { color (1, 1, 1) } }\n"


def sdfc(*args, cwd=None):
    proc = subprocess.run([sys.executable, "-m", "sdfc", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=60)
    assert "Traceback" not in proc.stderr and "Traceback" not in proc.stdout
    return proc


def test_check_good_files(tmp_path):
    (tmp_path / "a.sdf").write_text(GOOD)
    (tmp_path / "b.sdf").write_text(GOOD + "torus { major 1  minor 2  material { color (1, 1, 1) } }\n")
    proc = sdfc("check", "a.sdf", "b.sdf", cwd=tmp_path)
    assert proc.returncode == 0
    assert proc.stdout.splitlines() == ["a.sdf: ok", "b.sdf: ok"]
    assert proc.stderr.startswith("b.sdf:4:24: warning: torus minor radius 2 is larger")


def test_check_reports_each_bad_file_and_fails(tmp_path):
    (tmp_path / "good.sdf").write_text(GOOD)
    (tmp_path / "bad.sdf").write_text("sphere { radus 1 }\n")
    proc = sdfc("check", "bad.sdf", "good.sdf", "missing.sdf", cwd=tmp_path)
    assert proc.returncode == 1
    assert proc.stdout.splitlines() == ["good.sdf: ok"]
    err = proc.stderr.splitlines()
    assert err[0] == "bad.sdf:1:10: error: sphere has no property 'radus'; did you mean 'radius'?"
    assert err[1] == "   1 | sphere { radus 1 }"
    assert err[2] == "     |          ^^^^^"
    assert err[3] == "sdfc: error: cannot read 'missing.sdf': No such file or directory"


def test_check_with_overrides(tmp_path):
    (tmp_path / "a.sdf").write_text(GOOD)
    assert sdfc("check", "a.sdf", "--set", "width=320", cwd=tmp_path).returncode == 0
    proc = sdfc("check", "a.sdf", "--set", "width=0", cwd=tmp_path)
    assert proc.returncode == 1 and proc.stderr == "sdfc: error: width must be at least 1, got 0\n"
    proc = sdfc("check", "a.sdf", "--set", "width", cwd=tmp_path)
    assert proc.returncode == 1 and proc.stderr == "sdfc: error: --set expects NAME=VALUE, got 'width'\n"


def test_check_bad_corpus_never_tracebacks():
    bad = sorted((ROOT / "tests" / "language" / "bad").glob("*.sdf"))
    proc = sdfc("check", *bad)
    assert proc.returncode == 1 and proc.stdout == ""
    heads = [line for line in proc.stderr.splitlines() if ": error: " in line]
    assert len(heads) == len(bad)


def test_check_examples():
    examples = sorted((ROOT / "examples").glob("*.sdf"))
    proc = sdfc("check", *examples)
    assert proc.returncode == 0, proc.stderr
    assert len(proc.stdout.splitlines()) == len(examples)


@pytest.mark.skipif(not SCENES.is_dir(), reason="paper scenes not found")
def test_import_writes_an_equivalent_script(tmp_path):
    src = SCENES / "example_scene0.json"
    out = tmp_path / "scene.sdf"
    proc = sdfc("import", src, "-o", out)
    assert proc.returncode == 0 and proc.stdout == "" and proc.stderr == ""
    assert scene_difference(load(src), load(out)) is None
    assert [p.name for p in tmp_path.iterdir()] == ["scene.sdf"]  # no temporary left behind
    to_stdout = sdfc("import", src)
    assert to_stdout.returncode == 0 and to_stdout.stdout == out.read_text()


def test_import_refuses_to_overwrite_its_input(tmp_path):
    src = tmp_path / "s.json"
    src.write_text('{"camera": {"fov": 60, "position": {"x": 0, "y": 0, "z": 0}, '
                   '"rotation": {"x": 0, "y": 0, "z": 0}}, "objects": []}')
    before = src.read_text()
    proc = sdfc("import", "s.json", "-o", "./s.json", cwd=tmp_path)
    assert proc.returncode == 1
    assert proc.stderr.startswith("sdfc: error: refusing to overwrite the input 's.json'")
    assert src.read_text() == before


def test_import_of_bad_json(tmp_path):
    (tmp_path / "s.json").write_text('{"camera": ')
    proc = sdfc("import", "s.json", "-o", "s.sdf", cwd=tmp_path)
    assert proc.returncode == 1 and proc.stderr.startswith("s.json:1:12: error: invalid JSON")
    assert not (tmp_path / "s.sdf").exists()


def test_dump_shows_the_evaluated_model(tmp_path):
    (tmp_path / "a.sdf").write_text(GOOD + "group { translate (2, 0, 0)  scale 2\n"
                                    "  union { material { color (1, 0, 0) }  box { extents (1, 1, 1) }  sphere { radius 1 } }\n}\n")
    proc = sdfc("dump", "a.sdf", cwd=tmp_path)
    assert proc.returncode == 0
    out = proc.stdout
    for needle in ("camera  position (0, 0, 0)", "width             640", "inline#1", "#0  sphere  radius 1",
                   "#1  union  material inline#2", "offset (2, 0, 0)  scale 2", "[a.sdf:5]", "[a.sdf:3]"):
        assert needle in out, needle
    bad = sdfc("dump", "nope.sdf", cwd=tmp_path)
    assert bad.returncode == 1 and bad.stderr == "sdfc: error: cannot read 'nope.sdf': No such file or directory\n"
