"""Inspection and compile errors: one `error` line, status 1, never a traceback."""
from __future__ import annotations

import pytest

NO_SHADOWS = """camera { position (0, 1, 6) fov 50 }
sphere { radius 1 material { color (1, 0, 0) } }
"""


def assert_one_line_error(r, needle):
    assert r.returncode == 1, (r.returncode, r.stdout, r.stderr)
    assert "Traceback" not in r.stderr
    errors = [ln for ln in r.stderr.splitlines() if "error" in ln]
    assert len(errors) == 1, r.stderr
    assert needle in errors[0], r.stderr


@pytest.mark.parametrize("cmd", [["ir"], ["asm"], ["compile", "-o", "out.o"]])
def test_missing_scene(sdfc, tmp_path, cmd):
    r = sdfc(cmd[0], "missing.sdf", *cmd[1:], cwd=tmp_path)
    assert_one_line_error(r, "cannot read 'missing.sdf'")


@pytest.mark.parametrize("cmd", ["ir", "asm", "compile", "render"])
def test_bad_target(sdfc, scene_file, tmp_path, cmd):
    r = sdfc(cmd, scene_file, "--target", "sse2", "-o", "x.png", cwd=tmp_path) if cmd in ("compile", "render") \
        else sdfc(cmd, scene_file, "--target", "sse2", cwd=tmp_path)
    assert_one_line_error(r, "--target")


def test_bad_stage_and_kernel(sdfc, scene_file, tmp_path):
    assert_one_line_error(sdfc("ir", scene_file, "--stage", "final", cwd=tmp_path), "--stage")
    nos = tmp_path / "noshadow.sdf"
    nos.write_text(NO_SHADOWS)
    assert_one_line_error(sdfc("asm", nos, "--kernel", "shadow", cwd=tmp_path), "no shadow kernel")


def test_compile_output_name(sdfc, scene_file, tmp_path):
    assert_one_line_error(sdfc("compile", scene_file, "-o", "scene.exe", cwd=tmp_path), "OUT.o")
    assert_one_line_error(sdfc("compile", scene_file, "-o", "nodir/scene", cwd=tmp_path), "does not exist")
    (tmp_path / "adir").mkdir()
    assert_one_line_error(sdfc("compile", scene_file, "-o", "adir", cwd=tmp_path), "is a directory")
    assert not list(tmp_path.glob("scene.*o"))


def test_no_c_compiler(sdfc, scene_file, tmp_path, cache_dir):
    empty = tmp_path / "bin"
    empty.mkdir()
    env = {"PATH": str(empty), "CC": ""}
    for out in ("scene.so", "scene"):
        r = sdfc("compile", scene_file, "-o", out, cwd=tmp_path, env=env)
        assert_one_line_error(r, "no C compiler found")
        assert not (tmp_path / out).exists()
    ok = sdfc("compile", scene_file, "-o", "scene.o", "--quiet", cwd=tmp_path, env=env)  # needs no compiler
    assert ok.returncode == 0, ok.stderr
    assert (tmp_path / "scene.o").stat().st_size > 0 and (tmp_path / "scene.h").exists()


def test_cache_action(sdfc, tmp_path, cache_dir):
    assert_one_line_error(sdfc("cache", "purge", cwd=tmp_path), "invalid choice")
