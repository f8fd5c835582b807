"""sdfc plan: the plan the decider makes for a scene, with its reasons, in one block.

The same plan ``sdfc render`` would compile with the same options (--mode, --decide,
--target, --width ...): layout, vector width, thresholds, what the object layout packs,
and the effects report (each effect on or off, with the source that decided it).
"""
from __future__ import annotations

from sdfc.cli.options import add_scene_options, load_scene, plan_overrides

HELP = "print the decider's plan for a scene and why"


def add_arguments(p):
    add_scene_options(p)


def format_plan(scene, plan) -> str:
    from sdfc.compiler import codegen, layouts
    from sdfc.compiler.decider import scene_features
    from sdfc.compiler.emit_object import object_scene
    from sdfc.compiler.objects import prepare_objects
    from sdfc.compiler.sources import object_source

    s = scene.settings
    f = scene_features(scene, s.width, s.height, plan.effects)
    lanes = "1 lane" if plan.width == 1 else f"{plan.width} lanes"
    source = object_source(prepare_objects(scene), scene.camera.position, tables=plan.tables)
    lines = [
        f"plan for {scene.source} ({s.width}x{s.height}, {s.samples}x{s.samples} samples)",
        f"  layout      {plan.layout}: {layouts.get(plan.layout).describe(plan)}",
        f"  vector      {lanes}, {plan.precision}, target {plan.target}",
    ]
    layout = layouts.get(plan.layout)
    if layout.object_packs:
        packing = object_scene(source.code, scene.camera.position, plan.width, plan.object_min)
        lines.append(f"  packs       {packing.describe()} (kinds with >= {plan.object_min} objects are packed)")
    if layout.handover:
        lines.append(f"  hand-over   at <= {plan.mixed_threshold} of {plan.width} lanes live")
    if plan.tables:
        lines.append(f"  tables      {source.describe() if source.tables else 'none: no kind is big enough'}"
                     " (rows walked by loops, not code; --tables off to inline)")
    if codegen.has_skip_origin(plan):
        lines.append("  origin      mirror and shadow rays skip the convex object they leave (--skip-origin off)")
    if codegen.has_segments(plan):
        lines.append("  segments    each ray leaves out the objects its segment cannot reach (--segments off)")
    if codegen.has_plane_steps(plan):
        lines.append("  planes      a ray steps to a plane by its exact distance along the ray (--plane-steps off)")
    if plan.relax > 1.0:
        lines.append(f"  relax       march and shadow steps of {plan.relax:g} x d while the unbounding spheres "
                     "overlap (--relax 0)")
    lines += [
        f"  tile        {plan.tile}x{plan.tile} pixels",
        f"  specialize  {'yes: only the effects below that are on are compiled in' if plan.specialize else 'no'}",
        f"  counters    {'on' if plan.stats else 'off (sdfc render --stats)'}",
        f"  key         {plan.key()}",
        "scene",
        f"  objects     {f.objects} ({', '.join(f'{k} {n}' for k, n in f.per_kind) or 'none'})",
        f"  reflective  {f.reflective:.0%} of objects (with reflections on)",
        f"  shadows     {f.shadow_lights} shadow-casting light(s)",
        "why",
    ]
    lines += [f"  - {r}" for r in plan.reasons] or ["  - (no reasons recorded)"]
    lines.append("effects")
    width = max((len(e.name) for e in plan.effects.report), default=0)
    for e in plan.effects.report:
        lines.append(f"  {'on ' if e.on else 'off'}  {e.name:<{width}}  {e.reason}")
    if scene.animation is not None:
        lines += format_animation(scene, plan)
    return "\n".join(lines)


def format_animation(scene, plan) -> list:
    """What varies over time, and what it costs: the parameter block the kernels read."""
    from sdfc.compiler import codegen, params
    from sdfc.compiler.objects import label_of

    s, anim = scene.settings, scene.animation
    n = s.frame_last - s.frame_first + 1
    lines = ["animation",
             f"  frames      {s.frame_first}..{s.frame_last} ({n} frame{'s' if n != 1 else ''} at {s.fps:g} fps, "
             f"{n / s.fps:.2f} s); kernels are compiled once for the sequence"]
    varying = sorted(anim.objects)
    shown = ", ".join(label_of(scene.objects[i], i) for i in varying[:6]) + (" ..." if len(varying) > 6 else "")
    lines.append(f"  varying     camera position: {'yes' if anim.camera else 'no'}; camera view: "
                 f"{'yes' if anim.view else 'no'}; lights: {'yes' if anim.lights else 'no'}; "
                 f"materials: {'yes' if anim.materials else 'no'}")
    lines.append(f"  objects     {len(varying)} of {len(scene.objects)} with varying geometry" + (f": {shown}" if shown else ""))
    layout = params.layout_of(codegen.kernel_inputs(scene, plan))
    if layout is None:
        lines.append("  parameters  none: every kernel constant is the same in every frame "
                     "(camera view, lights and materials are frame inputs)")
    else:
        lines.append(f"  parameters  {layout.describe()[0]}")
        lines += [f"              {line}" for line in layout.describe()[1:]]
        lines.append("  cost        a load per slot per kernel call instead of a folded constant, and no "
                     "folding of what varies (bench/results/animation.md: 3-14% per frame on its three scenes)")
    return lines


def run(args) -> int:
    import sys

    from sdfc.compiler import pipeline

    scene = load_scene(args)
    for w in scene.warnings:
        print(w, file=sys.stderr)
    plan = pipeline.plan_for(scene, specialize=not args.no_specialize, **plan_overrides(args))
    print(format_plan(scene, plan))
    return 0
