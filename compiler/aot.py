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
    OUT     a program: ``OUT -o image.ppm [--width W --height H --threads N --force]``
            writes the image ``sdfc render --display linear`` writes, as binary PPM (the
            only format it writes), with the same size limits.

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

from sdfc.language import files
from sdfc.language.errors import SdfcError, check_output_path
from sdfc.language.model import Scene

from sdfc.runtime import cflags
from sdfc.runtime.abi import PRECISIONS

from . import codegen, jit, pipeline
from .abi_types import F32, F64, FRAME, FRAME_FIELDS, I32, LIGHT, MATERIAL, PTR, RENDER_FN
from .plan import Plan

KINDS = {".o": "object", ".so": "shared library", "": "executable"}

#: The flags setup.py builds the Python extension with (runtime/cflags.py), plus what
#: setuptools adds that matters, or the runtime's shading may round differently.
RUNTIME_CFLAGS = (*cflags.CFLAGS, *cflags.WARNINGS, *cflags.EXTENSION_EXTRA)
RUNTIME_LIBS = cflags.LIBS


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
    needed = ("sdfc_abi.h", cflags.SCENE_HEADER, cflags.AOT_MAIN, *cflags.SOURCES)
    if not all((here / name).exists() for name in needed):
        raise SdfcError(f"the runtime's C sources are missing from {here}; reinstall sdfc")
    return here


class _Kernels:
    """What frame.frame_spec reads from a CompiledScene, without compiling anything."""

    def __init__(self, scene: Scene, plan: Plan, symbols):
        self.scene, self.plan, self.symbols = scene, plan, set(symbols)

    def address(self, name: str) -> int:
        return 1 if name in self.symbols else 0


def source_name(scene: Scene) -> str:
    """The scene's file name, safe inside a C comment."""
    return os.path.basename(scene.source).replace("*/", "* /")


def rt_dir_or_package() -> Path:
    """The runtime's folder in the installed package (the header needs no C compiler)."""
    import sdfc.runtime

    return Path(sdfc.runtime.__file__).resolve().parent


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
    lights = [ir.Constant(LIGHT, [_f32s(p), _f32s(e), I32(1 if s else 0), F32(float(soft[0]) if soft else 0.0)])
              for p, e, s, *soft in spec.lights]
    mats = [ir.Constant(MATERIAL, [_f32s(c), F32(kd), F32(ks), F32(ns), F32(float(ao[0]) if ao else 0.0)])
            for c, kd, ks, ns, *ao in spec.materials]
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
        "params": null,  # an animated scene is compiled ahead of time as a still frame
        "cone": kernel["sdfc_cone"] if spec.cone and "sdfc_cone" in kernel else null,
        "soft_shadow": kernel["sdfc_soft_shadow"] if spec.soft_shadow and "sdfc_soft_shadow" in kernel else null,
        "occlusion": kernel["sdfc_occlusion"] if spec.occlusion and "sdfc_occlusion" in kernel else null,
        "ambient": _f32s(spec.ambient),
        "precision": I32(PRECISIONS[spec.precision]),
        "camera_f64": ir.Constant(ir.ArrayType(F64, 9), [F64(float(v)) for v in spec.camera]),
        "tan_half_fov_f64": F64(spec.tan_half_fov),
    }
    g_frame = _private_global(module, "scene.frame", ir.Constant(FRAME, [values[n] for n in FRAME_FIELDS]))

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

    sources = [rt_dir / name for name in cflags.SOURCES]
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
    """Move a finished file over ``dst`` (sdfc.language.files: umask, kept mode, symlinks)."""
    files.copy_into(src, dst)


def compile_aot(scene: Scene, plan: Plan, out: str) -> AotResult:
    """Writes ``out`` (and ``out``'s header for an object file); see the module doc."""
    from .frame import frame_spec

    ext = output_kind(out)
    check_output_path(out)
    cc = find_cc() if ext != ".o" else None
    rt_dir = runtime_sources() if ext != ".o" else None

    plan = pipeline.resolve_plan(plan, runnable=False)
    symbols = codegen.kernel_symbols(plan)
    s = scene.settings
    spec = frame_spec(_Kernels(scene, plan, symbols), s.width, s.height)
    tm = jit.aot_target_machine(plan.target)
    frame_size = FRAME.get_abi_size(tm.target_data)
    irb = pipeline.build_ir(scene, plan, tm=tm, extra=lambda m: emit_entry_points(m, spec, symbols, frame_size))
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
                shadow = "with" if "sdfc_shadow" in symbols else "without"
                fh.write(f"/* {stem}.h: {source_name(scene)}, compiled by `sdfc compile` at {s.width}x{s.height} "
                         f"({shadow} a shadow kernel) */\n")
                fh.write((rt_dir_or_package() / cflags.SCENE_HEADER).read_text(encoding="utf-8"))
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
                cmd += [str(rt_dir / cflags.AOT_MAIN), *sources, obj]
            _run_cc(cmd + list(RUNTIME_LIBS))
            timings["link"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            _replace_into(linked, out)
    timings["write"] = time.perf_counter() - t0
    return AotResult(outputs, KINDS[ext], plan, timings)
