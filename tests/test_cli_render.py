"""`sdfc render` end to end in a subprocess: formats, atomic output, and the error cases."""
import os
import subprocess
import sys

import numpy as np
import pytest

from paths import ROOT, seed_scene
from sdfc import image_io

SCENE = """material white { color (1, 1, 1) }
camera { position (0, 1, 6) fov 50 }
light { position (4, 6, 5) emission (3000, 3000, 3000) }
plane { normal (0, 1, 0) material white }
sphere { radius 1 position (0, 1, 0) material { color (1, 0.2, 0.2) reflection 0.3 shininess 20 } }
"""


def sdfc(*args, cwd):
    env = dict(os.environ)
    env.pop("SDFC_DEBUG", None)
    return subprocess.run([sys.executable, "-m", "sdfc", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, env=env, timeout=120)


@pytest.fixture
def scene(tmp_path):
    path = tmp_path / "scene.sdf"
    path.write_text(SCENE)
    return path


@pytest.mark.parametrize("ext", [".png", ".exr", ".tif", ".jpg", ".ppm"])
def test_formats(tmp_path, scene, ext):
    out = tmp_path / f"img{ext}"
    r = sdfc("render", scene, "-o", out, "--width", 40, "--height", 30, "--threads", 1, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "Mpix/s" in r.stdout and "compile" in r.stdout
    img = image_io.read_image(str(out), float_pixels=True)
    assert img.shape == (30, 40, 3)
    assert img.max() > 0.1
    assert [p.name for p in tmp_path.iterdir() if "sdfc-tmp" in p.name or p.name.startswith(".sdfc-")] == []


def test_exr_is_linear_float_and_unclamped(tmp_path, scene):
    out = tmp_path / "img.exr"
    assert sdfc("render", scene, "-o", out, "--width", 40, "--height", 30, cwd=tmp_path).returncode == 0
    png = tmp_path / "img.png"
    assert sdfc("render", scene, "-o", png, "--width", 40, "--height", 30, "--display", "linear",
                cwd=tmp_path).returncode == 0
    hdr = image_io.read_image(str(out), float_pixels=True)
    ldr = image_io.read_image(str(png))
    assert hdr.max() > 1.0
    assert np.array_equal(image_io.quantize(hdr), ldr)
    # a script's default display is filmic: the same radiance through the tone curve
    assert sdfc("render", scene, "-o", png, "--width", 40, "--height", 30, cwd=tmp_path).returncode == 0
    assert np.array_equal(image_io.to_8bit(hdr, "filmic"), image_io.read_image(str(png)))


def test_threads_do_not_change_the_image(tmp_path, scene):
    outs = []
    for t in (1, 2):
        out = tmp_path / f"t{t}.exr"
        assert sdfc("render", scene, "-o", out, "--width", 37, "--height", 23, "--threads", t, cwd=tmp_path).returncode == 0
        outs.append(image_io.read_image(str(out), float_pixels=True))
    assert np.array_equal(outs[0], outs[1])


def test_paper_json_renders(tmp_path):
    out = tmp_path / "s.png"
    r = sdfc("render", seed_scene("sphere_scene"), "-o", out, "--width", 64, "--height", 48, "--quiet", cwd=tmp_path)
    assert r.returncode == 0 and r.stdout == "", (r.stdout, r.stderr)
    assert out.exists()


@pytest.mark.parametrize("args,needle", [
    (["missing.sdf", "-o", "x.png"], "cannot read 'missing.sdf'"),
    (["{scene}", "-o", "x.bogus"], "no image format for extension '.bogus'"),
    (["{scene}", "-o", "x"], "has no extension"),
    (["{scene}", "-o", "nodir/x.png"], "does not exist"),
    (["{scene}", "-o", "x.png", "--width", "0"], "width"),
    (["{scene}", "-o", "x.png", "--width", "100000", "--height", "100000"], "width"),
    (["{scene}", "-o", "x.png", "--spp", "3"], "square number"),
    (["{scene}", "-o", "x.png", "--set", "hit_epsilon=-1"], "hit_epsilon"),
    (["{scene}", "-o", "x.png", "--set", "bogus=1"], "unknown setting 'bogus'"),
    (["{scene}", "-o", "x.png", "--threads", "-3"], "--threads"),
])
def test_errors_are_one_line_and_leave_no_file(tmp_path, scene, args, needle):
    args = [a.replace("{scene}", str(scene)) for a in args]
    r = sdfc("render", *args, cwd=tmp_path)
    assert r.returncode == 1, (r.returncode, r.stderr)
    assert needle in r.stderr, r.stderr
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "x.png").exists()
    assert [p.name for p in tmp_path.iterdir() if "sdfc-tmp" in p.name or p.name.startswith(".sdfc-")] == []


def test_syntax_error_is_positioned(tmp_path):
    bad = tmp_path / "bad.sdf"
    bad.write_text("camera { fov 60 }\nsphere { radius }\n")
    r = sdfc("render", bad, "-o", tmp_path / "x.png", cwd=tmp_path)
    assert r.returncode == 1
    first = r.stderr.splitlines()[0]
    assert first.startswith(f"{bad}:2:"), r.stderr
    assert "^" in r.stderr and "Traceback" not in r.stderr


def test_module_entry_point_help():
    r = subprocess.run([sys.executable, "-m", "sdfc", "--help"], capture_output=True, text=True, cwd=ROOT.parent)
    assert r.returncode == 0 and "render" in r.stdout


def test_progress_reports_every_tile(tmp_path, scene):
    """The runtime's progress counter reaches its tile count, and the bar draws it."""
    import io

    from sdfc.api import render_scene
    from sdfc.cli.cmd_render import ProgressBar
    from sdfc.language import load

    seen = []
    s = load(str(scene), width=64, height=48)
    render_scene(s, threads=1, progress=lambda done, total: seen.append((done, total)))
    assert seen and seen[-1][0] == seen[-1][1] == 48  # 64x48 in the plan's 8-pixel tiles
    out = io.StringIO()
    bar = ProgressBar(out, delay=0.0)
    bar(8, 16)
    bar.close()
    assert " 50%" in out.getvalue()
