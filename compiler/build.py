"""Scene + plan -> a loaded, callable compiled scene (IR build, optimize, machine code).

The single place that strings the compiler's passes together, so the CLI, the Python
API, benches and tests all compile the same way and report the same stage timings.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Dict

from sdfc.language.model import Scene

from . import codegen, jit
from .plan import Plan


@dataclass
class CompiledScene:
    scene: Scene
    plan: Plan
    jitted: jit.Jitted
    raw_ir: str
    timings: Dict[str, float] = field(default_factory=dict)

    def address(self, name: str) -> int:
        return self.jitted.address(name)


def compile_scene(scene: Scene, plan: Plan) -> CompiledScene:
    target = jit.resolve_target(plan.target)
    plan = plan.with_(target=target)
    t0 = time.perf_counter()
    module = codegen.build_module(scene, plan)
    raw = str(module)
    t1 = time.perf_counter()
    jitted = jit.jit_compile(raw, target, codegen.kernel_symbols(plan))
    timings = {"ir": t1 - t0, **jitted.timings}
    return CompiledScene(scene, plan, jitted, raw, timings)
