"""Compile time of the paper's massive scene (91 objects): cold, and from the kernel cache.

Two builds: from object tables (compiler/tables.py: the decider's plan for this scene
in frames up to plan.TABLES_MAX_SAMPLES, and ``--tables on``) and inlined (its plan at
the scene's own 640x480, where the faster render outweighs the compile; see
bench/results/tables.md). Bars (this machine class): a cold compile (no cache) of the
table build under 150 ms, a cache hit under 15 ms, both the median of --runs in one
warm process (imports done, LLVM initialized; the first compile of the process is
printed apart). On a loaded machine the process's
CPU time, printed beside, is the closer estimate of the quiet wall time. Prints the stage breakdown of the
cold compile, the two ways of loading a cached object into MCJIT, and with
--pipelines the middle end's cost against render speed. Exit status 1 when over a bar.

    python bench/compile.py [--scene massive_scene] [--runs 7] [--pipelines]
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time

from common import SEED, machine

COLD_BAR, HIT_BAR = 0.150, 0.015


def _median_ms(xs):
    return statistics.median(xs) * 1e3


def time_cold(scene, plan, runs):
    """(wall seconds, CPU seconds, stage -> wall seconds) of compiles that skip the cache."""
    from sdfc.compiler import pipeline

    totals, cpu, stages = [], [], {}
    for _ in range(runs):
        t0, c0 = time.perf_counter(), time.process_time()
        cs = pipeline.compile_scene(scene, plan, use_cache=False)
        totals.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        for k, v in cs.timings.items():
            stages.setdefault(k, []).append(v)
    return totals, cpu, stages


def time_hits(scene, plan, runs):
    from sdfc.compiler import pipeline

    pipeline.compile_scene(scene, plan)  # fills the cache
    totals, cpu = [], []
    for _ in range(runs):
        t0, c0 = time.perf_counter(), time.process_time()
        cs = pipeline.compile_scene(scene, plan)
        totals.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        assert cs.cache_hit
    return totals, cpu


def time_loaders(scene, plan, runs):
    """MCJIT over an empty module with an object cache (what jit.load_object does)
    against ExecutionEngine.add_object_file."""
    import llvmlite.binding as llvm

    from sdfc.compiler import pipeline, codegen, jit

    tm = jit.target_machine(plan.target)
    obj = jit.compile_object(pipeline.build_ir(scene, plan, tm=tm).text, tm, keep_ir=False).object_code
    symbols = codegen.kernel_symbols(plan)

    def via_add_object_file():
        tm2 = jit.target_machine(plan.target)
        stub = llvm.parse_assembly("")
        engine = llvm.create_mcjit_compiler(stub, tm2)
        engine.add_object_file(llvm.ObjectFileRef.from_data(obj))
        engine.finalize_object()
        assert all(engine.get_function_address(s) for s in symbols)
        return engine

    def via_object_cache():
        return jit.load_object(obj, plan.target, symbols)

    out = {}
    keep = []
    for fn in (via_object_cache, via_add_object_file) * 2:
        ts = []
        for _ in range(runs):
            t0 = time.perf_counter()
            keep.append(fn())
            ts.append(time.perf_counter() - t0)
        out.setdefault(fn.__name__, []).extend(ts)
    return out, len(obj)


def compare_pipelines(scene, plan, runs):
    """O3 against the lean pipeline: optimize + codegen time, render time, same image?"""
    import llvmlite.binding as llvm
    import numpy as np

    from sdfc.compiler import pipeline, codegen, jit
    from sdfc.compiler.frame import frame_spec
    from sdfc.runtime.library import Runtime

    def o3(mod, tm):
        pto = llvm.create_pipeline_tuning_options(speed_level=3)
        pto.loop_vectorization = False
        pto.slp_vectorization = True
        pb = llvm.create_pass_builder(tm, pto)
        pb.getModulePassManager().run(mod, pb)

    small = scene.with_settings(width=320, height=240)
    rt = Runtime.load()
    tm = jit.target_machine(plan.target)
    text = pipeline.build_ir(small, plan, tm=tm).text
    symbols = codegen.kernel_symbols(plan)
    images = {}
    for name, opt in (("lean (jit.FUNCTION_PASSES)", jit.optimize), ("O3", o3)):
        t_opt, t_cg = [], []
        for _ in range(max(2, runs // 2)):
            mod = jit.parse_and_verify(text, tm)
            t0 = time.perf_counter()
            opt(mod, tm)
            t1 = time.perf_counter()
            obj = tm.emit_object(mod)
            t_opt.append(t1 - t0)
            t_cg.append(time.perf_counter() - t1)
        cs = pipeline.CompiledScene(small, plan, jit.load_object(obj, plan.target, symbols), text)
        spec = frame_spec(cs, 320, 240)
        renders = []
        for _ in range(runs):
            t0 = time.perf_counter()
            images[name] = rt.render(spec, threads=1).rgb
            renders.append(time.perf_counter() - t0)
        print(f"  {name:28s} optimize {_median_ms(t_opt):7.1f} ms  codegen {_median_ms(t_cg):7.1f} ms  "
              f"render 320x240 1 thread {_median_ms(renders):8.1f} ms")
    a, b = images.values()
    diff = (a != b).any(axis=2)
    print(f"  images: {'identical' if not diff.any() else f'{int(diff.sum())} of {diff.size} pixels differ, max {float(np.abs(a - b).max()):.3g}'}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="massive_scene")
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--target", default="avx2")
    ap.add_argument("--pipelines", action="store_true", help="also compare O3 with the lean pipeline")
    args = ap.parse_args()

    os.environ["SDFC_CACHE_DIR"] = tempfile.mkdtemp(prefix="sdfc-bench-cache-")
    import llvmlite
    import llvmlite.binding as llvm

    from sdfc.compiler import pipeline, jit
    from sdfc.language import load

    path = SEED / "scenes" / f"{args.scene}.json"
    scene = load(path)
    plans = {"tables": pipeline.resolve_plan(pipeline.plan_for(scene, target=args.target, tables=True), runnable=True),
             "inlined": pipeline.resolve_plan(pipeline.plan_for(scene, target=args.target, tables=False), runnable=True)}
    plan = plans["tables"]
    print(f"machine: {machine()}, load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"llvmlite {llvmlite.__version__}, LLVM {'.'.join(map(str, llvm.llvm_version_info))}, "
          f"Python {sys.version.split()[0]}")
    print(f"scene: {path.name}, {len(scene.objects)} objects")

    jit.initialize()
    for name, p in plans.items():
        t0 = time.perf_counter()
        pipeline.compile_scene(scene, p, use_cache=False)
        first = time.perf_counter() - t0
        c, c_cpu, st = time_cold(scene, p, args.runs)
        if name == "tables":
            cold, cold_cpu, stages = c, c_cpu, st
        bar = f"  bar {COLD_BAR * 1e3:.0f} ms" if name == "tables" else ""
        print(f"cold compile, {name} ({p.key()})")
        print(f"  median {_median_ms(c):7.1f} ms  (CPU {_median_ms(c_cpu):.1f}, min {min(c) * 1e3:.1f}, "
              f"first in process {first * 1e3:.1f}){bar}")
        for k in ("ir", "verify", "optimize", "codegen", "load"):
            if k in st:
                print(f"    {k:10s} {_median_ms(st[k]):7.1f} ms")
    hits, hits_cpu = time_hits(scene, plan, args.runs)
    print(f"cache hit     median {_median_ms(hits):7.1f} ms  (CPU {_median_ms(hits_cpu):.1f}, min {min(hits) * 1e3:.1f})"
          f"  bar {HIT_BAR * 1e3:.0f} ms")
    loaders, size = time_loaders(scene, plan, args.runs)
    print(f"loading the cached object ({size / 1024:.0f} KiB) into MCJIT:")
    for name, ts in loaders.items():
        print(f"  {name:22s} median {_median_ms(ts):6.2f} ms")
    if args.pipelines:
        print("middle end:")
        compare_pipelines(scene, plans["inlined"], args.runs)
    ok = statistics.median(cold) < COLD_BAR and statistics.median(hits) < HIT_BAR
    print("PASS" if ok else "FAIL: over a bar")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
