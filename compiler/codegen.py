"""Kernel inputs -> one LLVM module holding the scene's kernels.

``KernelInputs`` is everything generated code depends on and nothing else: the prepared
objects (camera-relative, in kind order), the camera position, the march thresholds,
the normal scheme, the precision and the plan's code-shaping fields. ``build_module``
reads nothing but it, so the kernel cache keys on it (compiler/cache.py) and a change
to anything else (samples, image size, background, reflection depth, lights,
materials: frame inputs, compiler/frame.py) never recompiles.

Which layout emits the march and shadow kernels is the plan's (compiler/layouts.py);
the normal kernel is shared. Kernels the scene does not need (the shadow march when no
light casts shadows) are not emitted at all. The generic build (``specialize=False``)
emits every kernel and reads object constants from data (objects.Constants).
"""
from __future__ import annotations

from dataclasses import dataclass

from llvmlite import ir

from sdfc.language.model import Scene, Vec3

from . import emit_normal, layouts
from .march import KernelConfig
from .objects import prepare_objects
from .plan import Plan
from .sources import object_source
from .tables import TABLE_MIN


@dataclass(frozen=True)
class KernelInputs:
    """What the kernels of one build read: the kernel cache's key (see the module doc)."""

    name: str  # the module's name (the scene's source file)
    objects: tuple  # objects.KernelObject, in kind order
    camera: Vec3
    hit_epsilon: float
    shadow_epsilon: float
    max_steps: int
    normal_method: str
    normal_epsilon: float
    precision: str
    layout: str
    width: int
    target: str
    mixed_threshold: int
    object_min: int
    tables: bool
    table_min: int
    stats: bool
    specialize: bool
    shadows: bool  # a shadow kernel is emitted
    cone: bool = False  # a cone kernel is emitted (the plan asks and the layout has one)

    def plan(self) -> Plan:
        """The code-shaping part of the plan (what the layout emitters read)."""
        return Plan(layout=self.layout, width=self.width, target=self.target, precision=self.precision,
                    mixed_threshold=self.mixed_threshold, object_min=self.object_min, tables=self.tables,
                    stats=self.stats, specialize=self.specialize, cone=self.cone)


def kernel_inputs(scene: Scene, plan: Plan) -> KernelInputs:
    s = scene.settings
    return KernelInputs(
        name=scene.source, objects=prepare_objects(scene), camera=tuple(scene.camera.position),
        hit_epsilon=s.hit_epsilon, shadow_epsilon=s.shadow_epsilon, max_steps=s.max_steps,
        normal_method=s.normal_method, normal_epsilon=s.normal_epsilon, precision=plan.precision,
        layout=plan.layout, width=plan.width, target=plan.target, mixed_threshold=plan.mixed_threshold,
        object_min=plan.object_min, tables=plan.tables, table_min=TABLE_MIN, stats=plan.stats,
        specialize=plan.specialize, shadows=bool(plan.effects.shadows) or not plan.specialize,
        cone=has_cone(plan),
    )


def has_cone(plan: Plan) -> bool:
    """Whether a build of ``plan`` has a cone kernel: the plan asks, the layout has one."""
    return bool(plan.cone) and hasattr(layouts.get(plan.layout).emitter(), "emit_cone_kernel")


def kernel_symbols(inputs) -> list:
    """The kernels a build defines (``inputs``: KernelInputs, or a Plan with effects)."""
    shadows = inputs.shadows if isinstance(inputs, KernelInputs) else (
        bool(inputs.effects.shadows) or not inputs.specialize)
    cone = inputs.cone if isinstance(inputs, KernelInputs) else has_cone(inputs)
    return (["sdfc_march", "sdfc_normal"] + (["sdfc_shadow"] if shadows else [])
            + (["sdfc_cone"] if cone else []))


@dataclass
class Module:
    """A built module and the object source its kernels share."""

    module: ir.Module
    source: object  # compiler.sources.InlineSource or TableSource

    def text(self) -> str:
        """The IR, with the source's comment lines (table rows -> objects) on top."""
        return self.source.comments() + str(self.module)


def build_module(inputs: KernelInputs, triple: str = "", data_layout: str = "") -> Module:
    module = ir.Module(name=inputs.name)
    if triple:
        module.triple = triple
    if data_layout:
        module.data_layout = data_layout
    source = object_source(inputs.objects, inputs.camera, generic=not inputs.specialize, tables=inputs.tables,
                           min_group=inputs.table_min)
    plan = inputs.plan()
    emitter = layouts.get(inputs.layout).emitter()
    march_cfg = KernelConfig(inputs.hit_epsilon, inputs.max_steps, inputs.precision, inputs.stats)
    emitter.emit_march_kernel(module, source, march_cfg, plan, shadow=False)
    if inputs.shadows:
        shadow_cfg = KernelConfig(inputs.shadow_epsilon, inputs.max_steps, inputs.precision, inputs.stats)
        emitter.emit_march_kernel(module, source, shadow_cfg, plan, shadow=True)
    if inputs.cone:
        emitter.emit_cone_kernel(module, source, march_cfg, plan)
    emit_normal.emit_normal_kernel(module, source, inputs.normal_method, inputs.normal_epsilon, inputs.precision)
    return Module(module, source)
