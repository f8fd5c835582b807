"""Ahead of time: one scene -> an object file, a shared library or a standalone program.

The kernels are the ones ``sdfc render`` runs: the same IR, the same triple and data
layout, the same passes (compiler/jit.py); only the target machine differs
(position-independent code instead of MCJIT's). Next to them the module holds the
frame description of ``compiler/frame.py`` (camera, lights, materials, samples,
effects) as constant globals, and the entry points below, so nothing but the runtime's
``sdfc_render`` is left for the linker:

    OUT.o   kernels + baked frame + entry points; OUT.h declares them. Link with the
            runtime's C sources (sdfc/runtime/*.c) to render.
    OUT.so  the same with the runtime linked in.
    OUT     a program: ``OUT -o image.ppm [--width W --height H --threads N]`` writes
            the image ``sdfc render`` writes, quantized as the paper (trunc(min(1, v) * 255)).

The library and the program are linked by the system C compiler (``$CC``, else
``cc``), building the runtime with the flags setup.py builds the Python extension with,
so its floating point matches too.
"""
from __future__ import annotations

import hashlib
import json
import os
import shlex
import shutil
import subprocess
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List

from llvmlite import ir

from sdfc.language.errors import SdfcError, check_output_path
from sdfc.language.model import Scene

from . import build, codegen, jit
from .plan import Plan

#: Must stay the flags of setup.py's Extension (plus what setuptools adds that matters:
#: -fPIC, -fwrapv, -DNDEBUG), or the runtime's shading may round differently.
RUNTIME_CFLAGS = ("-O3", "-std=c11", "-mavx2", "-mfma", "-pthread", "-fno-math-errno",
                  "-fPIC", "-fwrapv", "-DNDEBUG")
RUNTIME_LIBS = ("-pthread", "-lm")

KINDS = {".o": "object", ".so": "shared library", "": "executable"}

HEADER = """\
/* {name}.h - entry points of a scene compiled by `sdfc compile` (from {source}).
 *
 * {name}.o holds the scene's kernels (sdfc_march, sdfc_normal{shadow}) and its frame
 * description; link it with the sdfc runtime (sdfc/runtime/*.c, or {name}.so).
 */
#ifndef SDFC_SCENE_H
#define SDFC_SCENE_H

#include "sdfc_abi.h"

/* Fills *frame with the compiled scene's frame (camera, lights, materials, samples,
 * kernels) at width x height; 0 keeps the scene's own size ({width} x {height}).
 * The arrays it points to are constant and live as long as the program. Returns 0. */
int sdfc_scene_frame(sdfc_frame *frame, int width, int height);

/* Renders the scene with sdfc_render: rgb_out receives width*height*3 floats (linear,
 * unclamped, row-major from the top-left); 0 for width or height keeps the scene's
 * size. threads <= 0 uses every core. Returns sdfc_render's status (0 = success). */
int sdfc_scene_render(int width, int height, int threads, float *rgb_out);

#endif
"""

MAIN_C = r"""/* The standalone renderer `sdfc compile` links around one compiled scene. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "sdfc_abi.h"

int sdfc_scene_frame(sdfc_frame *frame, int width, int height);

static const char *prog;

static int fail(const char *what, const char *detail) {
    fprintf(stderr, "%s: error: %s%s%s\n", prog, what, detail ? ": " : "", detail ? detail : "");
    return 1;
}

static int usage(void) {
    fprintf(stderr, "usage: %s -o IMAGE.ppm [--width W] [--height H] [--threads N]\n", prog);
    return 1;
}

static int parse_int(const char *flag, const char *text, int lo, int hi, int *out) {
    char *end;
    errno = 0;
    long v = strtol(text, &end, 10);
    if (errno || end == text || *end || v < lo || v > hi) {
        fprintf(stderr, "%s: error: %s expects a whole number in %d..%d, got '%s'\n", prog, flag, lo, hi, text);
        return 0;
    }
    *out = (int)v;
    return 1;
}

/* The paper's quantization, as the Python side's: trunc(clamp(v, 0, 1) * 255), NaN -> 0. */
static unsigned char quantize(float v) {
    if (!(v > 0.0f))
        return 0;
    if (v > 1.0f)
        v = 1.0f;
    return (unsigned char)(v * 255.0f);
}

/* Writes binary PPM to a temporary file beside the target, then renames it over. */
static int write_ppm(const char *path, const float *rgb, int w, int h) {
    size_t n = (size_t)w * h * 3;
    unsigned char *px = malloc(n);
    if (!px)
        return fail("out of memory", NULL);
    for (size_t i = 0; i < n; i++)
        px[i] = quantize(rgb[i]);
    size_t len = strlen(path);
    char *tmp = malloc(len + 16);
    if (!tmp) {
        free(px);
        return fail("out of memory", NULL);
    }
    snprintf(tmp, len + 16, "%s.tmp%ld", path, (long)getpid());
    FILE *f = fopen(tmp, "wb");
    int ok = f != NULL;
    if (ok) {
        ok = fprintf(f, "P6\n%d %d\n255\n", w, h) > 0 && fwrite(px, 1, n, f) == n;
        ok = (fclose(f) == 0) && ok;
    }
    if (ok)
        ok = rename(tmp, path) == 0;
    int err = errno;
    if (!ok)
        remove(tmp);
    free(px);
    free(tmp);
    return ok ? 0 : fail(path, strerror(err));
}

int main(int argc, char **argv) {
    prog = argc > 0 ? argv[0] : "render";
    const char *out = NULL;
    int width = 0, height = 0, threads = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
            usage();
            return 0;
        }
        if (i + 1 >= argc)
            return usage();
        const char *v = argv[++i];
        if (!strcmp(a, "-o") || !strcmp(a, "--output"))
            out = v;
        else if (!strcmp(a, "--width")) {
            if (!parse_int(a, v, 1, 1 << 15, &width))
                return 1;
        } else if (!strcmp(a, "--height")) {
            if (!parse_int(a, v, 1, 1 << 15, &height))
                return 1;
        } else if (!strcmp(a, "--threads")) {
            if (!parse_int(a, v, 0, 256, &threads))
                return 1;
        } else
            return usage();
    }
    if (!out)
        return usage();
    sdfc_frame frame;
    sdfc_scene_frame(&frame, width, height);
    float *rgb = malloc((size_t)frame.width * frame.height * 3 * sizeof(float));
    if (!rgb)
        return fail("out of memory", NULL);
    int status = sdfc_render(&frame, threads, rgb, NULL, NULL, NULL);
    if (status != 0) {
        free(rgb);
        return fail("the runtime failed", status == -1 ? "out of memory" : "frame rejected");
    }
    int rc = write_ppm(out, rgb, frame.width, frame.height);
    free(rgb);
    return rc;
}
"""

# sdfc_abi.h's structs, field for field (runtime/abi.py mirrors them for ctypes and
# tests/runtime/test_runtime_abi.py checks that mirror against the header).
I32, F32, PTR = ir.IntType(32), ir.FloatType(), ir.PointerType()
V3 = ir.ArrayType(F32, 3)
LIGHT = ir.LiteralStructType([V3, V3, I32, I32])
MATERIAL = ir.LiteralStructType([V3, F32, F32, F32])
FRAME_FIELDS = (
    ("width", I32), ("height", I32), ("samples", I32), ("n_samples", I32),
    ("sample_u", PTR), ("sample_v", PTR), ("camera", ir.ArrayType(F32, 9)),
    ("tan_half_fov", F32), ("max_distance", F32), ("t_start", F32), ("shadow_t_start", F32),
    ("background", V3), ("reflection_depth", I32), ("effects", I32), ("n_lights", I32),
    ("n_objects", I32), ("lights", PTR), ("materials", PTR), ("march", PTR), ("shadow", PTR),
    ("normal", PTR), ("tile", I32), ("collect", I32), ("progress", PTR),
)
FRAME = ir.LiteralStructType([t for _, t in FRAME_FIELDS])
RENDER_FN = ir.FunctionType(I32, [PTR, I32, PTR, PTR, PTR, PTR])


@dataclass
class AotResult:
    outputs: List[str]
    kind: str
    plan: Plan
    timings: Dict[str, float] = field(default_factory=dict)


def output_kind(path: str) -> str:
    ext = os.path.splitext(path)[1]
    if ext not in KINDS:
        raise SdfcError(f"cannot tell what to write from '{path}': name it OUT.o (object file), "
                        f"OUT.so (shared library) or OUT without an extension (executable)")
    return ext


def find_cc() -> List[str]:
    cc = shlex.split(os.environ.get("CC", "")) or ["cc"]
    if shutil.which(cc[0]) is None:
        how = "$CC" if os.environ.get("CC") else "cc"
        raise SdfcError(f"no C compiler found ({how} '{cc[0]}' is not on PATH): linking a shared library or "
                        f"an executable needs one; install gcc or clang, or set CC (an object file, OUT.o, needs none)")
    return cc


def runtime_sources() -> Path:
    import sdfc.runtime

    here = Path(sdfc.runtime.__file__).resolve().parent
    if not (here / "sdfc_abi.h").exists() or not list(here.glob("*.c")):
        raise SdfcError(f"the runtime's C sources are missing from {here}; reinstall sdfc")
    return here


class _Kernels:
    """What frame.frame_spec reads from a CompiledScene, without compiling anything."""

    def __init__(self, scene: Scene, plan: Plan, symbols):
        self.scene, self.plan, self.symbols = scene, plan, set(symbols)

    def address(self, name: str) -> int:
        return 1 if name in self.symbols else 0


def _f32s(values) -> ir.Constant:
    return ir.Constant(ir.ArrayType(F32, len(values)), [F32(float(v)) for v in values])


def _private_global(module, name, value: ir.Constant):
    g = ir.GlobalVariable(module, value.type, name=name)
    g.initializer = value
    g.global_constant = True
    g.linkage = "private"
    return g


def emit_entry_points(module: ir.Module, spec, symbols, frame_size: int) -> None:
    """The baked frame (constant globals) and sdfc_scene_frame / sdfc_scene_render."""
    from sdfc.runtime.library import grid_offsets

    su, sv = (spec.sample_u, spec.sample_v) if spec.sample_u is not None else grid_offsets(spec.samples)
    g_u = _private_global(module, "scene.sample_u", _f32s(su))
    g_v = _private_global(module, "scene.sample_v", _f32s(sv))
    null = ir.Constant(PTR, None)
    lights = [ir.Constant(LIGHT, [_f32s(p), _f32s(e), I32(1 if s else 0), I32(0)]) for p, e, s in spec.lights]
    mats = [ir.Constant(MATERIAL, [_f32s(c), F32(kd), F32(ks), F32(ns)]) for c, kd, ks, ns in spec.materials]
    g_l = _private_global(module, "scene.lights", ir.Constant(ir.ArrayType(LIGHT, len(lights)), lights)) if lights else null
    g_m = _private_global(module, "scene.materials", ir.Constant(ir.ArrayType(MATERIAL, len(mats)), mats)) if mats else null
    kernel = {s: module.globals[s] for s in symbols}
    values = {
        "width": I32(spec.width), "height": I32(spec.height), "samples": I32(spec.samples),
        "n_samples": I32(len(su)), "sample_u": g_u, "sample_v": g_v, "camera": _f32s(spec.camera),
        "tan_half_fov": F32(spec.tan_half_fov), "max_distance": F32(spec.max_distance),
        "t_start": F32(spec.t_start), "shadow_t_start": F32(spec.shadow_t_start),
        "background": _f32s(spec.background), "reflection_depth": I32(spec.reflection_depth),
        "effects": I32(spec.effects), "n_lights": I32(len(lights)), "n_objects": I32(len(mats)),
        "lights": g_l, "materials": g_m, "march": kernel["sdfc_march"],
        "shadow": kernel["sdfc_shadow"] if spec.shadow and "sdfc_shadow" in kernel else null,
        "normal": kernel["sdfc_normal"], "tile": I32(spec.tile), "collect": I32(0),
        "progress": null,
    }
    g_frame = _private_global(module, "scene.frame", ir.Constant(FRAME, [values[n] for n, _ in FRAME_FIELDS]))

    memcpy = ir.Function(module, ir.FunctionType(ir.VoidType(), [PTR, PTR, ir.IntType(64), ir.IntType(1)]),
                         name="llvm.memcpy.p0.p0.i64")
    fill = ir.Function(module, ir.FunctionType(I32, [PTR, I32, I32]), name="sdfc_scene_frame")
    out, w, h = fill.args
    out.name, w.name, h.name = "frame", "width", "height"
    b = ir.IRBuilder(fill.append_basic_block("entry"))
    b.call(memcpy, [out, g_frame, ir.IntType(64)(frame_size), ir.IntType(1)(0)])
    for arg, idx in ((w, 0), (h, 1)):
        given = b.icmp_signed(">", arg, I32(0))
        ptr = b.gep(out, [I32(0), I32(idx)], inbounds=True, source_etype=FRAME)
        old = b.load(ptr, typ=I32)
        b.store(b.select(given, arg, old), ptr)
    b.ret(I32(0))

    render = ir.Function(module, RENDER_FN, name="sdfc_render")
    run = ir.Function(module, ir.FunctionType(I32, [I32, I32, I32, PTR]), name="sdfc_scene_render")
    w, h, threads, rgb = run.args
    w.name, h.name, threads.name, rgb.name = "width", "height", "threads", "rgb_out"
    b = ir.IRBuilder(run.append_basic_block("entry"))
    frame = b.alloca(FRAME, name="frame")
    b.call(fill, [frame, w, h])
    b.ret(b.call(render, [frame, threads, rgb, null, null, null]))


def _run_cc(cmd: List[str]) -> None:
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        lines = [ln for ln in done.stderr.splitlines() if "error" in ln] or done.stderr.splitlines() or ["(no output)"]
        raise SdfcError(f"{cmd[0]} failed (exit {done.returncode}) linking the scene: {lines[0].strip()}")


def runtime_objects(cc: List[str], rt_dir: Path, tmp: str) -> List[str]:
    """The runtime's C sources compiled to objects, in parallel, and kept in the kernel
    cache's folder keyed by compiler, flags and source text (a link then takes ~0.1 s)."""
    from . import cache

    sources = sorted(rt_dir.glob("*.c"))
    h = hashlib.sha256()
    for part in (*cc, *RUNTIME_CFLAGS, _cc_version(cc)):
        h.update(part.encode() + b"\0")
    for path in sorted([*sources, *rt_dir.glob("*.h")]):
        h.update(path.name.encode() + b"\0" + path.read_bytes())
    kept = cache.runtime_dir() / h.hexdigest()[:32]
    names = [p.stem + ".o" for p in sources]
    if cache.enabled() and _kept_objects_ok(kept, names):
        return [str(kept / n) for n in names]
    if cache.enabled() and kept.exists():
        shutil.rmtree(kept, ignore_errors=True)  # damaged: rebuilt below, never linked
    build_dir = Path(tempfile.mkdtemp(prefix="runtime-", dir=tmp))
    cmds = [[*cc, *RUNTIME_CFLAGS, f"-I{rt_dir}", "-c", str(src), "-o", str(build_dir / n)]
            for src, n in zip(sources, names)]
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        list(pool.map(_run_cc, cmds))
    if cache.enabled():
        try:
            kept.parent.mkdir(parents=True, exist_ok=True)
            staged = Path(tempfile.mkdtemp(prefix=".tmp-", dir=kept.parent))
            for n in names:
                shutil.copyfile(build_dir / n, staged / n)
            (staged / _MANIFEST).write_text(json.dumps(_digests(staged, names)))
            os.replace(staged, kept)  # atomic; another process may have won the race
        except OSError:
            pass
    return [str(build_dir / n) for n in names]


_MANIFEST = "sha256.json"  # name -> SHA-256 of each kept object, checked before every link


def _digests(folder: Path, names: List[str]) -> dict:
    return {n: hashlib.sha256((folder / n).read_bytes()).hexdigest() for n in names}


def _kept_objects_ok(kept: Path, names: List[str]) -> bool:
    """Every kept object a regular file whose digest is the one written with it."""
    try:
        want = json.loads((kept / _MANIFEST).read_text())
        if not isinstance(want, dict):
            return False
        for n in names:
            if not (kept / n).is_file() or (kept / n).is_symlink():
                return False
        return _digests(kept, names) == {n: want.get(n) for n in names}
    except (OSError, ValueError):
        return False


def _cc_version(cc: List[str]) -> str:
    try:
        return subprocess.run([*cc, "--version"], capture_output=True, text=True, timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        return ""


def _replace_into(src: str, dst: str) -> None:
    """Move a finished file over ``dst`` (a copy first when they are on different file systems)."""
    directory = os.path.dirname(os.path.abspath(dst))
    fd, tmp = tempfile.mkstemp(prefix=".sdfc-", dir=directory)
    os.close(fd)
    try:
        shutil.copyfile(src, tmp)
        shutil.copymode(src, tmp)
        os.replace(tmp, dst)
    except OSError as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise SdfcError(f"cannot write '{dst}': {exc.strerror or exc}") from None
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def compile_aot(scene: Scene, plan: Plan, out: str) -> AotResult:
    """Writes ``out`` (and ``out``'s header for an object file); see the module doc."""
    from .frame import frame_spec

    ext = output_kind(out)
    check_output_path(out)
    cc = find_cc() if ext != ".o" else None
    rt_dir = runtime_sources() if ext != ".o" else None

    plan = build.resolve_plan(plan, runnable=False)
    symbols = codegen.kernel_symbols(plan)
    s = scene.settings
    spec = frame_spec(_Kernels(scene, plan, symbols), s.width, s.height)
    tm = jit.aot_target_machine(plan.target)
    frame_size = FRAME.get_abi_size(tm.target_data)
    irb = build.build_ir(scene, plan, tm=tm, extra=lambda m: emit_entry_points(m, spec, symbols, frame_size))
    timings = {"ir": irb.seconds}
    compiled = jit.compile_object(irb.text, tm, keep_ir=False, externals=("sdfc_render",))
    timings.update(compiled.timings)

    t0 = time.perf_counter()
    name = os.path.basename(out)
    with tempfile.TemporaryDirectory(prefix="sdfc-aot-") as tmp:
        obj = os.path.join(tmp, "scene.o")
        with open(obj, "wb") as fh:
            fh.write(compiled.object_code)
        outputs = [out]
        if ext == ".o":
            stem = os.path.splitext(name)[0]
            hdr = os.path.join(tmp, "scene.h")
            with open(hdr, "w", encoding="utf-8") as fh:
                fh.write(HEADER.format(name=stem, source=scene.source, width=s.width, height=s.height,
                                       shadow=", sdfc_shadow" if "sdfc_shadow" in symbols else ""))
            _replace_into(obj, out)
            header_out = os.path.splitext(out)[0] + ".h"
            _replace_into(hdr, header_out)
            outputs.append(header_out)
        else:
            sources = runtime_objects(cc, rt_dir, tmp)
            linked = os.path.join(tmp, "linked")
            cmd = [*cc, *RUNTIME_CFLAGS, f"-I{rt_dir}", "-o", linked]
            if ext == ".so":
                cmd += ["-shared", *sources, obj]
            else:
                main_c = os.path.join(tmp, "main.c")
                with open(main_c, "w", encoding="utf-8") as fh:
                    fh.write(MAIN_C)
                cmd += [main_c, *sources, obj]
            _run_cc(cmd + list(RUNTIME_LIBS))
            timings["link"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            _replace_into(linked, out)
    timings["write"] = time.perf_counter() - t0
    return AotResult(outputs, KINDS[ext], plan, timings)
