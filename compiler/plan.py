"""The schedule of a render, apart from the scene: a plain value to print, compare, override.

Halide's split: the scene says what is rendered, the ``Plan`` says how (layout, vector
width, target, precision, thresholds, tile size, counters). The decider makes one;
``--mode``/``--target``/... override fields of it.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Tuple

from sdfc.language.shapes import SHAPES
from sdfc.runtime.abi import DEFAULT_TILE

from .effects import Effects

#: The decider turns on Plan.tables from this many objects in kinds big enough for a
#: table, in frames of at most TABLES_MAX_SAMPLES camera samples (compiler/decider.py
#: says why).
TABLES_MIN_OBJECTS = 48
#: Primitives of one kind from which they go to a table (compiler/tables.py), and the
#: kinds that can: planes and CSG stay code. Here, so the decider and the kernel cache
#: key need no code generator.
TABLE_MIN = 8
TABLE_KINDS = tuple(k for k, shape in SHAPES.items() if shape.tableable)

#: Instruction sets a plan can target. On the command line and in the API there are two
#: more spellings, resolved by the pipeline: 'auto' (the default: the decider picks for
#: this host, compiler/decider.py choose_target) and 'native' (the widest this host has).
TARGETS = ("avx2", "avx512")
TARGET_CHOICES = ("auto", *TARGETS, "native")
#: The target every host sdfc supports runs, and so the one for code that may run on
#: another host (ahead-of-time builds, Dask workers) unless a target is named.
BASELINE_TARGET = "avx2"
#: The host CPU features (LLVM's names, as llvmlite's get_host_cpu_features reports
#: them) a target's code needs; compiler/jit.py checks a host against them.
TARGET_FEATURES = {
    "avx2": ("avx2", "fma"),
    "avx512": ("avx2", "fma", "avx512f", "avx512vl", "avx512bw", "avx512dq"),
}
#: How the layout is chosen: the decider's static rules, or the autotuner's measurement.
DECIDE_MODES = ("static", "measure")
TABLES_MAX_SAMPLES = 640 * 480 * 4 // 2
#: From this many table-able objects tables are on at any frame size: inlined, each
#: object is code in the march loop, identify, normal kernel and, outside the ray and
#: scalar layouts, the shadow kernel (~16 ms of compile apiece, 16 s at 10^3), while the
#: tables' walk goes over the bounding hierarchy nearest child first, so its render
#: cost grows like the depth of the tree, not like n (bench/results/scale.md).
TABLES_ALWAYS_OBJECTS = 1000
#: Up to this many objects mirror and shadow rays skip their own convex object by
#: default (compiler/decider.choose_skip_origin says why).
SKIP_ORIGIN_MAX_OBJECTS = 64


#: Over-relaxation factors a plan takes (Plan.relax), besides 0 (off): from 2 on a
#: relaxed step could pass a surface that its failed-step fall-back cannot undo.
RELAX_RANGE = (1.0, 1.95)


@dataclass(frozen=True)
class Plan:
    layout: str = "ray"  # a name of compiler/layouts.py
    width: int = 8
    target: str = BASELINE_TARGET
    precision: str = "f32"
    mixed_threshold: int = 2  # mixed: hand over to object layout at <= this many live lanes
    object_min: int = 5  # object layout: vectorize a kind from this many objects
    tile: int = DEFAULT_TILE  # a frame input: no kernel reads it
    tables: bool = False  # big groups of like objects as loops over constant tables (compiler/tables.py)
    stats: bool = False
    specialize: bool = True
    # cone-marched starts for primary rays (layouts with a cone kernel: ray). Off by
    # default: hits move within the hit threshold, so the layouts' bit-for-bit agreement
    # (tests/compiler) would no longer hold for the ray layout; --cone on
    cone: bool = False
    # mirror and shadow rays leave the object they are cast from out of their distance
    # when it is convex (every layout, code and table rows alike; compiler/march.py). A
    # ray leaving a convex solid outwards never meets it again, so no hit changes beyond
    # the hit threshold (bench/results/skip_origin.md); --skip-origin off
    skip_origin: bool = True
    # march and hard-shadow kernels leave out, per ray, the objects whose bound its
    # segment o + [0, tmax] d cannot reach (compiler/segments.py); hits move within the
    # hit threshold; --segments off
    segments: bool = False
    # over-relaxed sphere tracing (compiler/march.py, Keinert et al. 2014): march and
    # hard-shadow steps of relax x d while consecutive unbounding spheres overlap, plain
    # steps after the first pair that does not; hits move within the hit threshold.
    # 0: off; --relax
    relax: float = 0.0
    # with segment culling, a plane's value at a march point is made the exact distance
    # along the ray to it (value / -(n . d), +inf where the ray runs away: it is linear
    # along the ray), so a ray reaches a plane in one step instead of sphere tracing down
    # to it geometrically (compiler/segments.py); hits move within the hit threshold;
    # off with relax (its overlap test reads unbounding spheres); --plane-steps off
    plane_steps: bool = False
    effects: Effects = None  # type: ignore[assignment]
    reasons: Tuple[str, ...] = field(default=(), compare=False)

    def with_(self, **changes) -> "Plan":
        return replace(self, **changes)

    def key(self) -> str:
        """Everything about the plan that changes generated code."""
        return (f"{self.layout}/w{self.width}/{self.target}/{self.precision}/m{self.mixed_threshold}"
                f"/o{self.object_min}/s{int(self.stats)}/x{int(self.specialize)}"
                + ("/t1" if self.tables else "") + ("/c1" if self.cone else "")
                + ("" if self.skip_origin else "/so0") + ("/sg1" if self.segments else "")
                + ("/ps1" if self.plane_steps else "")
                + (f"/r{self.relax:g}" if self.relax > 1.0 else ""))
