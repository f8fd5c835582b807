"""runtime/host.c: the kernel object loader, CPU features and 8-bit encoding that let a
kernel-cache hit run without LLVM or numpy (issue 17, start-up).

- Objects loaded by the C loader run exactly as MCJIT's (same images, bit for bit),
  and every compile goes through it (``Jitted.loader``).
- What the loader cannot take (garbage, truncation, an undefined symbol) is a clean
  ``ObjectLoadError``, and ``jit.load_object`` then falls back to MCJIT; thousands of
  corrupted objects never crash it (in a child process, so a crash fails the test).
- A cache-hit ``sdfc render`` to PNG imports neither numpy nor llvmlite's binding.
- ``sdfc_encode_linear8`` is ``image_io.quantize`` bit for bit, with its counts.
"""
from __future__ import annotations

import ctypes
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from paths import ROOT, seed_scene
from sdfc import api, image_io, load
from sdfc.compiler import codegen, jit, pipeline
from sdfc.compiler.frame import frame_spec
from sdfc.runtime import abi
from sdfc.runtime.library import ObjectLoadError, Pixels, Runtime


def _object(scene_name: str, layout: str = "ray"):
    scene = api.kernel_scene(load(str(seed_scene(scene_name)), width=96, height=72))
    plan = pipeline.resolve_plan(pipeline.plan_for(scene, mode=layout), runnable=True)
    irb = pipeline.build_ir(scene, plan, tm=jit.target_machine(plan.target))
    compiled = jit.compile_object(irb.text, jit.target_machine(plan.target), keep_ir=False)
    symbols = codegen.kernel_symbols(codegen.kernel_inputs(scene, plan))
    return scene, plan, compiled.object_code, symbols


def _render(scene, plan, jitted):
    cs = pipeline.CompiledScene(scene, plan, jitted, "", {})
    spec = frame_spec(cs, scene.settings.width, scene.settings.height)
    return Runtime.load().render(spec, threads=1, collect=True)


@pytest.mark.parametrize("scene_name, layout", [("example_scene0", "ray"), ("room_scene", "object"),
                                                ("vec_box_scene", "mixed"), ("easy_scene", "scalar")])
def test_native_loader_runs_the_object_as_mcjit_does(scene_name, layout):
    scene, plan, obj, symbols = _object(scene_name, layout)
    native = jit.load_object(obj, plan.target, symbols)
    mcjit = jit.load_object_mcjit(obj, plan.target, symbols)
    assert native.loader == "native" and mcjit.loader == "mcjit"
    a, b = _render(scene, plan, native), _render(scene, plan, mcjit)
    assert np.array_equal(a.rgb, b.rgb) and np.array_equal(a.steps, b.steps)
    timing = ("trace_ns", "kind_ns")
    assert {k: v for k, v in a.stats.items() if k not in timing} == {k: v for k, v in b.stats.items() if k not in timing}


def test_every_compile_and_cache_hit_uses_the_native_loader(tmp_path, monkeypatch):
    monkeypatch.setenv("SDFC_CACHE_DIR", str(tmp_path))
    scene = load(str(seed_scene("sphere_scene")), width=64, height=48)
    first = api.render_scene(scene, threads=1)
    second = api.render_scene(scene, threads=1)
    assert not first.cache_hit and second.cache_hit
    assert np.array_equal(first.rgb, second.rgb)
    plan = pipeline.plan_for(api.kernel_scene(scene))
    cs = pipeline.compile_scene(api.kernel_scene(scene), plan)
    assert cs.cache_hit and cs.jitted.loader == "native"


def test_refused_objects_are_clean_errors():
    rt = Runtime.load()
    _, _, obj, symbols = _object("sphere_scene")
    for bad, why in ((b"", "not an ELF"), (b"\x7fELF" + bytes(60), "64-bit"), (obj[:200], "section header"),
                     (b"\x7fELF\x02\x01\x01" + bytes(9) + b"\x02\x00\x03\x00" + bytes(44), "x86-64")):
        with pytest.raises(ObjectLoadError, match=why):
            rt.load_object(bad, symbols)
    loaded = rt.load_object(obj, [*symbols, "no_such_kernel"])
    assert loaded.addresses["no_such_kernel"] == 0 and all(loaded.addresses[s] for s in symbols)


_PLUS_ONE = ctypes.CFUNCTYPE(ctypes.c_float, ctypes.c_float)(lambda x: x + 1.0)  # kept alive: LLVM calls it


def test_an_undefined_symbol_falls_back_to_mcjit():
    """The loader links nothing against the process: an object calling out (here a
    function LLVM is told the address of) is refused by name, and jit.load_object hands
    it to MCJIT, which resolves it."""
    import llvmlite.binding as llvm

    llvm.add_symbol("sdfc_test_plus_one", ctypes.cast(_PLUS_ONE, ctypes.c_void_p).value)
    ir_text = textwrap.dedent("""
        declare float @sdfc_test_plus_one(float)
        define float @calls_out(float %x) {
          %y = call float @sdfc_test_plus_one(float %x)
          ret float %y
        }
    """)
    tm = jit.target_machine("avx2")
    obj = jit.compile_object(ir_text, tm, keep_ir=False).object_code
    with pytest.raises(ObjectLoadError, match="sdfc_test_plus_one"):
        Runtime.load().load_object(obj, ["calls_out"])
    jitted = jit.load_object(obj, "avx2", ["calls_out"])
    assert jitted.loader == "mcjit"
    fn = ctypes.CFUNCTYPE(ctypes.c_float, ctypes.c_float)(jitted.address("calls_out"))
    assert fn(2.0) == 3.0


def test_corrupted_objects_never_crash_the_loader(tmp_path):
    """3,000 objects with random bytes overwritten (headers, section table, relocations,
    symbols): each loads or is refused; the child must exit normally."""
    _, _, obj, symbols = _object("example_scene0")
    (tmp_path / "k.o").write_bytes(obj)
    child = textwrap.dedent(f"""
        import random, sys
        from sdfc.runtime.library import ObjectLoadError, Runtime
        rt = Runtime.load()
        obj = open({str(tmp_path / 'k.o')!r}, 'rb').read()
        rng = random.Random(17)
        loaded = refused = 0
        for i in range(3000):
            b = bytearray(obj)
            for _ in range(rng.choice((1, 2, 4, 16))):
                at = rng.randrange(len(b)) if rng.random() < 0.5 else rng.randrange(min(len(b), 1024))
                b[at] = rng.randrange(256)
            if rng.random() < 0.1:
                b = b[:rng.randrange(len(b))]
            try:
                rt.load_object(bytes(b), {symbols!r})
                loaded += 1
            except ObjectLoadError:
                refused += 1
        print(loaded, refused)
    """)
    out = subprocess.run([sys.executable, "-c", child], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    loaded, refused = map(int, out.stdout.split())
    assert loaded + refused == 3000 and refused > 100


def test_cpu_features_agree_with_llvm():
    ours = jit.host_features()
    assert "avx2" in ours and "fma" in ours  # the baseline target runs on every host sdfc supports
    llvm = jit.llvm_host_features()
    assert ours == frozenset(name for name in abi.CPU_BITS if name in llvm)


def test_a_cache_hit_render_imports_neither_numpy_nor_llvm_and_a_small_miss_no_numpy(tmp_path):
    env = {**os.environ, "SDFC_CACHE_DIR": str(tmp_path / "cache")}
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    scene = str(seed_scene("sphere_scene"))
    cmd = [sys.executable, "-X", "importtime", "-m", "sdfc", "render", scene, "-o", str(tmp_path / "a.png"),
           "--width", "64", "--height", "48", "--threads", "1"]
    first = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)
    assert first.returncode == 0, first.stderr[-2000:]
    assert "llvmlite.binding" in first.stderr  # the miss compiled
    # ... without numpy: a scene without tables builds no hierarchy with it (sources.py)
    compiled = {line.split("|")[-1].strip() for line in first.stderr.splitlines() if line.startswith("import time:")}
    assert not {m for m in compiled if m.split(".")[0] == "numpy"}
    cmd[-7] = str(tmp_path / "b.png")
    second = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)
    assert second.returncode == 0, second.stderr[-2000:]
    imported = {line.split("|")[-1].strip() for line in second.stderr.splitlines() if line.startswith("import time:")}
    assert "OpenImageIO" in imported
    # not even llvmlite.ir (the cache key reads only llvmlite's version): what a layout's
    # kernels can do is said by its registry entry, so the plan and key need no emitter
    # module (compiler/layouts.py)
    assert not {m for m in imported if m.split(".")[0] == "numpy" or m.startswith(("llvmlite.ir", "llvmlite.binding"))}
    assert not {m for m in imported if m.startswith(("sdfc.compiler.emit_", "sdfc.compiler.march"))}
    # start-up imports a hit has no use for (each a few ms here; bench/latency.py), beyond
    # what the interpreter's own start imports (an editable install's finder: pathlib)
    bare = subprocess.run([sys.executable, "-X", "importtime", "-c", "pass"], capture_output=True, text=True,
                          env=env, timeout=60).stderr
    startup = {line.split("|")[-1].strip() for line in bare.splitlines() if line.startswith("import time:")}
    # (shutil: argparse asks it the terminal width, unless told: cli/main.py _Formatter)
    assert not (imported - startup) & {"pathlib", "difflib", "random", "shutil", "sdfc.compiler.tables"}
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(width=32, allow_nan=True, allow_infinity=True), min_size=3, max_size=60),
       st.sampled_from([0.0, 1.0, -2.0, 3.5, 0.25]))
def test_encode_linear8_is_quantize(values, exposure):
    n = len(values) // 3
    rgb = np.array(values[:3 * n], dtype=np.float32).reshape(1, n, 3)
    buf = (ctypes.c_float * rgb.size).from_buffer_copy(rgb.tobytes())
    codes = image_io.encode_8bit(Pixels(buf, rgb.shape), "linear", exposure)
    want = image_io.to_8bit(rgb, "linear", exposure)
    assert codes.array().tobytes() == want.tobytes()
    top = want.max(axis=2)
    assert codes.black == float((top == 0).sum()) / n and codes.clipped == float((top == 255).sum()) / n


@pytest.mark.parametrize("ext", [".png", ".tif", ".jpg", ".bmp"])
def test_codes_write_as_the_array_path_does(tmp_path, ext):
    rng = np.random.default_rng(3)
    rgb = (rng.random((37, 53, 3)) * 1.3 - 0.1).astype(np.float32)
    buf = (ctypes.c_float * rgb.size).from_buffer_copy(rgb.tobytes())
    image_io.write_image(str(tmp_path / f"c{ext}"), Pixels(buf, rgb.shape), "linear")
    image_io.write_image(str(tmp_path / f"a{ext}"), rgb, "linear")
    assert np.array_equal(image_io.read_image(str(tmp_path / f"c{ext}")), image_io.read_image(str(tmp_path / f"a{ext}")))
    if ext != ".jpg":
        assert np.array_equal(image_io.read_image(str(tmp_path / f"c{ext}")), image_io.to_8bit(rgb))
