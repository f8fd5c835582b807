"""The compiler's passes, in order, in one place: scene -> plan -> IR -> machine code -> kernels.

Every way in (the Python API, each CLI command, ahead-of-time compilation, the benches
and the tests) goes through these functions, so they all plan, build and optimize the
same way and report the same stage timings (``Timings``: seconds by stage name, only
for the stages that ran):

    plan_for      scene + overrides -> Plan               decider (or the autotuner)   plan
    build_ir      scene + Plan -> KernelInputs -> IR text  codegen over layouts/sources ir
    optimize      IR text -> verified, optimized module    jit                          verify, optimize
    emit          module -> object file (or assembly)      jit                          codegen
    compile_scene all of it behind the kernel cache        cache (key: KernelInputs)    cache, load

A cache hit skips from the key straight to the load, with the very bytes a miss would
have produced. ``time_layouts`` (the autotuner's measurement) compiles and renders
through the same functions.
"""
from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Dict, Optional

from sdfc.language.errors import SdfcError
from sdfc.language.gcpause import paused_gc
from sdfc.language.model import Scene

from . import cache, codegen, decider, jit
from .plan import DECIDE_MODES, Plan


class Timings(dict):
    """Seconds per stage (``--timings`` prints them in pipeline order)."""

    @contextmanager
    def stage(self, name: str):
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self[name] = self.get(name, 0.0) + time.perf_counter() - t0


# -- plan -------------------------------------------------------------------------------

@paused_gc()  # big scenes: many small acyclic objects (language/gcpause.py)
def plan_for(scene: Scene, *, mode: Optional[str] = None, target: Optional[str] = None,
             decide: str = "static", specialize: bool = True, stats: bool = False,
             width: int = 0, height: int = 0, portable: bool = False, **fields) -> Plan:
    """The plan ``sdfc render`` compiles, and so ``sdfc plan``, ``ir``, ``asm`` and
    ``compile`` show and build: the decider's (or, with ``decide='measure'``, the
    autotuner's layout), overridden by ``mode`` (a layout name), ``target`` ('native'
    resolved to this host's widest; None or 'auto': the decider's choice for this
    host's CPU features) and any other Plan field. ``portable``: the code may run on
    another host (ahead of time, on Dask workers), so 'auto' is the baseline target.
    ``width``/``height``: the frame the plan is for (default: the scene's own size)."""
    if decide not in DECIDE_MODES:
        raise SdfcError(f"--decide must be one of {', '.join(DECIDE_MODES)}, got '{decide}'")
    s = scene.settings
    width, height = width or s.width, height or s.height
    target = jit.resolve_target(target) if target not in (None, "auto") else None
    host = None if portable or target is not None else jit.host_features()
    overrides = dict(fields, layout=mode, target=target)
    measured = None
    if decide == "measure" and mode is None:
        probe = decider.plan_layout(scene, width, height, host=host, **overrides)
        probe = probe.with_(specialize=specialize, width=fields.get("width")
                            or decider.vector_width(s.precision, probe.target))
        from . import autotune

        measured = autotune.measured_layout(scene, width, height, probe, lambda *a: time_layouts(*a))
    plan = decider.plan_layout(scene, width, height, measured=measured, host=host, **overrides)
    plan = plan.with_(stats=stats, specialize=specialize, precision=s.precision)
    return animated_plan(scene, plan, mode)


#: Layouts whose kernels read per-frame parameters (compiler/params.py).
PARAM_LAYOUTS = ("ray", "scalar")


def animated_plan(scene: Scene, plan: Plan, mode: Optional[str] = None) -> Plan:
    """An animated scene whose kernel constants vary reads them per frame: from the ray
    or scalar layout's inlined code (not from object tables or object packs)."""
    anim = scene.animation
    if anim is None or not anim.kernels_vary:
        return plan
    if plan.layout not in PARAM_LAYOUTS:
        if mode is not None:
            raise SdfcError(f"--mode {mode}: this scene varies over time, and only the "
                            f"{' and '.join(PARAM_LAYOUTS)} layouts read per-frame parameters")
        plan = plan.with_(layout="ray", width=decider.vector_width(plan.precision, plan.target),
                          reasons=(f"layout ray: the scene varies over time, and the ray layout reads "
                                   f"per-frame parameters (the decider's choice was {plan.layout})",)
                          + plan.reasons[1:])
    if plan.tables:
        plan = plan.with_(tables=False, reasons=plan.reasons + (
            "tables: off, the scene varies over time and its objects are inline code reading per-frame parameters",))
    return plan


def resolve_plan(plan: Plan, *, runnable: bool) -> Plan:
    """``runnable``: the code is about to run here, so a target this CPU lacks is an error."""
    return plan.with_(target=jit.resolve_target(plan.target, runnable=runnable))


# -- IR -----------------------------------------------------------------------------------

@dataclass(eq=False)  # a record: never compared
class IrBuild:
    plan: Plan  # with the target resolved
    inputs: codegen.KernelInputs
    text: str  # the module, what is compiled (without ``comments``)
    seconds: float
    source_map: Optional[object] = None  # compiler.source_map.SourceMap when asked for
    source: Optional[object] = None  # the kernels' object source (compiler/sources.py)
    params: Optional[object] = None  # compiler.params.ParamLayout of an animated build

    @property
    def comments(self) -> str:
        """Leading comment lines for readers of ``sdfc ir``/``asm``: table rows -> objects,
        per-frame parameter slots. Made on demand: a compile never reads them, and a
        line per table row is 0.2 s and 5 MB of text for LLVM to skip at 10^5 objects."""
        return (self.source.comments() if self.source is not None else "") + codegen.param_comments(self.params)


@paused_gc()  # big scenes: many small acyclic objects (language/gcpause.py)
def build_ir(scene: Scene, plan: Plan, *, tm=None, with_source_map: bool = False, extra=None,
             inputs=None) -> IrBuild:
    """The scene's kernels as LLVM IR text. ``tm``: set its triple and data layout;
    ``with_source_map``: debug locations naming each instruction's scene object;
    ``extra(module)``: adds more to the module before it is printed (the AOT entry point);
    ``inputs``: ``codegen.kernel_inputs(scene, plan)``, when the caller has them."""
    t0 = time.perf_counter()
    inputs = codegen.kernel_inputs(scene, plan) if inputs is None else inputs
    built = codegen.build_module(inputs, tm.triple if tm else "", str(tm.target_data) if tm else "")
    if extra is not None:
        extra(built.module)
    smap = None
    if with_source_map:
        from .objects import ir_name
        from .source_map import annotate

        smap = annotate(built.module, [ir_name(o.label) for o in inputs.objects])
    return IrBuild(plan, inputs, built.text(), time.perf_counter() - t0, smap, built.source, built.params)


def optimize(ir_text: str, tm, timings: Timings):
    """The verified, optimized module (what ``sdfc ir --stage opt`` prints and what every
    build turns into machine code)."""
    with timings.stage("verify"):
        mod = jit.parse_and_verify(ir_text, tm)
    with timings.stage("optimize"):
        jit.optimize(mod, tm)
    return mod


def assembly(irb: IrBuild, tm, timings: Timings) -> str:
    """The optimized kernels' assembly, each object's code marked (compiler/source_map.py)."""
    from . import source_map

    mod = optimize(irb.text, tm, timings)
    with timings.stage("codegen"):
        return source_map.comment_assembly(tm.emit_assembly(mod), irb.source_map)


# -- machine code --------------------------------------------------------------------------

@dataclass(eq=False)  # a record: never compared
class CompiledScene:
    scene: Scene
    plan: Plan
    jitted: jit.Jitted
    raw_ir: str  # empty when the kernels came from the cache
    timings: Dict[str, float] = field(default_factory=dict)
    cache_hit: bool = False
    params: Optional[object] = None  # compiler.params.ParamLayout of an animated build

    @property
    def animated(self) -> bool:
        return self.params is not None

    def address(self, name: str) -> int:
        return self.jitted.address(name)


#: A cold compile of inlined code costs about this much per object emitted as code (every
#: object is code in the march loop, identify, the shadow march where it is not the
#: march's own body, and the normal kernel; README "Big scenes").
SECONDS_PER_CODE_OBJECT = 0.016
#: A cold compile estimated above this many seconds is announced before it starts.
WARN_COMPILE_SECONDS = 10.0


def compile_estimate(inputs: codegen.KernelInputs) -> float:
    """Seconds a cold compile of ``inputs`` is expected to take (a coarse, stated rule:
    SECONDS_PER_CODE_OBJECT per object that is code rather than a table row)."""
    code = len(inputs.objects)
    if inputs.tables:
        from .plan import TABLE_KINDS, TABLE_MIN

        per_kind = inputs.objects.kind_counts()
        code -= sum(n for k, n in per_kind.items() if k in TABLE_KINDS and n >= TABLE_MIN)
    return SECONDS_PER_CODE_OBJECT * code


@paused_gc()  # big scenes: many small acyclic objects (language/gcpause.py)
def compile_scene(scene: Scene, plan: Plan, *, use_cache: Optional[bool] = None, warn=None) -> CompiledScene:
    """Kernels loaded and callable. ``use_cache``: None follows ``cache.enabled()`` (on
    unless ``--no-cache`` or ``SDFC_NO_CACHE=1``); the key is the build's KernelInputs.
    ``warn(message)``: told before a cold compile estimated past WARN_COMPILE_SECONDS
    starts (the work is the user's to stop: Ctrl-C, or --tables on)."""
    plan = resolve_plan(plan, runnable=True)
    target = plan.target
    inputs = codegen.kernel_inputs(scene, plan)
    symbols = codegen.kernel_symbols(inputs)
    layout = param_layout(inputs)
    use_cache = cache.enabled() if use_cache is None else use_cache
    timings = Timings()
    store = key = None
    if use_cache:
        with timings.stage("cache"):
            store = cache.KernelCache()
            key = cache.kernel_key(inputs, jit.TARGETS[target])
            found = store.load(key)
        if found.object_code is not None:
            jitted = jit.load_object(found.object_code, target, symbols)
            timings.update(jitted.timings)
            return CompiledScene(scene, plan, jitted, "", dict(timings), cache_hit=True, params=layout)

    estimate = compile_estimate(inputs)
    if warn is not None and estimate > WARN_COMPILE_SECONDS:
        warn(f"{len(inputs.objects):,} objects as inlined code: the compile will take about {estimate:.0f} s "
             f"(~{SECONDS_PER_CODE_OBJECT * 1e3:.0f} ms per object); --tables on makes big kinds table rows, "
             "which compile in well under a second")
    tm = jit.target_machine(target)
    irb = build_ir(scene, plan, tm=tm, inputs=inputs)
    timings["ir"] = irb.seconds
    compiled = jit.compile_object(irb.text, tm, keep_ir=False)
    timings.update(compiled.timings)
    if store is not None:
        with timings.stage("cache"):
            store.store(key, compiled.object_code, {"scene": scene.source, "target": target, "plan": plan.key()})
    jitted = jit.load_object(compiled.object_code, target, symbols)
    timings.update(jitted.timings)
    COMPILES[0] += 1
    return CompiledScene(scene, plan, jitted, irb.text, dict(timings), params=layout)


#: Kernel builds (IR to machine code) in this process; a cache hit is not one. The
#: animation tests count with it that a sequence compiles once.
COMPILES = [0]


def param_layout(inputs):
    from .params import layout_of

    return layout_of(inputs)


# -- measuring (the autotuner's timer) ------------------------------------------------------

def time_layouts(scene: Scene, plan: Plan, layout_names, runs: int) -> Dict[str, float]:
    """Seconds (CPU, single thread, best of ``runs``) to render ``scene`` at its own size in
    each layout, compile excluded; the layouts take turns so drift hits all alike."""
    from sdfc.runtime.library import Runtime

    from . import layouts
    from .frame import frame_spec

    rt = Runtime.load()
    s = scene.settings
    specs = {}
    for name in layout_names:
        fixed = layouts.get(name).fixed_width
        cs = compile_scene(scene, plan.with_(layout=name, width=fixed or plan.width))
        specs[name] = (cs, frame_spec(cs, s.width, s.height))
    best = {name: float("inf") for name in layout_names}
    for _ in range(runs):
        for name in layout_names:
            t0 = time.process_time()
            rt.render(specs[name][1], threads=1)
            best[name] = min(best[name], time.process_time() - t0)
    return best
