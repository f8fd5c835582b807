"""LLVM IR text -> optimized machine code: an object file, loaded into this process.

Every compile goes IR text -> parse + verify -> optimize -> ``emit_object`` -> load,
and a kernel-cache hit (compiler/cache.py) enters at the last step with the same bytes,
so a cached scene runs exactly the machine code a fresh compile would have produced.
The load is the C runtime's (runtime/host.c: the object's sections copied into fresh
pages and relocated), not MCJIT's, so a cache hit imports no LLVM at all: llvmlite's
binding is loaded on first use (``llvm`` below), by a compile, ``ir`` or ``asm``.
MCJIT stays as the fallback for an object the loader refuses (``load_object``).

Guarantees: every module is round-tripped through the parser and verifier; modules carry
the target machine's triple and data layout before any pass runs (the JIT and the
ahead-of-time object are optimized for the same layout, so their floating point agrees
bit for bit); the target machine is made fresh per engine with the CPU name and
features spelled out (never "whatever the host is" by accident); every external symbol
the optimized module still declares resolves before a function address is handed out
(MCJIT would otherwise abort at load); a ``Jitted`` keeps its engine alive as long as
it lives.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Dict, Iterable

from sdfc.language.errors import SdfcError

from .plan import TARGET_CHOICES, TARGET_FEATURES



class _Binding:
    """``llvmlite.binding``, imported on first use (80 ms a process otherwise pays)."""

    def __getattr__(self, name):
        import llvmlite.binding as binding

        globals()["llvm"] = binding
        return getattr(binding, name)


llvm = _Binding()

_initialized = False

# Baseline x86-64-v3 (Haswell-class: AVX2 + FMA) and x86-64-v4 (AVX-512 F/VL/BW/DQ/CD).
_V3 = "+sse,+sse2,+sse3,+ssse3,+sse4.1,+sse4.2,+popcnt,+avx,+avx2,+fma,+f16c,+bmi,+bmi2,+lzcnt,+movbe,+xsave"
TARGETS = {
    "avx2": ("x86-64-v3", _V3 + ",-avx512f"),
    "avx512": ("x86-64-v4", _V3 + ",+avx512f,+avx512vl,+avx512bw,+avx512dq,+avx512cd,+evex512"),
}

# The middle end. The kernels arrive folded, vectorized and free of memory traffic to
# promote, so the O3 pipeline's gains are in instcombine and CFG clean-up; on the
# massive scene O3 spends ~10x as long for no measurable render speed-up (bench/compile.py).
FUNCTION_PASSES = ("instruction_combine", "simplify_cfg")


def initialize() -> None:
    global _initialized
    if not _initialized:
        llvm.initialize_native_target()
        llvm.initialize_native_asmprinter()
        llvm.initialize_native_asmparser()
        _initialized = True


_host_features = None


def host_features() -> frozenset:
    """The CPU features of this host that the targets need (LLVM's names: 'avx2',
    'fma', 'avx512f', ...; runtime/abi.CPU_BITS), as the C runtime reads them (cpuid and
    the OS's register support, runtime/host.c): what the decider's target choice and
    every check that code can run here read. ``llvm_host_features`` is LLVM's view."""
    global _host_features
    if _host_features is None:
        from sdfc.runtime.library import Runtime

        _host_features = Runtime.load().host_cpu()
    return _host_features


def llvm_host_features() -> frozenset:
    """Every feature LLVM's get_host_cpu_features reports on this host."""
    initialize()
    try:
        feats = llvm.get_host_cpu_features()
    except RuntimeError:  # LLVM cannot tell on this host
        feats = {}
    return frozenset(name for name, on in feats.items() if on)


def host_has(target: str, features=None) -> bool:
    """Whether a host with ``features`` (default: this one) runs ``target``'s code."""
    need = TARGET_FEATURES.get(target)
    if need is None:
        return False
    have = host_features() if features is None else features
    return all(f in have for f in need)


def resolve_target(target: str, *, runnable: bool = False) -> str:
    """'native' picks the widest target this host runs. ``runnable``: the code is about
    to run here, so a named target this CPU lacks is an error rather than a SIGILL.
    ('auto' is the decider's to resolve: compiler/pipeline.plan_for.)"""
    if target == "native":
        return "avx512" if host_has("avx512") else "avx2"
    if target not in TARGETS:
        raise SdfcError(f"unknown target '{target}' (expected {', '.join(TARGET_CHOICES)})")
    if runnable and not host_has(target):
        raise SdfcError(f"this CPU cannot run --target {target}; use --target native "
                        f"(or print it with 'sdfc asm', which runs nothing)")
    return target


def target_machine(target: str, *, jit: bool = True, reloc: str = "default"):
    """``jit=True``: for MCJIT in this process. ``jit=False, reloc='pic'``: position-
    independent code for an object file linked into a shared library or executable."""
    initialize()
    cpu, features = TARGETS[target]
    triple = llvm.get_process_triple()
    return llvm.Target.from_triple(triple).create_target_machine(
        cpu=cpu, features=features, opt=3, reloc=reloc,
        codemodel="jitdefault" if jit else "default", jit=jit,
    )


def aot_target_machine(target: str):
    return target_machine(target, jit=False, reloc="pic")


def parse_and_verify(ir_text: str, tm=None):
    initialize()
    mod = llvm.parse_assembly(ir_text)
    if tm is not None:
        mod.triple = tm.triple
        mod.data_layout = str(tm.target_data)
    mod.verify()
    return mod


def optimize(mod, tm) -> None:
    pto = llvm.create_pipeline_tuning_options(speed_level=2)
    pto.loop_vectorization = False  # kernels are vectorized by construction
    pto.slp_vectorization = False
    pb = llvm.create_pass_builder(tm, pto)
    pm = llvm.create_new_module_pass_manager()
    for name in FUNCTION_PASSES:
        getattr(pm, f"add_{name}_pass")()
    pm.run(mod, pb)


def check_externals(mod, allowed: Iterable[str] = ()) -> None:
    """Every declared non-intrinsic symbol must resolve in this process (or be allowed)."""
    allowed = set(allowed)
    missing = []
    for fn in mod.functions:
        if fn.is_declaration and not fn.name.startswith("llvm.") and fn.name not in allowed:
            if not llvm.address_of_symbol(fn.name):
                missing.append(fn.name)
    if missing:
        raise SdfcError(f"generated code needs unresolved symbols: {', '.join(sorted(missing))}")


@dataclass(eq=False)  # a record: never compared
class Compiled:
    """An optimized module and its machine code as an object file."""

    object_code: bytes
    optimized_ir: str
    timings: Dict[str, float] = field(default_factory=dict)


def compile_object(ir_text: str, tm, *, keep_ir: bool = True, externals: Iterable[str] = ()) -> Compiled:
    """Parse, verify, optimize and emit an object file for ``tm``. ``externals``: symbols
    the object may leave for the linker (the ahead-of-time entry point calls sdfc_render)."""
    t0 = time.perf_counter()
    mod = parse_and_verify(ir_text, tm)
    t1 = time.perf_counter()
    optimize(mod, tm)
    t2 = time.perf_counter()
    check_externals(mod, allowed=externals)
    obj = tm.emit_object(mod)
    t3 = time.perf_counter()
    return Compiled(obj, str(mod) if keep_ir else "", {"verify": t1 - t0, "optimize": t2 - t1, "codegen": t3 - t2})


@dataclass(eq=False)  # a record: never compared
class Jitted:
    """Function addresses of one compiled scene; owns the engine behind them."""

    engine: object
    addresses: Dict[str, int]
    optimized_ir: str  # empty unless asked for (jit_compile); never kept by the cache
    timings: Dict[str, float] = field(default_factory=dict)
    loader: str = "native"  # who loaded the object: the C runtime ("native") or "mcjit"

    def address(self, name: str) -> int:
        return self.addresses.get(name, 0)


def load_object(object_code: bytes, target: str, symbols) -> Jitted:
    """An object file from ``compile_object`` (or the cache) -> callable addresses, by
    the C runtime's loader; by MCJIT if that refuses the object (``Jitted.loader`` says
    which)."""
    from sdfc.runtime.library import ObjectLoadError, Runtime

    t0 = time.perf_counter()
    try:
        loaded = Runtime.load().load_object(object_code, list(symbols))
    except ObjectLoadError:
        return load_object_mcjit(object_code, target, symbols)
    missing = [s for s, a in loaded.addresses.items() if not a]
    if missing:
        raise SdfcError(f"compiled scene lacks kernels: {', '.join(missing)}")
    return Jitted(loaded, loaded.addresses, "", {"load": time.perf_counter() - t0}, loader="native")


def load_object_mcjit(object_code: bytes, target: str, symbols) -> Jitted:
    """``load_object`` by MCJIT: given an empty module and an object cache that answers
    with these bytes, it links the object instead of compiling anything."""
    t0 = time.perf_counter()
    tm = target_machine(target)
    stub = llvm.parse_assembly("")
    stub.triple = tm.triple
    engine = llvm.create_mcjit_compiler(stub, tm)
    engine.set_object_cache(lambda _module, _buffer: None, lambda _module: object_code)
    engine.finalize_object()
    addresses = {s: engine.get_function_address(s) for s in symbols}
    missing = [s for s, a in addresses.items() if not a]
    if missing:
        raise SdfcError(f"compiled scene lacks kernels: {', '.join(missing)}")
    return Jitted(engine, addresses, "", {"load": time.perf_counter() - t0}, loader="mcjit")


def jit_compile(ir_text: str, target: str, symbols) -> Jitted:
    compiled = compile_object(ir_text, target_machine(target))
    jitted = load_object(compiled.object_code, target, symbols)
    jitted.optimized_ir = compiled.optimized_ir
    jitted.timings = {**compiled.timings, **jitted.timings}
    return jitted
