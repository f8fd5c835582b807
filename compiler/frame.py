"""Scene + compiled kernels -> the runtime's frame description (camera-relative).

Lights move by -camera.position like every other constant; materials are resolved per
object index (the hit ids the kernels return) with kd = 1 - ks folded in, so the runtime
never looks a material up by name.

The kernels' precision picks the runtime's instantiation (f64 kernels trace rays and
points in double, from the camera model on: the camera matrix and tan(fov / 2) go to the
runtime in f64 as well as f32). ``specialize`` picks the runtime variant: the specialized build asks for exactly the
effects of compiler/effects.py (the runtime has one tile function per SDFC_FX_* mask,
each without the code of the effects it lacks); the generic build asks for every effect
and leaves them to the data (the lights' shadow flags, reflection_depth, ks), which
renders the same image.
"""
from __future__ import annotations

import math

from sdfc.runtime.library import ALL_EFFECTS, FrameSpec

from .samples import sample_offsets


def frame_spec(cs, width: int, height: int, tile: int = 0, scene=None) -> FrameSpec:
    """``cs``: a pipeline.CompiledScene (or anything with its scene, plan and
    ``address(symbol)``, as the ahead-of-time build's stand-in). ``scene``: the frame
    of an animated sequence to render with cs's kernels (default: cs.scene); its camera,
    lights and materials are frame inputs, and what its kernels read per frame is the
    parameter block, computed here from it in f64 (compiler/params.py)."""
    plan = cs.plan
    scene = scene if scene is not None else cs.scene
    layout = getattr(cs, "params", None)
    s = scene.settings
    cam = scene.camera.position
    su, sv = sample_offsets(s.samples, s.pattern)
    lights = [
        (tuple(p - c for p, c in zip(l.position, cam)), tuple(l.emission), bool(l.shadows), l.softness)
        for l in scene.lights
    ]
    values = {}  # id(material) -> its row of the runtime's table (a few materials, many objects)
    per_object = scene.objects.material_list()
    for m in per_object:
        if id(m) not in values:
            values[id(m)] = (tuple(m.color), 1.0 - m.reflection, m.reflection, m.shininess, m.ao)
    materials = tuple(values[id(m)] for m in per_object)
    eff = plan.effects
    if plan.specialize:
        flags = eff.runtime_flags
        depth = eff.reflection_depth
    else:
        flags = ALL_EFFECTS | eff.opt_in_flags
        depth = s.reflection_depth
    shadow = cs.address("sdfc_shadow")
    return FrameSpec(
        width=width, height=height, samples=s.samples, sample_u=su, sample_v=sv,
        camera=tuple(scene.camera.matrix),
        tan_half_fov=math.tan(scene.camera.fov * 0.5 * 0.0174532925199),
        max_distance=s.max_distance, t_start=s.t_start, shadow_t_start=s.shadow_t_start,
        background=tuple(s.background), reflection_depth=depth, effects=flags,
        lights=lights, materials=materials,
        march=cs.address("sdfc_march"), shadow=shadow, normal=cs.address("sdfc_normal"),
        cone=cs.address("sdfc_cone"),
        soft_shadow=cs.address("sdfc_soft_shadow"), occlusion=cs.address("sdfc_occlusion"),
        ambient=tuple(s.ambient),
        tile=tile or plan.tile, owner=cs,
        params=layout.values(scene) if layout is not None else None,
        precision=plan.precision,
    )
