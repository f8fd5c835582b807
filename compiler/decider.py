"""The decider: scene model (and image size) -> Plan, with its reasons.

A pass that reads only the scene model: how many objects there are of each kind, what
share of them reflects (reflection rays scatter, so their packets lose lanes), how many
lights cast shadows, how large the image is. ``decide="static"`` applies rules fitted
to bench/layouts.py on the paper's scenes (bench/results/layouts.md); ``"measure"``
renders a micro-image in each candidate layout, times it and keeps the fastest, caching
the choice per scene under ``<cache>/decide/`` (the kernel cache's root: $SDFC_CACHE_DIR,
else $XDG_CACHE_HOME/sdfc, else ~/.cache/sdfc). A stale or unreadable cache entry costs
speed, never correctness: every layout renders the same image.

Every choice carries a human reason for ``sdfc plan``; overrides (``--mode``...) win over
both and say so.
"""
from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import dataclass
from typing import Dict, Optional, Tuple

from sdfc.language.model import KINDS, Scene

from . import effects as fx
from .codegen import LAYOUT_EMITTERS
from .plan import TABLES_MAX_SAMPLES, TABLES_MIN_OBJECTS, Plan

# Lanes of one register: 256-bit ymm on avx2, 512-bit zmm on avx512 (f32 stays at 8).
_F64_WIDTH = {"avx2": 4, "avx512": 8}

DECIDE_MODES = ("static", "measure")
MEASURED = ("object", "ray", "mixed")  # scalar is the baseline, never the fastest
MICRO_PIXELS = 80 * 60  # a measuring render has about this many pixels
MICRO_RUNS = 3


#: Ray layout (f32) marches 16 rays per loop: two ymm packets on avx2, one zmm on avx512.
#: Measured on the paper's scenes, 640x480, one thread, CPU time, interleaved medians of
#: 5 (width 8 -> 16): sphere 0.150 -> 0.096 s, easy 0.319 -> 0.212, example_scene0 0.424
#: -> 0.388, room 0.954 -> 0.767, vec_box 0.433 -> 0.389, vec_spheres 0.547 -> 0.504.
#: Mixed stays at 8 (massive_no_reflections: 1.364 s at 8, 1.505 at 16).
RAY_WIDTH = 16


def resolve_target_name(target: str) -> str:
    from .jit import resolve_target

    return resolve_target(target)


def vector_width(precision: str, target: str) -> int:
    """Lanes per vector: f64 kernels fill one register with doubles, so a step of a
    packet is one vector op per value instead of two."""
    if precision != "f64":
        return 8
    from .jit import resolve_target

    return _F64_WIDTH.get(resolve_target(target), 4)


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
    counts: Dict[str, int] = {}
    for o in scene.objects:
        counts[o.kind] = counts.get(o.kind, 0) + 1
    order = list(KINDS) + ["csg"]
    per_kind = tuple((k, counts[k]) for k in order if k in counts)
    refl = sum(o.material.reflection > 0 for o in scene.objects) / max(1, len(scene.objects))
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
# Inlined, every object is code in four kernels and compile time grows with the scene
# (~16 ms per object); from tables it is ~0.1-0.15 s whatever the scene holds, but the
# table walk renders 1.6-3.4x slower (its branches share one site for every node). So
# tables pay when the frame is small enough that the compile is the larger part of a
# render of an edited scene: bench/results/tables.md, one thread, cold total = compile +
# render: massive_scene 320x240 1.69 s from tables, 2.48 s inlined; 640x480 5.56 s and
# 4.76 s; 240 spheres 320x240 3.27 s and 5.43 s, 640x480 11.3 s and 7.7 s. Break-even
# sits near 700k samples for both.


def tabled_objects(f: SceneFeatures) -> int:
    from .tables import TABLE_KINDS, TABLE_MIN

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


def plan_layout(scene: Scene, width: int = 0, height: int = 0, *, decide: str = "static",
                **overrides) -> Plan:
    """The plan for rendering ``scene`` at width x height; ``overrides`` are Plan fields
    (``layout``, ``target``, ...; None means 'decide')."""
    from sdfc.language.errors import SdfcError

    if decide not in DECIDE_MODES:
        raise SdfcError(f"--decide must be one of {', '.join(DECIDE_MODES)}, got '{decide}'")
    overrides = {k: v for k, v in overrides.items() if v is not None}
    eff = fx.analyze(scene)
    prec = scene.settings.precision
    target = overrides.get("target") or Plan.target
    base = Plan(width=vector_width(prec, target), precision=prec, target=target, effects=eff,
                mixed_threshold=MIXED_THRESHOLD)
    reasons = []
    if prec == "f64":
        reasons.append(f"width {base.width}: f64 lanes, one {'zmm' if base.width == 8 else 'ymm'} register of doubles")
    if "layout" in overrides:
        layout = overrides["layout"]
        reasons.insert(0, f"layout {layout}: chosen on the command line (--mode {layout})")
    elif decide == "measure":
        layout, why = measured_layout(scene, width, height, base.with_(**overrides))
        reasons[:0] = why
    else:
        layout, why = static_layout(scene_features(scene, width, height, eff),
                                    overrides.get("object_min", base.object_min))
        reasons[:0] = why
    if layout not in LAYOUT_EMITTERS:
        raise SdfcError(f"layout '{layout}' is not available (have: {', '.join(LAYOUT_EMITTERS)})")
    tables = overrides.get("tables")
    if tables is None:
        feats = scene_features(scene, width, height, eff)
        n = tabled_objects(feats)
        samples = feats.pixels * scene.settings.samples ** 2
        tables = n >= TABLES_MIN_OBJECTS and samples <= TABLES_MAX_SAMPLES
        if tables:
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
    if tables and "layout" not in overrides and decide != "measure" and layout != "ray":
        layout = "ray"
        reasons[0] = ("layout ray: a packet walks the tables' bounding hierarchy as the inlined code "
                      "would; the mixed hand-over's packs render slower from tables than more packet "
                      "steps do (bench/results/tables.md)")
    plan = base.with_(layout=layout, **{k: v for k, v in overrides.items() if k not in ("layout", "tables")},
                      tables=bool(tables))
    if plan.layout == "scalar" and "width" not in overrides:
        plan = plan.with_(width=1)
    if plan.layout == "ray" and plan.tables and "width" not in overrides:
        reasons.append(f"width {plan.width}: one register per value; a table walk's branches and loads set "
                       "its pace, a second chain only adds code to compile (massive_scene: 16 lanes 1.16x "
                       "slower to render, 1.7x longer to compile)")
    elif plan.layout == "ray" and prec == "f32" and "width" not in overrides:
        plan = plan.with_(width=RAY_WIDTH)
        reasons.append(f"width {RAY_WIDTH}: " + ("two 8-lane packets interleaved per ymm op pair"
                       if resolve_target_name(plan.target) == "avx2" else "one zmm register of rays")
                       + "; a march step is one long dependency chain (sqrt latency), two chains "
                       "keep the FMA units busy (1.1-1.6x over width 8 on the paper's scenes)")
    if plan.layout == "ray" and prec == "f64" and "width" not in overrides and not plan.tables:
        # The same two chains in doubles: 8 lanes are the bytes of RAY_WIDTH floats (two
        # ymm of 4 doubles on avx2, one zmm on avx512). CPU ms at 320x240, 8 vs 4 lanes:
        # example_scene0 217 vs 253, room 405 vs 503, vec_box 213 vs 240, grazing 1516
        # vs 1564 (bench/results/accuracy.md); mixed and object keep one register.
        plan = plan.with_(width=RAY_WIDTH // 2)
        reasons.append(f"width {RAY_WIDTH // 2}: f64 lanes, two interleaved chains of doubles per loop "
                       "like the f32 ray width (1.03-1.24x over one register on the study scenes)")
    if plan.layout == "mixed":
        how = "from the plan's overrides" if "mixed_threshold" in overrides else "tuned on the paper's scenes"
        reasons.append(f"hand-over at <= {plan.mixed_threshold} live lane(s) of {plan.width} ({how})")
    return plan.with_(reasons=tuple(reasons))


# -- measuring -----------------------------------------------------------------------------

def decide_dir():
    from .cache import cache_root

    return cache_root() / "decide"


def decide_key(scene: Scene, width: int, height: int, plan: Plan) -> str:
    """Hash of the scene model (spans and file name left out: a moved file keeps its
    choice), the image size and the plan fields that change the machine code. The
    vector width is left out: it follows from the layout chosen, after the choice."""
    import llvmlite

    import sdfc
    from sdfc.language import strip_spans

    text = "\n".join([
        "sdfc-decide-2", sdfc.__version__, llvmlite.__version__, repr(strip_spans(scene)),
        f"{width}x{height}", plan.target, plan.precision, str(plan.mixed_threshold),
        str(plan.object_min), str(int(plan.specialize)),
    ])
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _read_cached(path) -> Optional[dict]:
    """A whole, well-formed measurement, else None (then it is measured again and the
    file rewritten): a damaged or foreign file never reaches the caller."""
    import stat

    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOFOLLOW", 0))
        try:
            st = os.fstat(fd)
            if not stat.S_ISREG(st.st_mode) or st.st_size > (1 << 20):
                return None
            with os.fdopen(os.dup(fd), "rb") as fh:
                data = json.loads(fh.read())
        finally:
            os.close(fd)
    except (OSError, ValueError, RecursionError):
        return None
    if not _well_formed(data):
        return None
    return data


def _well_formed(data) -> bool:
    import math

    def finite(x):
        return type(x) in (int, float) and math.isfinite(x) and x >= 0

    if not isinstance(data, dict) or data.get("layout") not in LAYOUT_EMITTERS:
        return False
    times, micro = data.get("times"), data.get("micro")
    if not isinstance(times, dict) or not times or data["layout"] not in times:
        return False
    if not all(isinstance(k, str) and finite(v) for k, v in times.items()):
        return False
    return (isinstance(micro, list) and len(micro) == 2
            and all(type(m) is int and 0 < m <= 1 << 16 for m in micro))


def _write_cached(path, data: dict) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".tmp-{os.getpid()}-{path.name}")
        tmp.write_text(json.dumps(data, indent=1))
        os.replace(tmp, path)
    except OSError:
        pass  # an unwritable cache costs the next run a measurement, nothing else


def micro_size(width: int, height: int) -> Tuple[int, int]:
    """The measuring image: the frame's aspect, about MICRO_PIXELS pixels (never larger)."""
    if width * height <= MICRO_PIXELS:
        return width, height
    k = (MICRO_PIXELS / (width * height)) ** 0.5
    return max(8, round(width * k)), max(6, round(height * k))


def time_layouts(scene: Scene, plan: Plan, layouts=MEASURED, runs: int = MICRO_RUNS) -> Dict[str, float]:
    """Seconds (CPU, single thread, best of ``runs``) to render ``scene`` at its own size in
    each layout, compile excluded; the layouts take turns so drift hits all alike."""
    from sdfc.runtime.library import Runtime

    from . import build
    from .frame import frame_spec

    rt = Runtime.load()
    s = scene.settings
    specs = {}
    for layout in layouts:
        cs = build.compile_scene(scene, plan.with_(layout=layout, width=1 if layout == "scalar" else plan.width))
        specs[layout] = (cs, frame_spec(cs, s.width, s.height))
    best = {layout: float("inf") for layout in layouts}
    for _ in range(runs):
        for layout in layouts:
            t0 = time.process_time()
            rt.render(specs[layout][1], threads=1)
            best[layout] = min(best[layout], time.process_time() - t0)
    return best


def measured_layout(scene: Scene, width: int, height: int, plan: Plan):
    """(layout, reasons): the fastest layout on a micro-image, from the cache if known."""
    width = width or scene.settings.width
    height = height or scene.settings.height
    path = decide_dir() / f"{decide_key(scene, width, height, plan)}.json"
    data = _read_cached(path)
    cached = data is not None
    if data is None:
        mw, mh = micro_size(width, height)
        times = time_layouts(scene.with_settings(width=mw, height=mh), plan)
        data = {"layout": min(times, key=times.get), "times": times, "micro": [mw, mh],
                "size": [width, height], "created": time.time()}
        _write_cached(path, data)
    times = data["times"]
    layout = data["layout"]
    mw, mh = data["micro"]
    line = ", ".join(f"{k} {v * 1e3:.1f} ms" for k, v in sorted(times.items(), key=lambda kv: kv[1]))
    how = f"cached in {path}" if cached else f"measured now, cached in {path}"
    return layout, [f"layout {layout}: fastest on a {mw}x{mh} micro-image ({line}); {how}"]
