"""--tables end to end: the plan says so, the IR shows the table walk and names every
row's object, and both builds render the same image."""
from __future__ import annotations

import re

import numpy as np
import pytest

N = 60  # spheres: past plan.TABLES_MIN_OBJECTS, so the decider tables them


@pytest.fixture
def big_scene(tmp_path):
    rng = np.random.default_rng(1)
    lines = ["render { width 320 height 240 }",  # a preview frame: the decider tables it
             "material m { color (0.9, 0.8, 0.7) reflection 0.2 }", "camera { position (0, 2, 20) fov 50 }",
             "light { position (0, 10, 10) emission (3000, 3000, 3000) }", "plane { normal (0, 1, 0) material m }"]
    for _ in range(N):
        x, y, z = rng.uniform(-6, 6), rng.uniform(0.2, 4), rng.uniform(-6, 4)
        lines.append(f"sphere {{ radius {rng.uniform(0.2, 0.6):.3f} position ({x:.3f}, {y:.3f}, {z:.3f}) material m }}")
    path = tmp_path / "big.sdf"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_plan_reports_tables(sdfc, big_scene, tmp_path, cache_dir):
    out = sdfc("plan", big_scene, cwd=tmp_path).stdout
    assert f"tables      sphere {N}; 1 as code" in out
    assert f"tables: {N} of {N + 1} objects" in out
    off = sdfc("plan", big_scene, "--tables", "off", cwd=tmp_path).stdout
    assert "tables " not in off and "/t1" not in off


@pytest.mark.parametrize("stage", ["raw", "opt"])
def test_ir_shows_the_walk_and_names_rows(sdfc, big_scene, tmp_path, cache_dir, stage):
    r = sdfc("ir", big_scene, "--stage", stage, "--kernel", "march", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert re.search(r'define void @"?sdfc_march"?\(', r.stdout)
    # 8 rays per ymm, or 16 per zmm on an AVX-512 host (the decider's choice for tables)
    assert re.search(r'define internal fastcc <(8|16) x float> @"?sdfc.tables.ray(8|16).f32(.origin)?.seg"?\(',
                     r.stdout)
    assert re.search(r'define internal fastcc i32 @"?sdfc.tables.seg0.(8|16).f32"?\(', r.stdout)  # rows culled per segment
    assert not re.search(r'define void @"?sdfc_shadow', r.stdout)  # --kernel: the march and what it calls
    for row in (0, N - 1):
        assert f"; @sdfc.table.sphere row {row}: sphere" in r.stdout
    off = sdfc("ir", big_scene, "--stage", stage, "--tables", "off", "--kernel", "march", cwd=tmp_path).stdout
    assert "sdfc.tables" not in off and "row 0:" not in off


def test_render_same_image_either_way(sdfc, big_scene, tmp_path, cache_dir):
    from sdfc.image_io import read_image

    imgs = {}
    for mode in ("on", "off"):
        out = tmp_path / f"{mode}.exr"
        # segment culling tests balls for code, leaf boxes for rows: off, so that both builds march the same
        r = sdfc("render", big_scene, "--width", 64, "--height", 48, "--tables", mode, "--segments", "off",
                 "-o", out, cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        imgs[mode] = read_image(str(out), float_pixels=True)
    assert imgs["on"].std() > 0.01  # something was rendered
    assert np.array_equal(imgs["on"], imgs["off"])


def test_asm_kernel_brings_its_table_functions(sdfc, big_scene, tmp_path, cache_dir):
    r = sdfc("asm", big_scene, "--kernel", "march", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    labels = [line[:-1] for line in r.stdout.splitlines() if line.startswith("sdfc") and line.endswith(":")]
    assert labels[0] == "sdfc_march" and "sdfc_shadow" not in labels
    assert any(label.startswith(("sdfc.tables.ray8.f32", "sdfc.tables.ray16.f32")) for label in labels)
    assert "# @sdfc.table.sphere row 0: sphere" in r.stdout


def test_executable_from_tables_renders_what_render_renders(sdfc, big_scene, tmp_path, cc, cache_dir):
    import subprocess

    exe = tmp_path / "big"
    r = sdfc("compile", big_scene, "-o", exe, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "ray" in r.stdout
    out, ref = tmp_path / "aot.ppm", tmp_path / "jit.ppm"
    subprocess.run([str(exe), "-o", str(out)], check=True, capture_output=True)
    assert sdfc("render", big_scene, "-o", ref, "--quiet", "--display", "linear", cwd=tmp_path).returncode == 0
    assert out.read_bytes() == ref.read_bytes()
