"""The decider: scene model (and image size) -> Plan, with its reasons.

A pure function of the scene's features (how many objects there are of each kind, what
share of them reflects: reflection rays scatter, so their packets lose lanes; how many
lights cast shadows; how large the image is) and the overrides. Its rules are fitted
to bench/layouts.py on the paper's scenes (bench/results/layouts.md). The measuring
autotuner (``--decide measure``, compiler/autotune.py) times the layouts instead and
hands its choice in as ``measured``; the rest of the plan is decided here either way.

Every choice carries a human reason for ``sdfc plan``; overrides (``--mode``...) win and
say so. Targets are concrete here (avx2, avx512): the pipeline resolves 'native', and
hands in the host's CPU features (``host``) for the decider's own choice
(``choose_target``), so a plan is a pure function of scene, size, overrides and host.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Tuple

from sdfc.language.errors import SdfcError
from sdfc.language.model import KINDS, Scene

from . import effects as fx
from . import layouts
from .plan import (BASELINE_TARGET, TABLE_KINDS, TABLE_MIN, TABLES_ALWAYS_OBJECTS, TABLES_MAX_SAMPLES,
                   SKIP_ORIGIN_MAX_OBJECTS, TABLES_MIN_OBJECTS, TARGET_FEATURES, TARGETS, Plan)

# Lanes of one register: 256-bit ymm on avx2, 512-bit zmm on avx512 (f32 stays at 8).
_F64_WIDTH = {"avx2": 4, "avx512": 8}


#: Ray layout (f32) marches 16 rays per loop: two ymm packets on avx2, one zmm on avx512.
#: Measured on the paper's scenes, 640x480, one thread, CPU time, interleaved medians of
#: 5 (width 8 -> 16): sphere 0.150 -> 0.096 s, easy 0.319 -> 0.212, example_scene0 0.424
#: -> 0.388, room 0.954 -> 0.767, vec_box 0.433 -> 0.389, vec_spheres 0.547 -> 0.504.
#: Mixed stays at 8 (massive_no_reflections: 1.364 s at 8, 1.505 at 16).
RAY_WIDTH = 16
#: Mixed on avx512 marches packets of 16 rays (one zmm) and packs 16 objects: massive_scene
#: 4.09 -> 3.59 s, its no-reflections twin 1.47 -> 1.38 s from width 8 (bench/results/
#: targets.md); on avx2 it keeps 8 (above).
MIXED_AVX512_WIDTH = 16


#: The target, when it is the decider's to choose (no --target, or --target auto) and the
#: host runs AVX-512: avx512 for f32 ray and mixed builds of scenes with an object whose
#: distance is not a sphere's or a plane's, else the baseline. Measured on the paper's
#: scenes (bench/results/targets.md: 640x480, one thread, CPU time, the builds
#: interleaved, medians of 5; Xeon Skylake-SP), 16 rays in one zmm against the avx2
#: default (two ymm packets; mixed: one): example_scene0 1.15x, its no-reflections twin
#: 1.35x, room 1.31x / 1.23x, vec_box 1.17x / 1.05x, massive (mixed) 1.22x / 1.15x; the
#: sphere-and-plane scenes lose or tie: sphere 0.83x / 0.93x, easy 0.97x / 0.95x,
#: vec_spheres 1.03x / 0.98x. A box, torus or frame distance is a long chain of
#: abs/max/min/FMA, which a zmm op runs at twice the lanes of a ymm op; a sphere's or
#: plane's is a few ops around one square root, which zmm (vsqrtps: half the rate per
#: instruction) runs no faster per lane, while 512-bit code lowers the core's clock.
#: The images are bit-identical either way (the same IEEE operations, lane by lane).
AVX512_LAYOUTS = ("ray", "mixed")
AVX512_PLAIN_KINDS = ("sphere", "plane")


def choose_target(scene: Scene, layout: str, precision: str, tables: bool, host) -> Tuple[str, str]:
    """(target, reason) when no target is given. ``tables``: False, True (segment-culled
    table rows) or "walked" (tables whose every step walks the tree). ``host``: the CPU features of the host
    the code will run on (compiler/jit.host_features), None when that is not known (a
    build that may run elsewhere): then the baseline."""
    feats = ", ".join(f for f in TARGET_FEATURES["avx512"] if f.startswith("avx512"))
    if host is None:
        return BASELINE_TARGET, (f"target {BASELINE_TARGET}: the baseline, since this build may run on "
                                 "another host (--target native or avx512 builds for this one)")
    if not all(f in host for f in TARGET_FEATURES["avx512"]):
        return BASELINE_TARGET, f"target {BASELINE_TARGET}: this host has no AVX-512 ({feats})"
    why_not = None
    if precision != "f32" or tables == "walked" or layout not in AVX512_LAYOUTS:
        why_not = ("AVX-512 was measured faster for f32 ray and mixed builds, of inlined objects or of "
                   f"segment-culled tables, only (this is {precision}, {layout}"
                   f"{', tables without segment culling' if tables else ''})")
    elif tables:
        return "avx512", ("target avx512: this host has AVX-512, and 16 rays per zmm step over the "
                          "segment-culled table rows (massive_scene from tables, 640x480, one thread: 1.28x "
                          "over ymm packets of 8)")
    else:
        heavy = sorted(set(scene.objects.kind_counts()) - set(AVX512_PLAIN_KINDS))
        if not heavy:
            why_not = ("the host has AVX-512, but every object is a sphere or a plane, whose distance "
                       "waits on one square root that zmm runs no faster per lane: on such paper scenes "
                       "16 rays in one zmm measured 0.83-1.03x of two ymm packets' speed")
    if why_not is not None:
        return BASELINE_TARGET, f"target {BASELINE_TARGET}: {why_not} (bench/results/targets.md; --target avx512 to force)"
    return "avx512", (f"target avx512: this host has AVX-512 ({feats}) and the scene has {', '.join(heavy)} "
                      "objects, whose distances are long chains of abs/max/min/FMA that a zmm op runs on "
                      "twice the lanes: 16 rays in one zmm measured 1.05-1.35x over the avx2 build on such "
                      "paper scenes (bench/results/targets.md; --target avx2 forces the baseline)")


def vector_width(precision: str, target: str) -> int:
    """Lanes per vector: f64 kernels fill one register with doubles, so a step of a
    packet is one vector op per value instead of two."""
    if precision != "f64":
        return 8
    return _F64_WIDTH[target]


@dataclass(frozen=True)
class SceneFeatures:
    """What the static rules look at."""

    objects: int
    per_kind: Tuple[Tuple[str, int], ...]  # (kind, count), kind order; 'csg' last
    reflective: float  # share of objects whose material reflects, 0 when reflections are off
    shadow_lights: int
    pixels: int

    @property
    def largest_kind(self) -> Tuple[str, int]:
        return max(self.per_kind, key=lambda kc: kc[1]) if self.per_kind else ("none", 0)


def scene_features(scene: Scene, width: int = 0, height: int = 0, effects=None) -> SceneFeatures:
    eff = effects or fx.analyze(scene)
    counts = scene.objects.kind_counts()  # SceneObject.kind, without an object per row (language/objects.py)
    order = list(KINDS) + ["csg"]
    per_kind = tuple((k, counts[k]) for k in order if k in counts)
    refl = sum(1 for m in scene.objects.material_list() if m.reflection > 0) / max(1, len(scene.objects))
    w = width or scene.settings.width
    h = height or scene.settings.height
    return SceneFeatures(len(scene.objects), per_kind, refl if eff.reflections else 0.0,
                         sum(l.shadows for l in scene.lights) if eff.shadows else 0, w * h)


# Fitted to bench/layouts.py (bench/results/layouts.md). With exact culling in every
# layout, a packet step costs about as much as the objects near any of its rays, and one
# ray's step is a dependency chain that leaves the core half idle, so ray packets win
# unless packets spend many steps among many objects, where handing the last rays to
# object layout (packs, culled, four rays interleaved) pays.
MIXED_MIN_OBJECTS = 40  # mixed from this many objects with at least one packed kind
# Hand-over at one live lane: at two, the two rays' interleaved object-layout march costs
# about what the packet's step does (bench at 640x480: 1-4% slower than at one).
MIXED_THRESHOLD = 1
# Plan.object_min stays at the paper's 5: packing kinds of 2-3 objects (room_scene's
# planes and spheres) costs the object layout up to 65%; 9 changes nothing on big kinds.


# Object tables (compiler/tables.py) from plan.TABLES_MIN_OBJECTS objects in kinds big
# enough for a table, in frames of at most plan.TABLES_MAX_SAMPLES camera samples.
# Inlined, every object is code in three or four places (march loop, identify, shadow
# march unless the layout shares the march's body, normal) and compile time grows with the scene
# (~16 ms per object); from tables it is ~0.1-0.15 s whatever the scene holds, but the
# table walk renders 1.6-3.4x slower (its branches share one site for every node). So
# tables pay when the frame is small enough that the compile is the larger part of a
# render of an edited scene: bench/results/tables.md, one thread, cold total = compile +
# render: massive_scene 320x240 1.69 s from tables, 2.48 s inlined; 640x480 5.56 s and
# 4.76 s; 240 spheres 320x240 3.27 s and 5.43 s, 640x480 11.3 s and 7.7 s. Break-even
# sits near 700k samples for both.


def tabled_objects(f: SceneFeatures) -> int:
    return sum(n for k, n in f.per_kind if k in TABLE_KINDS and n >= TABLE_MIN)


def static_layout(f: SceneFeatures, object_min: int):
    """(layout, reasons) from the scene's features alone."""
    kind, count = f.largest_kind
    mix = ", ".join(f"{k} {n}" for k, n in f.per_kind) or "no objects"
    packable = [(k, n) for k, n in f.per_kind if k != "csg" and n >= object_min]
    if packable and f.objects >= MIXED_MIN_OBJECTS:
        kinds = ", ".join(f"{k} {n}" for k, n in packable)
        return "mixed", [
            f"layout mixed: {f.objects} objects ({mix}); from {MIXED_MIN_OBJECTS} objects a packet's step "
            f"evaluates many of them for its few last rays, while one ray in object layout evaluates packs "
            f"({kinds}) culled by their bounding balls",
        ]
    why = (f"no kind has {object_min} objects to pack" if not packable
           else f"fewer than {MIXED_MIN_OBJECTS} objects: a packet's step is cheap, a hand-over would not pay")
    return "ray", [f"layout ray: {f.objects} objects ({mix}); {why}; ray packets keep their lanes busy "
                   f"and cull whole clusters per packet"]


def plan_layout(scene: Scene, width: int = 0, height: int = 0, *, measured=None, host=None,
                **overrides) -> Plan:
    """The plan for rendering ``scene`` at width x height; ``overrides`` are Plan fields
    (``layout``, ``target``, ...; None means 'decide'). ``measured``: (layout, reasons)
    from the autotuner, taken unless ``layout`` is overridden. ``host``: the CPU
    features of the host that runs the code (a set of LLVM feature names), for the
    target choice when ``target`` is not given; None: not known, the baseline."""
    overrides = {k: v for k, v in overrides.items() if v is not None}
    unknown = sorted(set(overrides) - set(Plan.__dataclass_fields__))
    if unknown:
        from sdfc.language.errors import did_you_mean

        raise SdfcError(f"unknown plan field '{unknown[0]}'"
                        + did_you_mean(unknown[0], Plan.__dataclass_fields__))
    eff = fx.analyze(scene)
    prec = scene.settings.precision
    target = overrides.get("target")
    if target is not None and target not in TARGETS:
        raise SdfcError(f"unknown target '{target}' (expected {', '.join(TARGETS)}; "
                        "the pipeline resolves 'auto' and 'native')")
    object_min = overrides.get("object_min", Plan.object_min)
    reasons = []
    feats = None  # scene_features, once: a pass over every object
    if "layout" in overrides:
        layout = overrides["layout"]
        reasons.insert(0, f"layout {layout}: chosen on the command line (--mode {layout})")
    elif measured is not None:
        layout, why = measured
        reasons[:0] = why
    else:
        feats = scene_features(scene, width, height, eff)
        layout, why = static_layout(feats, object_min)
        reasons[:0] = why
    layouts.get(layout)  # an unknown name is an error here
    tables = overrides.get("tables")
    # segment culling (choose_segments) will be on: then a march reads only the table rows
    # its rays may meet, and tables render about as fast as inlined code at any size
    from .codegen import has_segments

    def culls(lay: str) -> bool:  # choose_segments will turn it on for a build of this layout
        return has_segments(Plan(layout=lay, segments=overrides.get("segments", True),
                                 specialize=overrides.get("specialize", True)))

    culled = culls(layout)
    if tables is None:
        if feats is None:
            feats = scene_features(scene, width, height, eff)
        n = tabled_objects(feats)
        samples = feats.pixels * scene.settings.samples ** 2
        tables = n >= TABLES_MIN_OBJECTS and samples <= TABLES_MAX_SAMPLES
        if n >= TABLES_MIN_OBJECTS and culled and n < TABLES_ALWAYS_OBJECTS:
            tables = True
            reasons.append(f"tables: {n} of {feats.objects} objects are rows of constant tables (compiler/"
                           f"tables.py): from {TABLES_MIN_OBJECTS} such objects, since with segment culling a "
                           "march reads only the rows of the leaves its rays may meet, so the render keeps "
                           "inlined code's speed at a tenth of its compile (massive_scene, 640x480, one "
                           "thread: render 1.00x on avx512, 1.05x on avx2; compile 0.46 s against 3.6 s; "
                           "--tables on|off)")
        elif n >= TABLES_ALWAYS_OBJECTS:
            tables = True
            reasons.append(f"tables: {n} of {feats.objects} objects are rows of constant tables walked by "
                           f"loops (compiler/tables.py): from {TABLES_ALWAYS_OBJECTS} such objects at any frame "
                           "size, since inlined each would cost ~16 ms of compile, while the walk goes over the "
                           "bounding hierarchy nearest child first and a step visits about log n of its nodes "
                           "(bench/results/scale.md; --tables on|off)")
        elif tables:
            reasons.append(f"tables: {n} of {feats.objects} objects are rows of constant tables walked by "
                           f"loops (compiler/tables.py), not code: from {TABLES_MIN_OBJECTS} such objects "
                           f"in a frame of at most {TABLES_MAX_SAMPLES:,} samples ({samples:,} here), inlined "
                           "code takes longer to compile than the render it saves (massive_scene: ~1.5 s "
                           "against ~0.13 s to compile, the walk renders 1.6x slower; --tables on|off)")
        elif n >= TABLES_MIN_OBJECTS:
            reasons.append(f"tables off: {n} objects could be table rows, but at {samples:,} samples the "
                           f"render outweighs the compile (from tables: faster to compile, 1.6-3.4x slower "
                           f"to render; on up to {TABLES_MAX_SAMPLES:,} samples, or --tables on)")
    elif tables:
        reasons.append("tables: chosen on the command line (--tables on)")
    if tables and "layout" not in overrides and measured is None and layout != "ray":
        layout = "ray"
        reasons[0] = ("layout ray: a packet walks the tables' bounding hierarchy as the inlined code "
                      "would; the mixed hand-over's packs render slower from tables than more packet "
                      "steps do (bench/results/tables.md)")
    if target is None:
        walked = tables and not culls(layout)
        target, why = choose_target(scene, layout, prec, "walked" if walked else bool(tables), host)
    else:
        why = f"target {target}: chosen on the command line (--target)"
    reasons.append(why)
    base = Plan(width=vector_width(prec, target), precision=prec, target=target, effects=eff,
                mixed_threshold=MIXED_THRESHOLD)
    if prec == "f64":
        reasons.append(f"width {base.width}: f64 lanes, one {'zmm' if base.width == 8 else 'ymm'} register of doubles")
    plan = base.with_(layout=layout, **{k: v for k, v in overrides.items() if k not in ("layout", "tables")},
                      tables=bool(tables))
    fixed = layouts.get(plan.layout).fixed_width
    if fixed and "width" not in overrides:
        plan = plan.with_(width=fixed)
    if plan.layout == "ray" and plan.tables and "width" not in overrides:
        if plan.target == "avx512" and prec == "f32":
            plan = plan.with_(width=16)
        reasons.append(f"width {plan.width}: one register per value; a table walk's branches and loads set "
                       "its pace, a second chain only adds code to compile (massive_scene on avx2: 16 lanes "
                       "1.03x slower to render, 1.6x longer to compile; on avx512, 16 lanes in one zmm "
                       "1.15x faster than 8)")
    elif plan.layout == "ray" and prec == "f32" and "width" not in overrides:
        plan = plan.with_(width=RAY_WIDTH)
        if plan.target == "avx2":
            reasons.append(f"width {RAY_WIDTH}: two 8-lane packets interleaved per ymm op pair; a march step "
                           "is one long dependency chain (sqrt latency), two chains keep the FMA units busy "
                           "(1.1-1.6x over width 8 on the paper's scenes)")
        else:
            reasons.append(f"width {RAY_WIDTH}: one zmm register of rays (1.0-1.3x over one ymm packet of 8 "
                           "on the paper's scenes, bench/results/targets.md)")
    elif plan.layout == "mixed" and prec == "f32" and plan.target == "avx512" and "width" not in overrides:
        plan = plan.with_(width=MIXED_AVX512_WIDTH)
        reasons.append(f"width {MIXED_AVX512_WIDTH}: packets of one zmm register, and packs of 16 objects "
                       "(massive_scene 1.14x, its no-reflections twin 1.06x over width 8 on avx512; "
                       "bench/results/targets.md)")
    if plan.layout == "ray" and prec == "f64" and "width" not in overrides and not plan.tables:
        # The same two chains in doubles: 8 lanes are the bytes of RAY_WIDTH floats (two
        # ymm of 4 doubles on avx2, one zmm on avx512). CPU ms at 320x240, 8 vs 4 lanes:
        # example_scene0 217 vs 253, room 405 vs 503, vec_box 213 vs 240, grazing 1516
        # vs 1564 (bench/results/accuracy.md); mixed and object keep one register.
        plan = plan.with_(width=RAY_WIDTH // 2)
        reasons.append(f"width {RAY_WIDTH // 2}: f64 lanes, two interleaved chains of doubles per loop "
                       "like the f32 ray width (1.03-1.24x over one register on the study scenes)")
    if layouts.get(plan.layout).handover:
        how = "from the plan's overrides" if "mixed_threshold" in overrides else "tuned on the paper's scenes"
        reasons.append(f"hand-over at <= {plan.mixed_threshold} live lane(s) of {plan.width} ({how})")
    plan, why = choose_skip_origin(scene, plan, overrides)
    reasons.append(why)
    plan, why = choose_segments(plan, overrides)
    if why:
        reasons.append(why)
    plan, why = choose_plane_steps(scene, plan, overrides)
    if why:
        reasons.append(why)
    return plan.with_(reasons=tuple(reasons))


def choose_plane_steps(scene: Scene, plan: Plan, overrides) -> Tuple[Plan, str]:
    """Plan.plane_steps: on when segment culling is and the scene has a plane of its own
    (not inside a CSG tree). A plane's value is linear along a ray, so its exact distance
    along the ray is the value over -(n . d): a ray reaches a floor in one step instead
    of the many a grazing ray takes to sphere-trace down to it (easy_scene: 25.3 -> 5.0
    steps per primary ray, 1.1-1.4x renders on the paper's scenes with planes, same run:
    bench/results/seed_scenes.md, the plane-steps-off column)."""
    from .codegen import has_plane_steps

    planes = "plane" in scene.objects.kind_counts()  # a Csg's kind is "csg"
    if not (planes and has_plane_steps(plan.with_(plane_steps=True))):
        return plan.with_(plane_steps=False), ""
    on = bool(overrides.get("plane_steps", True))
    plan = plan.with_(plane_steps=on)
    if "plane_steps" in overrides:
        return plan, f"plane steps {'on' if on else 'off'}: chosen on the command line (--plane-steps)"
    return plan, ("plane steps: a ray steps to a plane by its exact distance along the ray, not its distance "
                  "(hits move within the hit threshold; --plane-steps off)")


def choose_segments(plan: Plan, overrides) -> Tuple[Plan, str]:
    """Plan.segments: on wherever the layout has it (all four). Each march tests its
    rays' segments against every code object's bound once and branches over the objects
    none of its rays can reach for its whole march, so a ray neither evaluates them nor
    slows down beside them: 1.05-1.70x on the paper's scenes, 640x480, one thread
    (bench/results/seed_scenes.md, the segments-off column)."""
    from .codegen import has_segments

    if "segments" in overrides:
        on = bool(overrides["segments"])
        plan = plan.with_(segments=on)
        if not has_segments(plan.with_(segments=True)):
            return plan, ""
        return plan, (f"segment culling {'on' if on else 'off'}: chosen on the command line (--segments)")
    plan = plan.with_(segments=True)
    if not has_segments(plan):
        return plan.with_(segments=False), ""
    return plan, ("segment culling: each packet leaves out, per ray, the objects whose bound its segment "
                  "cannot come near (no hit changes; hits move within the hit threshold; --segments off)")


def choose_skip_origin(scene: Scene, plan: Plan, overrides) -> Tuple[Plan, str]:
    """Plan.skip_origin: mirror and shadow rays leave out the convex object they are cast
    from, on up to SKIP_ORIGIN_MAX_OBJECTS objects. The skip saves the steps a ray takes
    to get clear of its own surface, but that object, nearest at every early step, no
    longer sets the running minimum the bounding hierarchy culls against, so each step
    evaluates more of the others: 640x480 (320x240 for the random scenes), one thread,
    1.11-1.44x on the paper's scenes of 1-19 objects, 1.13x on 31 random spheres and
    boxes, 1.05x on 61, 0.85-0.87x on massive_scene's 91 (bench/results/skip_origin.md)."""
    n = len(scene.objects)
    if "skip_origin" in overrides:
        on = bool(overrides["skip_origin"])
        return plan.with_(skip_origin=on), (f"mirror and shadow rays {'skip' if on else 'keep'} their own convex "
                                            "object: chosen on the command line (--skip-origin)")
    if n <= SKIP_ORIGIN_MAX_OBJECTS:
        return plan.with_(skip_origin=True), (f"mirror and shadow rays skip their own convex object ({n} objects "
                                              f"<= {SKIP_ORIGIN_MAX_OBJECTS}: fewer steps, culling barely weaker)")
    return plan.with_(skip_origin=False), (f"mirror and shadow rays keep their own object ({n} objects > "
                                           f"{SKIP_ORIGIN_MAX_OBJECTS}: without it, culling evaluates more of the "
                                           "others than the skip saves)")
