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


def _target_shown(target: str) -> str:
    """``native`` names the instruction set it resolves to on this host."""
    if target != "native":
        return target
    from sdfc.compiler.decider import resolve_target_name

    return f"native ({resolve_target_name(target)} on this host)"


def format_plan(scene, plan) -> str:
    from sdfc.compiler.decider import scene_features
    from sdfc.compiler.emit_object import object_scene
    from sdfc.compiler.scene_sdf import prepare_objects

    s = scene.settings
    f = scene_features(scene, s.width, s.height, plan.effects)
    lanes = "1 lane" if plan.width == 1 else f"{plan.width} lanes"
    what = {"scalar": "one ray, one object at a time", "object": "one ray, objects of a kind in the lanes",
            "ray": f"{plan.width} rays per packet", "mixed": f"packets of {plan.width} rays, the last "
            f"<= {plan.mixed_threshold} live rays of a packet continue one at a time in object layout"}
    lines = [
        f"plan for {scene.source} ({s.width}x{s.height}, {s.samples}x{s.samples} samples)",
        f"  layout      {plan.layout}: {what.get(plan.layout, '')}",
        f"  vector      {lanes}, {plan.precision}, target {_target_shown(plan.target)}",
    ]
    if plan.layout in ("object", "mixed"):
        packing = object_scene(prepare_objects(scene), scene.camera.position, plan.width, plan.object_min)
        lines.append(f"  packs       {packing.describe()} (kinds with >= {plan.object_min} objects are packed)")
    if plan.layout == "mixed":
        lines.append(f"  hand-over   at <= {plan.mixed_threshold} of {plan.width} lanes live")
    if plan.tables:
        from sdfc.compiler.codegen import scene_tables

        tables = scene_tables(prepare_objects(scene), scene.camera.position)
        lines.append(f"  tables      {tables.describe() if tables else 'none: no kind is big enough'}"
                     " (rows walked by loops, not code; --tables off to inline)")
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
    return "\n".join(lines)


def run(args) -> int:
    import sys

    from sdfc.compiler import build

    scene = load_scene(args)
    for w in scene.warnings:
        print(w, file=sys.stderr)
    plan = build.plan_for(scene, specialize=not args.no_specialize, **plan_overrides(args))
    print(format_plan(scene, plan))
    return 0
