"""Scene + plan -> a loaded, callable compiled scene (IR build, optimize, machine code).

The single place that strings the compiler's passes together, so the CLI, the Python
API, benches and tests all compile the same way and report the same stage timings:

    IR build (codegen) -> verify -> optimize -> codegen (object file) -> load (MCJIT)

with the kernel cache (compiler/cache.py) in front: a hit skips straight to the load,
with the very bytes a miss would have produced. Timings are seconds under the keys
``ir``, ``verify``, ``optimize``, ``codegen``, ``cache`` (key, lookup, store) and ``load``;
the stages a hit skips are absent.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Dict, Optional

from sdfc.language.model import Scene

from . import cache, codegen, jit
from .plan import Plan


@dataclass
class CompiledScene:
    scene: Scene
    plan: Plan
    jitted: jit.Jitted
    raw_ir: str  # empty when the kernels came from the cache
    timings: Dict[str, float] = field(default_factory=dict)
    cache_hit: bool = False

    def address(self, name: str) -> int:
        return self.jitted.address(name)


@dataclass
class IrBuild:
    plan: Plan  # with the target resolved
    text: str
    seconds: float
    source_map: Optional[object] = None  # compiler.source_map.SourceMap when asked for


def plan_for(scene: Scene, *, mode: Optional[str] = None, target: Optional[str] = None,
             specialize: bool = True, stats: bool = False, **fields) -> Plan:
    """The plan ``sdfc render`` compiles (sdfc.api.render_scene), so that ``sdfc ir``,
    ``asm`` and ``compile`` show and build the very kernels a render runs."""
    from .decider import plan_layout

    s = scene.settings
    plan = plan_layout(scene, s.width, s.height, layout=mode, target=target, **fields)
    return plan.with_(stats=stats, specialize=specialize, precision=s.precision)


def resolve_plan(plan: Plan, *, runnable: bool) -> Plan:
    return plan.with_(target=jit.resolve_target(plan.target, runnable=runnable))


def build_ir(scene: Scene, plan: Plan, *, tm=None, with_source_map: bool = False, extra=None) -> IrBuild:
    """The scene's kernels as LLVM IR text. ``tm``: set its triple and data layout;
    ``with_source_map``: debug locations naming each instruction's scene object;
    ``extra(module)``: adds more to the module before it is printed (the AOT entry point)."""
    t0 = time.perf_counter()
    module = codegen.build_module(scene, plan, tm.triple if tm else "", str(tm.target_data) if tm else "")
    if extra is not None:
        extra(module)
    smap = None
    if with_source_map:
        from .scene_sdf import ir_name, prepare_objects
        from .source_map import annotate

        smap = annotate(module, [ir_name(o.label) for o in prepare_objects(scene)])
    text = str(module)
    tables = getattr(module, "sdfc_tables", None)
    if tables:
        text = tables.comments() + text
    return IrBuild(plan, text, time.perf_counter() - t0, smap)


def compile_scene(scene: Scene, plan: Plan, *, use_cache: Optional[bool] = None) -> CompiledScene:
    """``use_cache``: None follows ``cache.enabled()`` (on unless ``--no-cache`` or
    ``SDFC_NO_CACHE=1``)."""
    plan = resolve_plan(plan, runnable=True)
    target = plan.target
    symbols = codegen.kernel_symbols(plan)
    use_cache = cache.enabled() if use_cache is None else use_cache
    timings: Dict[str, float] = {}
    store = key = None
    if use_cache:
        t0 = time.perf_counter()
        store = cache.KernelCache()
        key = cache.kernel_key(scene, plan, jit.TARGETS[target])
        found = store.load(key)
        timings["cache"] = time.perf_counter() - t0
        if found.object_code is not None:
            jitted = jit.load_object(found.object_code, target, symbols)
            timings.update(jitted.timings)
            return CompiledScene(scene, plan, jitted, "", timings, cache_hit=True)

    tm = jit.target_machine(target)
    ir = build_ir(scene, plan, tm=tm)
    timings["ir"] = ir.seconds
    compiled = jit.compile_object(ir.text, tm, keep_ir=False)
    timings.update(compiled.timings)
    if store is not None:
        t0 = time.perf_counter()
        store.store(key, compiled.object_code, {"scene": scene.source, "target": target, "plan": plan.key()})
        timings["cache"] += time.perf_counter() - t0
    jitted = jit.load_object(compiled.object_code, target, symbols)
    timings.update(jitted.timings)
    return CompiledScene(scene, plan, jitted, ir.text, timings)
