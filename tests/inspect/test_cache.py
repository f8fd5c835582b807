"""The kernel cache: a second compile of a scene is a load; damaged entries are rebuilt,
never loaded; concurrent writers leave one whole entry; --no-cache touches nothing."""
from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest

from sdfc.compiler import pipeline, cache, jit
from sdfc.language import load


def compile_once(scene_file, **kw):
    scene = load(scene_file)
    return pipeline.compile_scene(scene, pipeline.plan_for(scene, target="avx2"), **kw)


def entries(cache_dir):
    return sorted((cache_dir / "kernels").glob(f"*{cache.SUFFIX}"))


def test_second_render_hits_the_cache(sdfc, scene_file, tmp_path, cache_dir, runtime):
    runs = []
    for i in range(2):
        out = tmp_path / f"r{i}.ppm"
        r = sdfc("render", scene_file, "-o", out, "--width", 48, "--height", 36, "--timings", cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        runs.append((r.stdout, out.read_bytes()))
    (first, img0), (second, img1) = runs
    assert "miss" in first and "IR build" in first and "codegen" in first
    assert "hit" in second and "IR build" not in second and "codegen" not in second
    assert img0 == img1
    assert len(entries(cache_dir)) == 1


@pytest.mark.parametrize("first, then", [
    (["--spp", "4"], ["--spp", "16"]),
    (["--set", "background=(0.1, 0.2, 0.3)"], ["--set", "background=(0.5, 0.5, 0.5)"]),
    (["--set", "reflection_depth=1"], ["--set", "reflection_depth=3"]),
    (["--width", "40", "--height", "30"], ["--width", "24", "--height", "18"]),
    (["--set", "t_start=0.001"], ["--set", "t_start=0.01"]),
])
def test_frame_inputs_never_recompile(sdfc, scene_file, tmp_path, cache_dir, first, then):
    """Samples, background, reflection depth, image size, t_start: no kernel reads them
    (compiler/codegen.KernelInputs), so a render that changes only them is a cache hit."""
    outs = []
    for i, opts in enumerate((first, then)):
        out = tmp_path / f"f{i}.ppm"
        r = sdfc("render", scene_file, "-o", out, "--width", 32, "--height", 24, *opts, "--timings", cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        outs.append(r.stdout)
    assert "miss" in outs[0] and "IR build" in outs[0]
    assert "hit" in outs[1] and "IR build" not in outs[1], outs[1]
    assert len(entries(cache_dir)) == 1


def test_a_kernel_input_does_recompile(sdfc, scene_file, tmp_path, cache_dir):
    for i, eps in enumerate(("1e-4", "2e-4")):
        r = sdfc("render", scene_file, "-o", tmp_path / f"k{i}.ppm", "--width", 16, "--height", 12,
                 "--set", f"hit_epsilon={eps}", "--timings", cwd=tmp_path)
        assert r.returncode == 0 and "miss" in r.stdout, r.stdout + r.stderr
    assert len(entries(cache_dir)) == 2


def test_hit_skips_every_llvm_stage(scene_file, cache_dir):
    cold = compile_once(scene_file)
    warm = compile_once(scene_file)
    assert not cold.cache_hit and warm.cache_hit
    assert "ir" in cold.timings and "ir" not in warm.timings and "load" in warm.timings
    assert warm.raw_ir == "" and cold.raw_ir
    assert all(warm.address(s) for s in ("sdfc_march", "sdfc_shadow", "sdfc_normal"))


@pytest.mark.parametrize("damage", ["truncate", "flip", "header", "empty", "junk"])
def test_damaged_entry_is_rebuilt_not_loaded(scene_file, cache_dir, damage):
    compile_once(scene_file)
    (path,) = entries(cache_dir)
    good = path.read_bytes()
    bad = {
        "truncate": good[: len(good) // 2],
        "flip": good[:-100] + bytes([good[-100] ^ 0x40]) + good[-99:],
        "header": b"SDFCOBJ0" + good[8:],
        "empty": b"",
        "junk": b"\x7fELF" + bytes(200),
    }[damage]
    path.write_bytes(bad)
    again = compile_once(scene_file)
    assert not again.cache_hit
    assert path.read_bytes() != bad and cache.decode(path.read_bytes()) is not None
    assert compile_once(scene_file).cache_hit


def test_decode_rejects_every_truncation():
    data = cache.encode({"scene": "x"}, bytes(range(256)) * 8)
    assert cache.decode(data) is not None
    for n in list(range(0, 80)) + list(range(80, len(data), 97)):
        assert cache.decode(data[:n]) is None, n
    assert cache.decode(data + b"\0") is None


def test_key_follows_what_the_code_depends_on(scene_file):
    from sdfc.compiler.codegen import kernel_inputs

    scene = load(scene_file)
    plan = pipeline.resolve_plan(pipeline.plan_for(scene, target="avx2"), runnable=False)

    def key(sc=scene, pl=plan, target="avx2"):
        return cache.kernel_key(kernel_inputs(sc, pl), jit.TARGETS[target])

    base = key()
    # frame inputs: no kernel reads them
    for frame_change in ({"width": 123, "height": 45}, {"samples": 4}, {"background": (0.5, 0.2, 0.1)},
                         {"reflection_depth": 1}, {"t_start": 0.01}, {"max_distance": 50.0}, {"pattern": "rotated"}):
        assert key(scene.with_settings(**frame_change)) == base, frame_change
    # where the scene was written: lines moved by an edit, another file name (watch's edits)
    text = scene_file.read_text()
    moved = scene_file.with_name("moved.sdf")
    moved.write_text("# a comment line\n\n" + text.replace("{", "{ ", 3))
    assert key(load(moved)) == base
    # kernel inputs
    assert base != key(scene.with_settings(hit_epsilon=1e-4))
    assert base != key(scene.with_settings(normal_epsilon=1e-3))
    assert base != key(pl=plan.with_(target="avx512"), target="avx512")
    assert base != key(pl=plan.with_(specialize=False))
    assert base != key(pl=plan.with_(stats=True))


def test_concurrent_compiles_leave_one_whole_entry(scene_file, cache_dir, tmp_path):
    code = textwrap.dedent(f"""
        from sdfc.compiler import pipeline
        from sdfc.language import load
        scene = load({str(scene_file)!r})
        cs = pipeline.compile_scene(scene, pipeline.plan_for(scene, target="avx2"))
        print(int(cs.cache_hit))
    """)
    procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for _ in range(3)]
    for p in procs:
        out, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    (path,) = entries(cache_dir)
    assert cache.decode(path.read_bytes()) is not None
    assert not [p for p in (cache_dir / "kernels").iterdir() if p.name.startswith(".tmp-")]


def test_no_cache_reads_and_writes_nothing(sdfc, scene_file, tmp_path, cache_dir, runtime):
    r = sdfc("render", scene_file, "-o", tmp_path / "a.ppm", "--width", 16, "--height", 12, "--no-cache",
             "--timings", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "cache" not in r.stdout.split("parse ")[0] and "IR build" in r.stdout
    assert entries(cache_dir) == []
    assert not compile_once(scene_file, use_cache=False).cache_hit
    assert entries(cache_dir) == []


def test_cache_info_and_clear(sdfc, scene_file, tmp_path, cache_dir):
    compile_once(scene_file)
    info = sdfc("cache", "info", "-v", cwd=tmp_path)
    assert info.returncode == 0, info.stderr
    assert str(cache_dir / "kernels") in info.stdout and "entries       1" in info.stdout
    assert "scene.sdf" in info.stdout
    stray = cache_dir / "kernels" / "notes.txt"
    stray.write_text("not ours")
    cleared = sdfc("cache", "clear", cwd=tmp_path)
    assert cleared.returncode == 0 and "removed 1 cached kernel entry" in cleared.stdout
    assert entries(cache_dir) == [] and stray.exists()


def test_unwritable_cache_only_costs_a_compile(scene_file, tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("SDFC_CACHE_DIR", str(blocker))  # kernels/ cannot be made under a file
    cs = compile_once(scene_file)
    assert not cs.cache_hit and cs.address("sdfc_march")


def test_results_do_not_depend_on_the_cache(scene_file, cache_dir, runtime):
    from sdfc.compiler.frame import frame_spec

    scene = load(scene_file).with_settings(width=32, height=24)
    images = []
    for use in (False, True, True):
        cs = pipeline.compile_scene(scene, pipeline.plan_for(scene, target="avx2"), use_cache=use)
        images.append(runtime.render(frame_spec(cs, 32, 24), threads=1).rgb)
    assert np.array_equal(images[0], images[1]) and np.array_equal(images[1], images[2])


def test_moved_lines_make_the_very_same_machine_code(scene_file):
    """The key leaves out labels, spans and the module name: they must not reach the bytes."""
    moved = scene_file.with_name("other.sdf")
    moved.write_text("# moved down\n\n\n" + scene_file.read_text())
    objects = []
    for path in (scene_file, moved):
        scene = load(path)
        plan = pipeline.resolve_plan(pipeline.plan_for(scene, target="avx2"), runnable=False)
        tm = jit.target_machine("avx2")
        irb = pipeline.build_ir(scene, plan, tm=tm)
        assert "other.sdf" in irb.text or path == scene_file
        objects.append(jit.compile_object(irb.text, tm, keep_ir=False).object_code)
    assert objects[0] == objects[1]


def test_the_compiler_fingerprint_is_kept_and_is_the_hash_of_the_sources(cache_dir, monkeypatch, tmp_path):
    """The hash of the compiler's sources in every key is read back from the cache folder
    on later starts, under a name made from the sources' names, sizes and times; a kept
    file that is not a hash is ignored, and one that no longer matches the sources is
    never found (another name)."""
    import hashlib
    import os

    here = os.path.dirname(os.path.realpath(cache.__file__))
    want = hashlib.sha256()
    for name in sorted(n for n in os.listdir(here) if n.endswith(".py")):
        want.update(name.encode())
        want.update(open(os.path.join(here, name), "rb").read())
    monkeypatch.setattr(cache, "_fingerprint", None)
    assert cache._compiler_fingerprint() == want.hexdigest()
    kept = list((cache_dir / "fingerprints").iterdir())
    assert len(kept) == 1 and kept[0].read_text() == want.hexdigest()
    monkeypatch.setattr(cache, "_fingerprint", None)
    kept[0].write_text("not a hash")
    assert cache._compiler_fingerprint() == want.hexdigest()
    # An edited source (here: the same files seen at another time) is hashed under a new name.
    real_stat = os.stat
    monkeypatch.setattr(cache.os, "stat", lambda p, *a, **k: os.stat_result(
        tuple(real_stat(p, *a, **k))[:8] + (1, 1)) if str(p).startswith(here) else real_stat(p, *a, **k))
    monkeypatch.setattr(cache, "_fingerprint", None)
    assert cache._compiler_fingerprint() == want.hexdigest()
    assert len(list((cache_dir / "fingerprints").iterdir())) == 2
    cache.clear_fingerprints()
    assert list((cache_dir / "fingerprints").iterdir()) == []


def test_the_key_reads_every_field_of_a_node_but_its_span():
    """geometry_key (the objects' part of the key) names each field it reads; a field
    added to a model class must be added there too, or two different shapes could share
    machine code."""
    import dataclasses

    from sdfc.compiler.kernel_objects import KernelObject
    from sdfc.language.compare import GEOMETRY_FIELDS
    from sdfc.language.model import Csg, Primitive, Transform

    for cls in (Primitive, Transform, Csg):
        names = {f.name for f in dataclasses.fields(cls)} - {"span"}
        assert names == set(GEOMETRY_FIELDS[cls.__name__]), cls
    # the key takes an object's index, kind and node; its label only names IR values
    assert {f.name for f in dataclasses.fields(KernelObject)} == {"index", "kind", "node", "label"}


def test_geometry_keys_are_equal_exactly_when_the_nodes_are_without_spans():
    from sdfc.language import parse_string
    from sdfc.language.compare import geometry_key, strip_spans

    head = "material m { color (1, 1, 1) }\n"
    bodies = ["sphere { radius 1 material m }", "sphere { radius 1.5 material m }",
              "sphere { radius 1 position (0, 1e-9, 0) material m }",
              "box { extents (1, 2, 3) rotation (0, 30, 0) material m }",
              "box { extents (1, 2, 3) rotation (0, 31, 0) material m }",
              "union { material m  sphere { radius 1 }  box { extents (1, 1, 1) } }",
              "smooth_union { radius 0.2 material m  sphere { radius 1 }  box { extents (1, 1, 1) } }",
              "smooth_union { radius 0.3 material m  sphere { radius 1 }  box { extents (1, 1, 1) } }",
              "group { scale 2 material m  torus { major 1 minor 0.2 } }"]
    nodes = [parse_string(head + b).objects[0].node for b in bodies]
    moved = [parse_string("\n\n" + head + "  " + b, "other.sdf").objects[0].node for b in bodies]
    for a, a_moved in zip(nodes, moved):
        assert geometry_key(a) == geometry_key(a_moved)
        for b in nodes:
            assert (geometry_key(a) == geometry_key(b)) == (strip_spans(a) == strip_spans(b))
