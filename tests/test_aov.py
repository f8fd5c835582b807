"""AOVs (`sdfc render --aov`, sdfc_render_aov): channel names, and values checked against
geometry: depth is the t of the primary hit, normals are unit length and those of the
shape, the object id is the index of the object hit; asking for them changes no pixel."""
from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from sdfc import api, image_io
from sdfc.language import parse_string

# Camera at the origin looking down -z; sphere 0 of radius 1 at (0, 0, -5), a floor below.
SCENE = """camera { fov 40 }
render { width 48  height 36  samples 1 }
light { position (3, 4, 2) emission (2000, 2000, 2000) }
sphere { radius 1 position (0, 0, -5) material { color (1, 0.3, 0.2) } }
plane { normal (0, 1, 0) position (0, -1.5, 0) material { color (0.7, 0.7, 0.7) } }
"""
CENTRE, RADIUS = np.array([0.0, 0.0, -5.0]), 1.0


def ray_directions(w, h, fov):
    """The paper's camera model (runtime/sdfc_abi.h) for one sample per pixel, in f64."""
    angle = math.tan(math.radians(fov) / 2)
    ratio = w / h
    i, j = np.meshgrid(np.arange(w), np.arange(h))
    x = i * (2 * ratio * angle / w) - ratio * angle
    y = angle - j * (2 * angle / h)
    d = np.stack([x, y, -np.ones_like(x)], axis=2)
    return d / np.linalg.norm(d, axis=2, keepdims=True)


def test_depth_normal_and_object_of_the_primary_hits():
    scene = parse_string(SCENE)
    res = api.render_scene(scene, threads=1, aov=("depth", "normal", "object"))
    z, n, obj = res.aov["depth"], res.aov["normal"], res.aov["object"]
    assert z.shape == (36, 48) and n.shape == (36, 48, 3) and obj.dtype == np.int32
    d = ray_directions(48, 36, 40.0)
    # analytic sphere hit: |t d - c| = r
    b = d @ CENTRE
    disc = b * b - (CENTRE @ CENTRE - RADIUS ** 2)
    t_sphere = np.where(disc > 0, b - np.sqrt(np.maximum(disc, 0)), np.inf)
    on_sphere = obj == 0
    assert on_sphere.sum() > 50
    assert np.array_equal(on_sphere, np.isfinite(t_sphere) & on_sphere)  # every sphere pixel hits it
    assert np.abs(z[on_sphere] - t_sphere[on_sphere]).max() < 1e-3
    p = d[on_sphere] * z[on_sphere][:, None]
    assert np.abs(n[on_sphere] - (p - CENTRE) / RADIUS).max() < 2e-3
    # the floor: t = -1.5 / d.y, normal +y
    floor = obj == 1
    assert floor.sum() > 50
    t_floor = -1.5 / d[..., 1][floor]
    # a march stops within hit_epsilon * t of the surface (in distance), so short of it by
    # up to that over the cosine of incidence: at grazing angles on the far floor, more
    slack = 1e-5 * t_floor / np.abs(d[..., 1][floor])
    assert np.all(z[floor] <= t_floor * (1 + 1e-6)) and np.all(t_floor - z[floor] <= 1.5 * slack + 1e-5)
    assert np.allclose(n[floor], [0.0, 1.0, 0.0], atol=1e-4)
    hit = obj >= 0
    assert np.abs(np.linalg.norm(n[hit], axis=1) - 1.0).max() < 1e-4
    miss = ~hit
    assert miss.any() and np.all(np.isinf(z[miss])) and np.all(n[miss] == 0)
    # AOVs change nothing else
    plain = api.render_scene(scene, threads=1)
    assert np.array_equal(plain.rgb, res.rgb)


def test_nearest_sample_wins_with_supersampling():
    scene = parse_string(SCENE).with_settings(samples=3)
    res = api.render_scene(scene, threads=2, aov=("depth", "object"))
    z, obj = res.aov["depth"], res.aov["object"]
    hit = obj >= 0
    assert np.all(np.isfinite(z[hit])) and np.all(np.isinf(z[~hit]))
    # the sphere is nearer than the floor behind it: no sphere pixel reports a floor depth
    assert z[obj == 0].max() < 5.0 and z[obj == 1].min() > 3.0


def sdfc(*args, cwd):
    return subprocess.run([sys.executable, "-m", "sdfc", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=120)


def test_exr_channels_are_named_for_compositing(tmp_path):
    (tmp_path / "s.sdf").write_text(SCENE)
    out = tmp_path / "a.exr"
    r = sdfc("render", tmp_path / "s.sdf", "-o", out, "--aov", "depth,normal,object,steps", "--quiet",
             cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    channels, attrs = image_io.read_channels(str(out))
    assert set(channels) == {"R", "G", "B", "Z", "N.X", "N.Y", "N.Z", "id", "steps"}
    res = api.render_scene(parse_string(SCENE), threads=1, stats=True, aov=("depth", "normal", "object"))
    assert np.array_equal(channels["Z"], res.aov["depth"])
    assert np.array_equal(np.stack([channels[c] for c in ("N.X", "N.Y", "N.Z")], axis=2), res.aov["normal"])
    assert np.array_equal(channels["id"], res.aov["object"].astype(np.float32))
    assert np.array_equal(channels["steps"], res.steps.astype(np.float32)) and channels["steps"].max() > 1
    assert np.array_equal(np.stack([channels[c] for c in "RGB"], axis=2), res.rgb)


def test_8bit_outputs_get_one_picture_per_aov(tmp_path):
    (tmp_path / "s.sdf").write_text(SCENE)
    r = sdfc("render", tmp_path / "s.sdf", "-o", tmp_path / "a.png", "--aov", "normal, depth,object", "--quiet",
             cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    for name in ("normal", "depth", "object"):
        img = image_io.read_image(str(tmp_path / f"a.{name}.png"))
        assert img.shape == (36, 48, 3) and img.max() > 100, name
    assert not (tmp_path / "a.steps.png").exists()


@pytest.mark.parametrize("aov,needle", [("dpeth", "did you mean 'depth'"), (",", "at least one"),
                                        ("colour", "choose from depth, normal, object, steps")])
def test_bad_aov_names_are_one_line_errors(tmp_path, aov, needle):
    (tmp_path / "s.sdf").write_text(SCENE)
    r = sdfc("render", tmp_path / "s.sdf", "-o", tmp_path / "a.exr", "--aov", aov, cwd=tmp_path)
    assert r.returncode == 1 and needle in r.stderr and len(r.stderr.splitlines()) == 1, r.stderr
    assert not (tmp_path / "a.exr").exists()
