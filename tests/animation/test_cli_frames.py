"""`sdfc render` of sequences in a subprocess: frame patterns, ranges, --frame/--time,
--resume, and the bad-input cases (one-line errors, non-zero exit, nothing half-written)."""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from sdfc import image_io
from sdfc.animation import Sequence, frame_path

from scenes import write  # noqa: E402 - tests/animation is on sys.path


def sdfc(*args, cwd):
    env = dict(os.environ)
    env.pop("SDFC_DEBUG", None)
    return subprocess.run([sys.executable, "-m", "sdfc", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, env=env, timeout=300)


@pytest.fixture
def scene(tmp_path):
    return write(tmp_path, "moving_objects")


def test_a_range_writes_every_frame_atomically_with_progress(tmp_path, scene):
    r = sdfc("render", scene, "-o", tmp_path / "out" / "f_####.png", "--frames", "3..6", "--threads", 1, cwd=tmp_path)
    assert r.returncode == 1 and "does not exist" in r.stderr  # the folder is not made for you
    (tmp_path / "out").mkdir()
    r = sdfc("render", scene, "-o", tmp_path / "out" / "f_####.png", "--frames", "3..6", "--threads", 1, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert sorted(os.listdir(tmp_path / "out")) == [f"f_000{k}.png" for k in range(3, 7)]  # no temporary left
    assert "frame 6 [4/4]" in r.stderr and "4 frame(s) written" in r.stdout and "compiled once" in r.stdout
    seq = Sequence(scene)
    s = seq.settings
    image_io.write_image(str(tmp_path / "want.png"), seq.render_frame(5).rgb, s.display, s.exposure)
    img = image_io.read_image(str(tmp_path / "out" / "f_0005.png"), float_pixels=True)
    assert np.array_equal(img, image_io.read_image(str(tmp_path / "want.png"), float_pixels=True))


def test_the_script_range_is_the_default_and_resume_skips_written_frames(tmp_path, scene):
    out = tmp_path / "frame_##.png"
    r = sdfc("render", scene, "-o", out, "--set", "frame_last=2", "--threads", 1, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    names = sorted(p.name for p in tmp_path.glob("frame_*.png"))
    assert names == ["frame_00.png", "frame_01.png", "frame_02.png"]
    stamp = (tmp_path / "frame_01.png").stat().st_mtime_ns
    r = sdfc("render", scene, "-o", out, "--frames", "0..4", "--resume", "--threads", 1, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "2 frame(s) written, 3 already there" in r.stdout
    assert (tmp_path / "frame_01.png").stat().st_mtime_ns == stamp
    assert (tmp_path / "frame_04.png").exists()


def test_one_frame_or_one_time_to_a_plain_name(tmp_path, scene):
    r = sdfc("render", scene, "-o", tmp_path / "a.png", "--frame", 12, "--threads", 1, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    r = sdfc("render", scene, "-o", tmp_path / "b.png", "--time", 0.5, "--threads", 1, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    a = image_io.read_image(str(tmp_path / "a.png"), float_pixels=True)
    b = image_io.read_image(str(tmp_path / "b.png"), float_pixels=True)
    assert np.array_equal(a, b)  # 0.5 s at 24 fps is frame 12


@pytest.mark.parametrize("args, message", [
    (("--frames", "0..5", "-o", "out.png"), "6 frames need a run of '#' in the output name"),
    (("--frames", "5..2", "-o", "f_##.png"), "the range is reversed"),
    (("--frames", "1-3", "-o", "f_##.png"), "--frames expects FIRST..LAST"),
    (("--frame", "-1", "-o", "out.png"), "--frame must be >= 0"),
    (("--time", "-2", "-o", "out.png"), "a time must be a finite number of seconds >= 0"),
    (("--frame", "2", "--time", "1", "-o", "out.png"), "give one of --frames, --frame and --time"),
    (("--set", "frame_last=-3", "-o", "f_##.png"), "is reversed"),
])
def test_bad_frame_requests_are_one_line_errors(tmp_path, scene, args, message):
    r = sdfc("render", scene, *args, cwd=tmp_path)
    assert r.returncode != 0
    assert message in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) <= 3  # the message, maybe the source line and caret
    assert not list(tmp_path.glob("*.png"))


def test_time_in_a_loop_bound_is_a_positioned_error_from_the_cli(tmp_path):
    path = tmp_path / "bad.sdf"
    path.write_text("for i in 0..floor(time) + 1 { sphere { radius 1  material { color (1, 1, 1) } } }\n")
    r = sdfc("render", path, "-o", tmp_path / "f_##.png", cwd=tmp_path)
    assert r.returncode == 1
    assert r.stderr.startswith(f"{path}:1:13: error: the end of a loop range cannot depend on 'time'")


def test_an_include_found_through_include_path(tmp_path, scene):
    """A sequence's script may include from an --include-path folder (not its own)."""
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "ball.sdf").write_text("material ball { color (0.2, 0.8, 0.3) }\n")
    (tmp_path / "scenes").mkdir()
    path = tmp_path / "scenes" / "inc.sdf"
    text = scene.read_text()
    own = "material ball { color (0.9, 0.6, 0.1)  shininess 30 }"
    assert own in text
    path.write_text('include "../lib/ball.sdf"\n' + text.replace(own, ""))
    r = sdfc("render", path, "-o", tmp_path / "i.exr", "--frame", 7, "--threads", 1, cwd=tmp_path)
    assert r.returncode == 1 and "outside the script's folder" in r.stderr
    r = sdfc("render", path, "-o", tmp_path / "i.exr", "--frame", 7, "--threads", 1, "--include-path",
             tmp_path / "lib", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    want = Sequence(path, include_path=[tmp_path / "lib"]).render_frame(7, threads=1).rgb
    assert np.array_equal(image_io.read_image(str(tmp_path / "i.exr"), float_pixels=True), want)


def test_frame_path():
    assert frame_path("out/frame_####.png", 7) == "out/frame_0007.png"
    assert frame_path("a#b_##.exr", 123) == "a#b_123.exr"
    assert frame_path("still.png", 3) == "still.png"


def test_plan_and_ir_show_what_varies(tmp_path, scene):
    r = sdfc("plan", scene, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "animation" in r.stdout and "3 of 9 with varying geometry" in r.stdout
    assert "parameter slots" in r.stdout
    r = sdfc("ir", scene, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "; per-frame parameter block:" in r.stdout and "%\"param0." in r.stdout


def test_compile_ahead_of_time_takes_the_first_frame_as_a_still(tmp_path, scene):
    r = sdfc("compile", scene, "-o", tmp_path / "anim.o", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "compiling its frame 0 as a still image" in r.stderr
    assert (tmp_path / "anim.o").stat().st_size > 0
