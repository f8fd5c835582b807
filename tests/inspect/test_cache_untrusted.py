"""Issue 14: every cache read validates and falls back to rebuilding: a foreign kernel
entry under this scene's name, a FIFO or a link to /dev/zero in place of an entry, a
damaged --decide measure file, a damaged cached runtime object."""
from __future__ import annotations

import json
import os
import shutil
import time

import numpy as np
import pytest

from sdfc import api
from sdfc.compiler import aot, autotune, cache, decider, pipeline
from sdfc.language import load, parse_string

OTHER = """camera { position (0, 1, 6) fov 50 }
light { position (4, 6, 5) emission (3000, 3000, 3000) }
box { extents (2, 0.3, 0.3) material { color (0.1, 1, 0.1) } }
"""


def entries(cache_dir):
    return sorted((cache_dir / "kernels").glob(f"*{cache.SUFFIX}"))


def render(scene):
    return api.render_scene(scene.with_settings(width=24, height=18, samples=1), threads=1)


def test_a_foreign_entry_under_this_name_is_rebuilt_with_the_right_image(scene_file, tmp_path, cache_dir, runtime):
    mine = load(scene_file)
    other = parse_string(OTHER, str(tmp_path / "other.sdf"))
    right = render(mine).rgb
    (mine_entry,) = entries(cache_dir)
    mine_entry.unlink()
    wrong = render(other).rgb
    assert not np.array_equal(wrong, right)
    (other_entry,) = entries(cache_dir)
    shutil.copyfile(other_entry, mine_entry)  # a valid entry, of another scene, under my name
    res = render(mine)
    assert not res.timings.get("load") or "ir" in res.timings  # compiled afresh, not loaded
    assert np.array_equal(res.rgb, right)
    meta = cache.decode(mine_entry.read_bytes())[0]
    assert meta["key"][:40] == mine_entry.stem and len(meta["key"]) == 64  # the full key, stored


@pytest.mark.parametrize("kind", ["fifo", "dev_zero", "directory"])
def test_a_non_regular_entry_is_replaced_without_blocking(scene_file, cache_dir, runtime, kind):
    scene = load(scene_file)
    right = render(scene).rgb
    (entry,) = entries(cache_dir)
    entry.unlink()
    if kind == "fifo":
        os.mkfifo(entry)
    elif kind == "dev_zero":
        entry.symlink_to("/dev/zero")
    else:
        entry.mkdir()
    t = time.perf_counter()
    again = render(scene)
    assert time.perf_counter() - t < 60
    assert np.array_equal(again.rgb, right)
    if kind != "directory":  # a directory cannot be unlinked; it is skipped every time
        assert entry.is_file() and not entry.is_symlink()
        assert render(scene).rgb.tobytes() == right.tobytes()


@pytest.mark.parametrize("damage", [
    '{"layout": "ray"}',
    '{"layout": "ray", "times": {"ray": "fast"}, "micro": [8, 6]}',
    '{"layout": "ray", "times": {"ray": 0.1}, "micro": [8]}',
    '{"layout": "ray", "times": {"ray": 0.1}, "micro": "8x6"}',
    '{"layout": "ray", "times": [], "micro": [8, 6]}',
    '[1, 2, 3]',
    "[" * 100000,
])
def test_a_damaged_measure_file_is_measured_again(damage):
    scene = parse_string("material m { color (1, 1, 1) }\ncamera { position (0, 0, 5) }\n"
                         "render { width 24 height 16 samples 1 }\nsphere { radius 1 material m }\n", "d.sdf")
    base = decider.plan_layout(scene, 24, 16)
    path = autotune.decide_dir() / f"{autotune.decide_key(scene, 24, 16, base)}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(damage)
    plan = pipeline.plan_for(scene, decide="measure")
    assert "measured now" in plan.reasons[0]
    assert json.loads(path.read_text())["layout"] == plan.layout
    assert "cached in" in pipeline.plan_for(scene, decide="measure").reasons[0]


def test_a_measure_fifo_does_not_block():
    scene = parse_string("material m { color (1, 1, 1) }\ncamera { position (0, 0, 5) }\n"
                         "render { width 24 height 16 samples 1 }\nbox { extents (1, 2, 1) material m }\n", "f.sdf")
    base = decider.plan_layout(scene, 24, 16)
    path = autotune.decide_dir() / f"{autotune.decide_key(scene, 24, 16, base)}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.exists():
        path.unlink()
    os.mkfifo(path)
    try:
        assert autotune._read_cached(path) is None  # at once, not blocked waiting for a writer
    finally:
        path.unlink()


def test_a_damaged_runtime_object_is_rebuilt(sdfc, scene_file, tmp_path, cache_dir, runtime, cc):
    exe = tmp_path / "scene"
    r = sdfc("compile", scene_file, "-o", exe, "--width", 16, "--height", 12, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    objects = sorted(cache.runtime_dir().glob("*/*.o"))
    assert objects
    objects[0].write_bytes(b"\x7fELF garbage")
    exe.unlink()
    r = sdfc("compile", scene_file, "-o", exe, "--width", 16, "--height", 12, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert exe.exists() and objects[0].read_bytes() != b"\x7fELF garbage"
    assert aot._kept_objects_ok(objects[0].parent, [p.name for p in sorted(objects[0].parent.glob("*.o"))])
