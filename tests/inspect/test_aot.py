"""`sdfc compile`: the object file, shared library and program render what `sdfc render`
renders, bit for bit."""
from __future__ import annotations

import ctypes
import subprocess

import numpy as np
import pytest

from sdfc.compiler import aot, jit, pipeline
from sdfc.language import load

SIZE = ("--width", "64", "--height", "48")


def test_the_aot_frame_is_the_abi_frame():
    """The baked frame is built from the one ABI description (the offsets themselves are
    checked against the C header in tests/runtime/test_runtime_abi.py)."""
    from sdfc.compiler import abi_types

    assert aot.FRAME is abi_types.FRAME and aot.FRAME_FIELDS == abi_types.FRAME_FIELDS


def test_executable_renders_what_render_renders(sdfc, scene_file, tmp_path, runtime, cc):
    exe = tmp_path / "scene"
    r = sdfc("compile", scene_file, "-o", exe, *SIZE, "--timings", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    for stage in ("parse+check", "plan", "IR build", "optimize", "codegen", "link"):
        assert stage in r.stderr, stage
    ref = tmp_path / "ref.ppm"
    assert sdfc("render", scene_file, "-o", ref, *SIZE, "--quiet", "--display", "linear", cwd=tmp_path).returncode == 0
    for threads in ("1", "2"):
        out = tmp_path / f"aot{threads}.ppm"
        done = subprocess.run([str(exe), "-o", str(out), "--threads", threads], capture_output=True, text=True)
        assert done.returncode == 0, done.stderr
        assert out.read_bytes() == ref.read_bytes()
    # A size given to the program overrides the baked one, like --width/--height to render.
    small, small_ref = tmp_path / "small.ppm", tmp_path / "small_ref.ppm"
    subprocess.run([str(exe), "-o", str(small), "--width", "40", "--height", "30"], check=True)
    assert sdfc("render", scene_file, "-o", small_ref, "--width", 40, "--height", 30, "--quiet",
                "--display", "linear", cwd=tmp_path).returncode == 0
    assert small.read_bytes() == small_ref.read_bytes()
    assert small.read_bytes().startswith(b"P6\n40 30\n255\n")


def test_f64_executable_renders_what_render_renders(sdfc, scene_file, tmp_path, cc):
    """An f64 build's baked frame asks for the runtime's f64 rays (its precision and f64
    camera, ABI 3): the program's image is the in-process f64 render's, bit for bit."""
    exe = tmp_path / "scene64"
    f64 = ("--set", "precision=f64")
    r = sdfc("compile", scene_file, "-o", exe, *SIZE, *f64, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    ref, out = tmp_path / "ref64.ppm", tmp_path / "aot64.ppm"
    assert sdfc("render", scene_file, "-o", ref, *SIZE, *f64, "--quiet", "--display", "linear",
                cwd=tmp_path).returncode == 0
    done = subprocess.run([str(exe), "-o", str(out)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert out.read_bytes() == ref.read_bytes()
    f32 = tmp_path / "ref32.ppm"
    assert sdfc("render", scene_file, "-o", f32, *SIZE, "--quiet", "--display", "linear", cwd=tmp_path).returncode == 0
    assert f32.read_bytes() != ref.read_bytes()  # the f64 program is not the f32 one


def test_executable_errors_are_one_line(scene_file, tmp_path, cc, cache_dir):
    exe = tmp_path / "scene"
    build_ = aot.compile_aot(load(scene_file), pipeline.plan_for(load(scene_file)), str(exe))
    assert build_.outputs == [str(exe)]
    for args, needle in ((["--width", "0", "-o", "x.ppm"], "--width"), ([], "usage"),
                         (["-o", str(tmp_path / "no" / "x.ppm")], "No such file")):
        done = subprocess.run([str(exe), *args], capture_output=True, text=True)
        assert done.returncode == 1 and needle in done.stderr and len(done.stderr.splitlines()) == 1, done.stderr
    assert not list(tmp_path.glob("**/*.tmp*")) and not list(tmp_path.glob("**/.*sdfc-tmp*"))


def test_executable_writes_ppm_only_within_render_limits(scene_file, tmp_path, cc, cache_dir):
    """It used to write PPM bytes into g.png and to accept 20000x20000 (10 minutes, no output)."""
    exe = tmp_path / "scene"
    small = load(scene_file).with_settings(width=24, height=16)
    aot.compile_aot(small, pipeline.plan_for(small), str(exe))
    for args, needle in ((["-o", "g.png"], "writes binary PPM only"),
                         (["-o", "g.ppm", "--width", "20000"], "1..16384"),
                         (["-o", "g.ppm", "--height", "16385"], "1..16384")):
        done = subprocess.run([str(exe), *args], capture_output=True, text=True, cwd=tmp_path, timeout=60)
        assert done.returncode == 1 and needle in done.stderr and len(done.stderr.splitlines()) == 1, done.stderr
    assert not (tmp_path / "g.png").exists() and not (tmp_path / "g.ppm").exists()
    # files as sdfc writes them: umask, kept mode, symlink target, read-only needs --force, devices
    out = tmp_path / "g.ppm"
    done = subprocess.run(f"umask 077 && {exe} -o {out}", shell=True, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert oct(out.stat().st_mode & 0o777) == oct(0o600)
    out.chmod(0o640)
    assert subprocess.run([str(exe), "-o", str(out)]).returncode == 0
    assert oct(out.stat().st_mode & 0o777) == oct(0o640)
    link = tmp_path / "link.ppm"
    link.symlink_to(out.name)
    out.write_bytes(b"stale")
    assert subprocess.run([str(exe), "-o", str(link)]).returncode == 0
    assert link.is_symlink() and out.read_bytes().startswith(b"P6\n24 16\n")
    out.chmod(0o444)
    done = subprocess.run([str(exe), "-o", str(out)], capture_output=True, text=True)
    assert done.returncode == 1 and "read-only" in done.stderr
    assert subprocess.run([str(exe), "-o", str(out), "--force"]).returncode == 0
    assert oct(out.stat().st_mode & 0o777) == oct(0o444)
    assert subprocess.run([str(exe), "-o", "/dev/null"]).returncode == 0
    assert not [p for p in tmp_path.iterdir() if "sdfc-tmp" in p.name]


def test_shared_library_renders_what_the_api_renders(scene_file, tmp_path, runtime, cc):
    from sdfc import api

    scene = load(scene_file).with_settings(width=56, height=40)
    so = tmp_path / "scene.so"
    aot.compile_aot(scene, pipeline.plan_for(scene, target="avx2"), str(so))
    lib = ctypes.CDLL(str(so))
    lib.sdfc_scene_render.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.POINTER(ctypes.c_float)]
    rgb = np.zeros((40, 56, 3), dtype=np.float32)
    assert lib.sdfc_scene_render(0, 0, 2, rgb.ctypes.data_as(ctypes.POINTER(ctypes.c_float))) == 0
    ref = api.render_scene(scene, target="avx2").rgb
    assert np.array_equal(rgb, ref)

    from sdfc.runtime import abi

    frame = abi.Frame()
    lib.sdfc_scene_frame(ctypes.byref(frame), 0, 17)
    assert (frame.width, frame.height, frame.n_objects, frame.n_lights) == (56, 17, 4, 1)
    assert frame.march and frame.normal and frame.shadow


def test_object_file_links_with_the_runtime(scene_file, tmp_path, runtime, cc, cache_dir):
    scene = load(scene_file).with_settings(width=24, height=16)
    obj = tmp_path / "scene.o"
    res = aot.compile_aot(scene, pipeline.plan_for(scene, target="avx2"), str(obj))
    header = tmp_path / "scene.h"
    assert res.outputs == [str(obj), str(header)]
    assert "int sdfc_scene_render(int width, int height, int threads, float *rgb_out);" in header.read_text()
    main = tmp_path / "main.c"
    main.write_text('#include <stdio.h>\n#include "scene.h"\n'
                    "int main(void) { static float rgb[24 * 16 * 3];\n"
                    "  if (sdfc_scene_render(0, 0, 1, rgb)) return 1;\n"
                    "  fwrite(rgb, sizeof rgb, 1, stdout); return 0; }\n")
    rt = aot.runtime_sources()
    cmd = [*aot.find_cc(), *aot.RUNTIME_CFLAGS, f"-I{rt}", f"-I{tmp_path}", str(main), str(obj),
           *aot.runtime_objects(aot.find_cc(), rt, str(tmp_path)), "-o", str(tmp_path / "prog"), *aot.RUNTIME_LIBS]
    subprocess.run(cmd, check=True, capture_output=True)
    out = subprocess.run([str(tmp_path / "prog")], capture_output=True, check=True).stdout
    from sdfc import api

    ref = api.render_scene(scene, target="avx2").rgb
    assert np.array_equal(np.frombuffer(out, dtype=np.float32).reshape(16, 24, 3), ref)


def test_avx512_object(scene_file, tmp_path):
    if not jit.host_has("avx512"):
        pytest.skip("host has no AVX-512")
    scene = load(scene_file)
    aot.compile_aot(scene, pipeline.plan_for(scene, target="avx512").with_(width=16), str(tmp_path / "w16.o"))
    assert (tmp_path / "w16.o").stat().st_size > 0


OPT_IN_SCENE = """render { ambient (0.2, 0.22, 0.25)  ao_radius 0.6 }
camera { position (0, 2, 6)  look_at (0, 0.5, 0)  fov 45 }
light { position (4, 6, 3)  emission (600, 600, 600)  softness 0.08 }
light { position (-5, 4, 4)  emission (100, 100, 130) }
sphere { radius 1  position (0, 1, 0)  material { color (0.9, 0.3, 0.2)  ao 1 } }
plane { normal (0, 1, 0)  material { color (0.8, 0.8, 0.8)  ao 1 } }
"""


def test_executable_renders_the_opt_in_effects_as_render_does(sdfc, tmp_path, cc):
    """Soft shadows, the ambient term and occlusion baked into a program: its frame
    carries the soft-shadow and occlusion kernels, the ambient light, the lights'
    softness and the materials' ao, and it renders what `sdfc render` renders."""
    scene = tmp_path / "fx.sdf"
    scene.write_text(OPT_IN_SCENE)
    exe = tmp_path / "fx"
    r = sdfc("compile", scene, "-o", exe, *SIZE, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    ref, out = tmp_path / "ref.ppm", tmp_path / "aot.ppm"
    assert sdfc("render", scene, "-o", ref, *SIZE, "--quiet", "--display", "linear", cwd=tmp_path).returncode == 0
    subprocess.run([str(exe), "-o", str(out), "--threads", "1"], check=True)
    assert out.read_bytes() == ref.read_bytes()
