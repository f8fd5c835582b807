"""Scene model + plan -> one LLVM module holding the scene's kernels.

Which layout module emits the march and shadow kernels is the plan's choice; the normal
kernel is shared. Kernels the plan's effects do not need (the shadow march when no light
casts shadows) are not emitted at all. The generic build (``Plan.specialize=False``)
emits every kernel and reads object constants from data (scene_sdf.keep_objects_as_data).
"""
from __future__ import annotations

from llvmlite import ir

from sdfc.language.model import Scene

from . import emit_mixed, emit_normal, emit_object, emit_ray, emit_scalar
from .emit_common import KernelConfig
from .plan import Plan
from .scene_sdf import keep_objects_as_data, prepare_objects
from .tables import SceneTables

# layout -> function(module, objects, cfg, plan, shadow=bool) emitting sdfc_march/sdfc_shadow
LAYOUT_EMITTERS = {
    "scalar": lambda module, objects, cfg, plan, shadow: emit_scalar.emit_march_kernel(
        module, objects, cfg, shadow=shadow),
    "object": lambda module, objects, cfg, plan, shadow: emit_object.emit_march_kernel(
        module, objects, cfg, plan.width, plan.object_min, shadow=shadow),
    "ray": lambda module, objects, cfg, plan, shadow: emit_ray.emit_march_kernel(
        module, objects, cfg, plan.width, shadow=shadow),
    "mixed": lambda module, objects, cfg, plan, shadow: emit_mixed.emit_march_kernel(
        module, objects, cfg, plan.width, plan.mixed_threshold, plan.object_min, shadow=shadow),
}


# layout -> function(module, objects, cfg, width) emitting the testing kernel sdfc_eval
EVAL_EMITTERS = {
    "ray": emit_ray.emit_eval_kernel,
    "scalar": lambda module, objects, cfg, width: emit_scalar.emit_eval_kernel(module, objects, cfg),
    # object_min 1: every kind is packed, even a lone object, so the packed code is tested
    "object": lambda module, objects, cfg, width: emit_object.emit_eval_kernel(module, objects, cfg, width, 1),
}
# layout -> vector widths its kernels are tested at
EVAL_WIDTHS = {
    "ray": (8, 16),
    "scalar": (1,),
    "object": (4, 8, 16),
}


def kernel_symbols(plan: Plan):
    syms = ["sdfc_march", "sdfc_normal"]
    if plan.effects.shadows or not plan.specialize:
        syms.append("sdfc_shadow")
    return syms


def scene_tables(objects, camera, min_group=None):
    """The objects' tables (Plan.tables), or None when no group is big enough for one."""
    tables = SceneTables(objects, camera, min_group)
    return tables if tables else None


def build_module(scene: Scene, plan: Plan, triple: str = "", data_layout: str = "") -> ir.Module:
    s = scene.settings
    module = ir.Module(name=scene.source)
    if triple:
        module.triple = triple
    if data_layout:
        module.data_layout = data_layout
    objects = prepare_objects(scene)
    if not plan.specialize:
        keep_objects_as_data(module)
    cam = scene.camera.position
    emit = LAYOUT_EMITTERS.get(plan.layout)
    if emit is None:
        from sdfc.language.errors import SdfcError

        raise SdfcError(f"layout '{plan.layout}' is not available (have: {', '.join(LAYOUT_EMITTERS)})")
    tables = scene_tables(objects, cam) if plan.tables else None
    march_cfg = KernelConfig(cam, s.hit_epsilon, s.max_steps, plan.precision, plan.stats, tables=tables)
    emit(module, objects, march_cfg, plan, False)
    if "sdfc_shadow" in kernel_symbols(plan):
        shadow_cfg = KernelConfig(cam, s.shadow_epsilon, s.max_steps, plan.precision, plan.stats, tables=tables)
        emit(module, objects, shadow_cfg, plan, True)
    emit_normal.emit_normal_kernel(module, objects, cam, s.normal_method, s.normal_epsilon, plan.precision,
                                   tables)
    module.sdfc_tables = tables  # read by build.build_ir for the row comments
    return module
