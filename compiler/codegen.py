"""Kernel inputs -> one LLVM module holding the scene's kernels.

``KernelInputs`` is everything generated code depends on and nothing else: the prepared
objects (camera-relative, in kind order), the camera position, the march thresholds,
the normal scheme, the precision and the plan's code-shaping fields. ``build_module``
reads nothing but it, so the kernel cache keys on it (compiler/cache.py) and a change
to anything else (samples, image size, background, reflection depth, lights,
materials: frame inputs, compiler/frame.py) never recompiles.

Which layout emits the march and shadow kernels is the plan's (compiler/layouts.py);
the normal and occlusion kernels are shared. Kernels the scene does not need (the shadow
march when no light casts shadows, the soft-shadow march when no light is soft, the
occlusion kernel without ambient occlusion) are not emitted at all. The generic build (``specialize=False``)
emits every kernel and reads object constants from data (objects.Constants).

An animated scene whose kernel constants vary is built from its sequence's reference
frame, and ``animated`` names what varies (which objects, whether the camera moves):
that fixes the slots of the per-frame parameter block (compiler/params.py) but none of
their values, so every frame of a sequence has one key and one build.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

from sdfc.language.model import Scene, Vec3

from . import layouts
from . import params as param_slots
from .kernel_objects import prepare_objects
from .plan import TABLE_MIN, Plan


@dataclass(frozen=True)
class KernelInputs:
    """What the kernels of one build read: the kernel cache's key (see the module doc)."""

    name: str  # the module's name (the scene's source file)
    objects: object  # kernel_objects.KernelObjects: the objects in kind order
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
    shadows: bool  # sdfc_shadow is emitted
    # what reads the per-frame parameter block (compiler/params.py): (model indices of
    # objects whose geometry varies, those of them that turn or change size, whether the
    # camera moves); None: nothing does
    animated: object = None
    cone: bool = False  # a cone kernel is emitted (the plan asks and the layout has one)
    skip_origin: bool = False  # sdfc_march and sdfc_shadow skip a ray's own convex object (plan, layout)
    segments: bool = False  # sdfc_march and sdfc_shadow cull objects per ray segment (plan, layout)
    relax: float = 0.0  # sdfc_march and sdfc_shadow over-relax their steps by this factor (plan); 0: off
    plane_steps: bool = False  # with segments: planes step by their exact distance along the ray (plan)
    soft: bool = False  # sdfc_soft_shadow is emitted (a shadow-casting light is soft)
    occlusion: float = 0.0  # ao_radius of sdfc_occlusion (ambient occlusion); 0: none
    #: How far the march and shadow kernels probe along a ray that starts at t = 0 on a
    #: surface (compiler/march.py, the leave pass): the scene's normal_epsilon when a ray
    #: kind starts at t = 0 (t_start or shadow_t_start 0) or the build is generic; else 0,
    #: no probe: the runtime never hands such a build a ray at t = 0.
    start_probe: float = 0.0

    def key_text(self) -> str:
        """The cache key's text: these inputs without where they were written (the
        module name, object labels and source spans only name IR values, never change
        machine code), so an edit that moves lines or renames the file still hits; the
        objects as the hash of their geometry (language/compare.py ``geometry_key``)."""
        import hashlib
        import io
        import pickle

        from sdfc.language.compare import geometry_key

        # The objects by value: pickled without its memo (``fast``), so the bytes depend on
        # the numbers and names alone, never on which tuples happen to be shared; ~0.15 s
        # for 10^5 objects where their repr took ~0.8 s.
        out = io.BytesIO()
        pickler = pickle.Pickler(out, protocol=5)
        pickler.fast = True
        objs = self.objects
        scene_objects = getattr(objs, "scene_objects", None)  # KernelObjects: the scene's, in kind order
        digest = hashlib.sha256()
        if scene_objects is None:
            entries = ((o.index, o.kind, geometry_key(o.node)) for o in objs)
        else:
            order = objs.order
            if scene_objects.columnar:
                # a big scene (language/objects.py): the primitives' numbers as their
                # rows' bytes (in index order), the other objects pickled as ever
                import numpy as np

                w = scene_objects.rows
                digest.update(b"rows %d\n" % len(w))  # framed: a count, then fixed-size columns
                for col in (w.index, w.kind, w.params, w.offset, w.matrix, w.scale):
                    digest.update(np.ascontiguousarray(col).tobytes())
                digest.update(b"singles\n")
                order = [i for i, _ in scene_objects.singles()]
            entries = ((i, node.kind, geometry_key(node)) for i, node in ((i, scene_objects[i].node) for i in order))
        pickler.dump(tuple(entries))
        digest.update(out.getvalue())
        return repr(replace(self, name="", objects=())) + "\nobjects " + digest.hexdigest()

    def plan(self) -> Plan:
        """The code-shaping part of the plan (what the layout emitters read)."""
        return Plan(layout=self.layout, width=self.width, target=self.target, precision=self.precision,
                    mixed_threshold=self.mixed_threshold, object_min=self.object_min, tables=self.tables,
                    stats=self.stats, specialize=self.specialize, cone=self.cone,
                    skip_origin=self.skip_origin, segments=self.segments, relax=self.relax,
                    plane_steps=self.plane_steps)


def kernel_inputs(scene: Scene, plan: Plan) -> KernelInputs:
    s = scene.settings
    return KernelInputs(
        name=scene.source, objects=prepare_objects(scene), camera=tuple(scene.camera.position),
        hit_epsilon=s.hit_epsilon, shadow_epsilon=s.shadow_epsilon, max_steps=s.max_steps,
        normal_method=s.normal_method, normal_epsilon=s.normal_epsilon, precision=plan.precision,
        layout=plan.layout, width=plan.width, target=plan.target, mixed_threshold=plan.mixed_threshold,
        object_min=plan.object_min, tables=plan.tables, table_min=TABLE_MIN, stats=plan.stats,
        specialize=plan.specialize, shadows=needs_hard_shadow(plan),
        animated=animated_key(scene),
        cone=has_cone(plan), skip_origin=has_skip_origin(plan),
        # an animated build's bounds move with its per-frame parameters: no segment tests
        segments=has_segments(plan) and animated_key(scene) is None,
        relax=float(plan.relax) if plan.relax > 1.0 else 0.0,
        plane_steps=has_plane_steps(plan) and animated_key(scene) is None,
        soft=bool(plan.effects.soft),
        occlusion=s.ao_radius if plan.effects.ao else 0.0,
        start_probe=s.normal_epsilon if starts_at_zero(s) or not plan.specialize else 0.0,
    )


def starts_at_zero(s) -> bool:
    """Some ray of a render with settings ``s`` starts at t = 0 (primary and mirror rays
    at t_start, shadow rays at shadow_t_start; cone starts are never below t_start)."""
    return s.t_start == 0.0 or s.shadow_t_start == 0.0


def needs_hard_shadow(plan: Plan) -> bool:
    """sdfc_shadow is built: a light casts shadows (every build of the generic kind),
    and none is soft (then sdfc_soft_shadow traces every shadow ray)."""
    return (bool(plan.effects.shadows) or not plan.specialize) and not plan.effects.soft


def animated_key(scene: Scene):
    """KernelInputs.animated of a scene: what of it the kernels read per frame."""
    anim = scene.animation
    if anim is None or not anim.kernels_vary:
        return None
    return (tuple(sorted(anim.objects)), tuple(sorted(anim.turning)), bool(anim.camera))


def has_cone(plan: Plan) -> bool:
    """Whether a build of ``plan`` has a cone kernel: the plan asks, the layout has one."""
    return bool(plan.cone) and layouts.get(plan.layout).cone


def has_plane_steps(plan: Plan) -> bool:
    """Whether a build of ``plan`` steps to planes by their exact distance along the ray:
    the plan asks, segment culling is on (its per-packet pass computes the factors) and
    the steps are plain (an over-relaxed march reads unbounding spheres)."""
    return bool(plan.plane_steps) and has_segments(plan) and not plan.relax > 1.0


def has_segments(plan: Plan) -> bool:
    """Whether a build of ``plan`` culls objects per ray segment (compiler/segments.py):
    the plan asks, the layout does it (layouts.Layout.segments), and the build is specialized
    (a generic build reads its objects' numbers from data, so its bounds are not constants)."""
    return bool(plan.segments) and plan.specialize and layouts.get(plan.layout).segments


def has_skip_origin(plan: Plan) -> bool:
    """Whether a build of ``plan`` skips a mirror or shadow ray's own convex object: the
    plan asks and the layout's kernels can (layouts.Layout.skips_origin: every layout's
    does, in inlined code and table rows alike)."""
    return bool(plan.skip_origin) and layouts.get(plan.layout).skips_origin


def kernel_symbols(inputs) -> list:
    """The kernels a build defines (``inputs``: KernelInputs, or a Plan with effects)."""
    if isinstance(inputs, KernelInputs):
        shadows, cone, soft, occlusion = inputs.shadows, inputs.cone, inputs.soft, bool(inputs.occlusion)
    else:
        shadows, cone = needs_hard_shadow(inputs), has_cone(inputs)
        soft, occlusion = bool(inputs.effects.soft), bool(inputs.effects.ao)
    return (["sdfc_march", "sdfc_normal"] + (["sdfc_shadow"] if shadows else [])
            + (["sdfc_soft_shadow"] if soft else []) + (["sdfc_cone"] if cone else [])
            + (["sdfc_occlusion"] if occlusion else []))


@dataclass
class Module:
    """A built module and the object source its kernels share."""

    module: object  # llvmlite.ir.Module
    source: object  # compiler.sources.InlineSource or TableSource
    params: object = None  # compiler.params.ParamLayout of an animated build

    def text(self) -> str:
        """The IR (the comment lines that name table rows and parameter slots are
        pipeline.IrBuild.comments, for readers only)."""
        return str(self.module)


def param_comments(layout) -> str:
    if layout is None:
        return ""
    lines = [f"; per-frame parameter block: {len(layout)} slots of f64 (sdfc_rays.params), "
             "loaded as %param<k> in each kernel's entry block"]
    lines += [f";   param {k}: {slot.label}" for k, slot in enumerate(layout.slots)]
    return "\n".join(lines) + "\n"


def build_module(inputs: KernelInputs, triple: str = "", data_layout: str = "") -> Module:
    # The code generator is imported here, on a kernel-cache miss only: a hit computes
    # the key (kernel_inputs) and loads the object without it.
    from llvmlite import ir

    from . import emit_normal
    from .march import KernelConfig, mergeable
    from .sources import object_source

    module = ir.Module(name=inputs.name)
    if triple:
        module.triple = triple
    if data_layout:
        module.data_layout = data_layout
    layout = param_slots.layout_of(inputs)
    source = object_source(inputs.objects, inputs.camera, generic=not inputs.specialize, tables=inputs.tables,
                           min_group=inputs.table_min, params=layout)
    plan = inputs.plan()
    emitter = layouts.get(inputs.layout).emitter()
    march_cfg = KernelConfig(inputs.hit_epsilon, inputs.max_steps, inputs.precision, inputs.stats,
                             start_probe=inputs.start_probe, skip_origin=inputs.skip_origin,
                             segment_cull=inputs.segments, relax=inputs.relax, plane_steps=inputs.plane_steps)
    shadow_cfg = KernelConfig(inputs.shadow_epsilon, inputs.max_steps, inputs.precision, inputs.stats,
                              start_probe=inputs.start_probe, skip_origin=inputs.skip_origin,
                              segment_cull=inputs.segments, relax=inputs.relax, plane_steps=inputs.plane_steps)
    # One body for the march and shadow kernels where the layout can and their configs
    # allow (their code but for the threshold is the same: compiled once, not twice).
    merged = inputs.shadows and layouts.get(inputs.layout).merges_shadow and mergeable(march_cfg, shadow_cfg)
    if merged:
        emitter.emit_march_kernel(module, source, march_cfg, plan, shadow=False, shadow_cfg=shadow_cfg)
    else:
        emitter.emit_march_kernel(module, source, march_cfg, plan, shadow=False)
    if inputs.shadows and not merged:
        emitter.emit_march_kernel(module, source, shadow_cfg, plan, shadow=True)
    if inputs.soft:
        emitter.emit_march_kernel(module, source, replace(shadow_cfg, soft=True, skip_origin=False), plan,
                                  shadow=True)
    if inputs.cone:
        emitter.emit_cone_kernel(module, source, march_cfg, plan)
    emit_normal.emit_normal_kernel(module, source, inputs.normal_method, inputs.normal_epsilon, inputs.precision)
    if inputs.occlusion:
        from .occlusion import emit_occlusion_kernel

        layout_info = layouts.get(inputs.layout)
        width = plan.width if layout_info.packets else (8 if inputs.precision == "f32" else 4)
        emit_occlusion_kernel(module, source, replace(march_cfg, skip_origin=False), width, inputs.occlusion)
    mark_target(module, inputs.target)
    return Module(module, source, layout)


def mark_target(module, target: str) -> None:
    """Every function the module defines names its target in the IR ("target-cpu" and
    "target-features", the very pair compiler/jit.py makes the target machine from), so
    the IR text says what it is for, and a tool that compiles it (llc on ``sdfc ir``'s
    output) builds the same code as the JIT, whatever its default CPU."""
    from llvmlite import ir

    from .jit import TARGETS

    cpu, features = TARGETS[target]
    strings = (f'"target-cpu"="{cpu}"', f'"target-features"="{features}"')

    class TargetAttributes(ir.FunctionAttributes):  # llvmlite spells no string attributes
        def __bool__(self):
            return True

        def _to_list(self, ret_type):
            return super()._to_list(ret_type) + list(strings)

    for fn in module.functions:
        if fn.blocks:
            old = fn.attributes
            fn.attributes = TargetAttributes(sorted(old))
            fn.attributes.alignstack = old.alignstack
            fn.attributes.personality = old.personality
