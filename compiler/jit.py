"""LLVM IR text -> optimized machine code in this process, through llvmlite's MCJIT.

Guarantees: every module is round-tripped through the parser and verifier; the target
machine is made fresh per engine with the CPU name and features spelled out (never
"whatever the host is" by accident); every external symbol the optimized module still
declares resolves before a function address is handed out (MCJIT would otherwise
segfault at the first call); a ``Jitted`` keeps its engine alive as long as it lives.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Dict

import llvmlite.binding as llvm

from sdfc.language.errors import SdfcError

_initialized = False

# Baseline x86-64-v3 (Haswell-class: AVX2 + FMA) and x86-64-v4 (AVX-512 F/VL/BW/DQ/CD).
_V3 = "+sse,+sse2,+sse3,+ssse3,+sse4.1,+sse4.2,+popcnt,+avx,+avx2,+fma,+f16c,+bmi,+bmi2,+lzcnt,+movbe,+xsave"
TARGETS = {
    "avx2": ("x86-64-v3", _V3 + ",-avx512f"),
    "avx512": ("x86-64-v4", _V3 + ",+avx512f,+avx512vl,+avx512bw,+avx512dq,+avx512cd,+evex512"),
}


def initialize() -> None:
    global _initialized
    if not _initialized:
        llvm.initialize_native_target()
        llvm.initialize_native_asmprinter()
        llvm.initialize_native_asmparser()
        _initialized = True


def host_has(target: str) -> bool:
    initialize()
    feats = llvm.get_host_cpu_features()
    if target == "avx2":
        return bool(feats.get("avx2")) and bool(feats.get("fma"))
    if target == "avx512":
        return all(feats.get(f) for f in ("avx512f", "avx512vl", "avx512bw", "avx512dq"))
    return False


def resolve_target(target: str) -> str:
    """'native' picks the widest target this host runs; a named one must be runnable."""
    if target == "native":
        return "avx512" if host_has("avx512") else "avx2"
    if target not in TARGETS:
        raise SdfcError(f"unknown target '{target}' (expected avx2, avx512 or native)")
    return target


def target_machine(target: str, *, jit: bool = True, reloc: str = "default"):
    initialize()
    cpu, features = TARGETS[target]
    triple = llvm.get_process_triple()
    return llvm.Target.from_triple(triple).create_target_machine(
        cpu=cpu, features=features, opt=3, reloc=reloc,
        codemodel="jitdefault" if jit else "default", jit=jit,
    )


def parse_and_verify(ir_text: str):
    initialize()
    mod = llvm.parse_assembly(ir_text)
    mod.verify()
    return mod


def optimize(mod, tm) -> None:
    pto = llvm.create_pipeline_tuning_options(speed_level=3)
    pto.loop_vectorization = False  # kernels are vectorized by construction
    pto.slp_vectorization = True
    pb = llvm.create_pass_builder(tm, pto)
    pb.getModulePassManager().run(mod, pb)


@dataclass
class Jitted:
    """Function addresses of one compiled scene; owns the engine behind them."""

    engine: object
    addresses: Dict[str, int]
    optimized_ir: str
    timings: Dict[str, float] = field(default_factory=dict)

    def address(self, name: str) -> int:
        return self.addresses.get(name, 0)


def _check_externals(mod) -> None:
    missing = []
    for fn in mod.functions:
        if fn.is_declaration and not fn.name.startswith("llvm."):
            if not llvm.address_of_symbol(fn.name):
                missing.append(fn.name)
    if missing:
        raise SdfcError(f"generated code needs unresolved symbols: {', '.join(sorted(missing))}")


def jit_compile(ir_text: str, target: str, symbols) -> Jitted:
    timings = {}
    t0 = time.perf_counter()
    mod = parse_and_verify(ir_text)
    tm = target_machine(target)
    t1 = time.perf_counter()
    optimize(mod, tm)
    t2 = time.perf_counter()
    _check_externals(mod)
    engine = llvm.create_mcjit_compiler(mod, tm)
    engine.finalize_object()
    addresses = {s: engine.get_function_address(s) for s in symbols}
    t3 = time.perf_counter()
    timings.update(verify=t1 - t0, optimize=t2 - t1, codegen=t3 - t2)
    return Jitted(engine, addresses, str(mod), timings)
