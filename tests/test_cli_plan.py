"""`sdfc plan`, `sdfc render --stats` and `--heatmap`, run in-process through the CLI's main."""
import numpy as np
import pytest

from paths import seed_scene
from sdfc import image_io
from sdfc.cli.main import main

SCENE = """material white { color (1, 1, 1) }
camera { position (0, 1, 6) fov 50 }
light { position (4, 6, 5) emission (3000, 3000, 3000) }
plane { normal (0, 1, 0) material white }
sphere { radius 1 position (0, 1, 0) material { color (1, 0.2, 0.2) reflection 0.3 shininess 20 } }
"""


@pytest.fixture
def scene(tmp_path):
    path = tmp_path / "scene.sdf"
    path.write_text(SCENE)
    return path


def test_plan_prints_layout_reasons_and_every_effect(scene, capsys):
    from sdfc.compiler import effects
    from sdfc.language import load

    assert main(["plan", str(scene)]) == 0
    out = capsys.readouterr().out
    assert "layout      ray" in out
    assert "\nwhy\n  - layout ray:" in out
    for e in effects.analyze(load(str(scene))).report:
        assert any(line.split()[:2] == [("on" if e.on else "off"), e.name.split()[0]] for line in out.splitlines()), e


def test_plan_shows_packs_for_object_and_mixed(capsys):
    assert main(["plan", str(seed_scene("vec_spheres_scene")), "--mode", "mixed"]) == 0
    out = capsys.readouterr().out
    assert "sphere 18 in 3 pack(s) of 8" in out and "hand-over   at <= 1 of 8" in out
    assert "--mode mixed" in out


def test_render_stats_prints_the_lane_histogram(scene, tmp_path, capsys):
    out_png = tmp_path / "o.png"
    assert main([str(a) for a in ["render", scene, "-o", out_png, "--width", 32, "--height", 24,
                                  "--mode", "ray", "--stats", "--threads", 1]]) == 0
    out = capsys.readouterr().out
    assert "lane utilization over" in out and " 8 live" in out and "rays " in out
    assert main([str(a) for a in ["render", scene, "-o", out_png, "--width", 32, "--height", 24,
                                  "--mode", "object", "--stats"]]) == 0
    assert "keeps no lane histogram" in capsys.readouterr().out


def test_heatmap_paints_low_lane_pixels_red(scene, tmp_path, capsys):
    out_png, heat = tmp_path / "o.png", tmp_path / "heat.png"
    assert main([str(a) for a in ["render", scene, "-o", out_png, "--width", 48, "--height", 36,
                                  "--mode", "ray", "--heatmap", heat, "--threads", 1]]) == 0
    assert "heatmap" in capsys.readouterr().out
    img = image_io.read_image(str(out_png))
    hm = image_io.read_image(str(heat))
    assert img.shape == hm.shape
    red = np.all(hm[..., :3] == (255, 0, 0), axis=2)
    assert 0 < red.mean() < 0.5  # silhouettes and the sky's edge lose lanes, the floor does not
    same = ~red
    assert np.array_equal(hm[same][:, :3], img[same][:, :3])


def test_plan_shows_the_target_chosen_and_why(capsys, monkeypatch):
    from sdfc.compiler import jit

    room = str(seed_scene("room_scene"))
    monkeypatch.setattr(jit, "host_features", lambda: frozenset({"avx2", "fma", "avx512f", "avx512vl",
                                                                 "avx512bw", "avx512dq"}))
    assert main(["plan", room]) == 0
    out = capsys.readouterr().out
    assert "16 lanes, f32, target avx512" in out and "\n  - target avx512: this host has AVX-512" in out
    assert main(["plan", room, "--target", "avx2"]) == 0
    out = capsys.readouterr().out
    assert "16 lanes, f32, target avx2" in out and "\n  - target avx2: chosen on the command line" in out
    monkeypatch.setattr(jit, "host_features", lambda: frozenset({"avx2", "fma"}))
    assert main(["plan", room]) == 0
    assert "\n  - target avx2: this host has no AVX-512" in capsys.readouterr().out
