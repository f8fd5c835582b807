"""The vectorization layouts, registered once: what each is, and the module that emits it.

A layout decides how rays and objects map to the lanes of a vector (the paper's ray,
object and mixed layouts, and a scalar baseline). Every layout module has the same two
entry points with one signature,

    emit_march_kernel(module, source, cfg, plan, *, shadow) -> sdfc_march / sdfc_shadow
                      (..., shadow=False, shadow_cfg=) -> both, one body (``merges_shadow``)
    emit_eval_kernel(module, source, cfg, plan)             -> sdfc_eval (tests)

over an object source (compiler/sources.py) and a march config (compiler/march.py).
The CLI's ``--mode`` choices, the decider's candidates, ``sdfc plan``'s description and
the ``--stats`` report are all read from ``LAYOUTS``; a new layout is a module and one
entry here. Emitter modules are imported on first use, so reading the registry (the CLI
building its parser, ``sdfc plan``, a cache-hit render's plan and key) costs no llvmlite
import; what a layout's kernels can do (cone starts, skipping a ray's own object,
segment culling) is therefore said here, not asked of its module.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Callable, Tuple


@dataclass(frozen=True)
class Layout:
    name: str
    module: str  # compiler module holding emit_march_kernel / emit_eval_kernel
    describe: Callable[[object], str]  # plan -> what the layout does, for `sdfc plan`
    packets: bool  # rays share a vector: the lane histogram and low-utilization flags mean something
    measured: bool  # a candidate when the decider measures (scalar is the baseline, never the fastest)
    eval_widths: Tuple[int, ...]  # vector widths its distance code is tested at
    fixed_width: int = 0  # the plan's width is this, whatever the precision (scalar: 1)
    object_packs: bool = False  # packs objects of a kind into the lanes (Plan.object_min applies)
    handover: bool = False  # packets hand their last rays over (Plan.mixed_threshold applies)
    cone: bool = False  # has emit_cone_kernel: cone-marched primary starts (Plan.cone)
    skips_origin: bool = True  # mirror and shadow rays skip their own convex object (Plan.skip_origin)
    segments: bool = True  # rays leave out what their segment cannot reach (Plan.segments)
    #: one body serves as sdfc_march and sdfc_shadow where their configs allow it
    #: (compiler/march.py ``mergeable``): the march loop and scene distance compiled once
    merges_shadow: bool = False

    def emitter(self):
        return importlib.import_module(f"sdfc.compiler.{self.module}")


LAYOUTS = {layout.name: layout for layout in (
    Layout("scalar", "emit_scalar", lambda plan: "one ray, one object at a time",
           packets=False, measured=False, eval_widths=(1,), fixed_width=1, merges_shadow=True),
    Layout("object", "emit_object", lambda plan: "one ray, objects of a kind in the lanes",
           packets=False, measured=True, eval_widths=(4, 8, 16), object_packs=True),
    Layout("ray", "emit_ray", lambda plan: f"{plan.width} rays per packet",
           packets=True, measured=True, eval_widths=(8, 16), cone=True, merges_shadow=True),
    Layout("mixed", "emit_mixed", lambda plan: f"packets of {plan.width} rays, the last <= "
           f"{plan.mixed_threshold} live rays of a packet continue one at a time in object layout",
           packets=True, measured=True, eval_widths=(), object_packs=True, handover=True),
)}

NAMES = tuple(LAYOUTS)
MEASURED = tuple(name for name, layout in LAYOUTS.items() if layout.measured)


def get(name: str) -> Layout:
    layout = LAYOUTS.get(name)
    if layout is None:
        from sdfc.language.errors import SdfcError

        raise SdfcError(f"layout '{name}' is not available (have: {', '.join(NAMES)})")
    return layout
