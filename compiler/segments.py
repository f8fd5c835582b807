"""Segment culling: per ray, the objects its whole segment stays clear of are left out.

A ray marches over t in [t_start, tmax], so it can only ever be stopped by an object
that comes within its hit threshold (hit_epsilon t <= hit_epsilon tmax) somewhere on the
segment o + [0, tmax] d. Before a packet marches, each code object's bound is tested
against each lane's segment:

- a ball (c, R) with d(p) >= |p - c| - R (compiler/bounds.py): the object can matter
  only if the segment's distance to c is at most R + the threshold;
- a plane's half-space (d = n . p - off, linear along the ray): only if its smaller end
  value is at most the threshold.

An object no lane of the packet needs is branched over for the whole march (one uniform
branch per object and step, decided before the loop); on the lanes that do not need it
while others do, its distance is +inf. Each lane's distance is then the distance of the
scene without the objects its own ray cannot reach, which is a valid sphere tracing of
that smaller scene: the ray stops on the same surface, with larger steps on the way,
and its t can move within the hit threshold, as with cone starts (docs/numerics.md). A
lane's result depends only on its own ray, never on its packet.

The bounds are widened (``bounds.widen``) and the threshold taken at tmax with a factor
of two, far above f32 rounding of the test, so the test errs on the side of keeping.
Objects with per-frame parameters (animation slots) or a generic build, and shapes with
no bound, are always kept.

Table rows (compiler/tables.py) are culled by the leaves of their hierarchy: a lane
keeps the rows of every leaf whose box, grown by the same threshold, its segment meets
on the whole path from the root (``SceneTables.prepare_rows``), and a step then tests
only those leaves, so a march near a few objects costs what they cost, whatever the
table's size. Leaf boxes hold the rows' balls, so what is left out stays farther than
the threshold, as above.

Plane steps (Plan.plane_steps): the same pass gives every plane a ray keeps the factor
1 / -(n . d) (+inf where the ray runs parallel or away, ``emit_along``), and ``apply``
turns the plane's value v > 0 at a march point into v times it, the exact distance to the
plane along the ray (``along_ray``): at least the plane's distance, so still a safe step,
and one that lands on the plane instead of sphere tracing down to it (docs/numerics.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, Optional

from llvmlite import ir

from sdfc.language.model import Primitive

from .bounds import widen
from .lanes import Lanes, any_lane, emit_if, mask_const, splat
from .march import RayLanes, Threshold
from .objects import plane_constants

#: The threshold an object must stay clear of, in hit thresholds at tmax.
THRESHOLD_FACTOR = 2.0


@dataclass
class SegmentCull:
    """One march's segment culling. ``keep``/``any``: per code object index, the lanes
    (rays) whose segment may meet it and whether any does; ``packs``: per object-layout
    pack (by id), the pack's lanes (objects) one ray may meet, whether any, and for a
    pack of planes with plane steps their ``along`` lanes (else None)."""

    keep: Dict[int, object] = field(default_factory=dict)
    any: Dict[int, object] = field(default_factory=dict)
    packs: Dict[int, tuple] = field(default_factory=dict)
    #: table rows: the object source's ``prepare_rows`` (compiler/tables.py), or None
    rows: object = None
    #: per plane (code object index): lanes of 1 / -(n . d), the factor that turns the
    #: plane's value at a point into the exact distance along the ray to the plane (+inf
    #: where the ray runs parallel or away)
    along: Dict[int, object] = field(default_factory=dict)


def object_bound(obj, consts):
    """("ball", c, R) or ("half", n, off, slack) for a code object with folded
    constants, or None (always kept)."""
    from sdfc.language.bounds import node_ball

    node = obj.node
    if consts.generic or not _folded(node, consts):
        return None
    if isinstance(node, Primitive) and node.kind == "plane":
        nw, off = plane_constants(node, consts.camera)
        return "half", nw, off, 1e-4 * (1.0 + abs(off))
    ball = node_ball(node, consts.camera)
    if ball is None:
        return None
    c, r = widen(ball)
    return "ball", c, r


def _folded(node, consts) -> bool:
    if isinstance(node, Primitive):
        return consts.folded(node)
    return all(_folded(k, consts) for k in node.children)


def clearance(e: Lanes, tmax, threshold: Threshold):
    """What an object must stay clear of along a ray: THRESHOLD_FACTOR thresholds at
    tmax (once per ray: no pass after the emitters merges repeated arithmetic). In the
    merged march/shadow body, the kind's (each made as its kernel of its own made it)."""
    return e.mul(tmax, threshold.lanes(e, lambda x: x * THRESHOLD_FACTOR))


def emit_keep(e: Lanes, o, d, tmax, bound, thr, widen=None):
    """Lanes whose segment o + [0, tmax] d may come within ``thr`` (``clearance``) of
    the bound's object (NaN rays: kept). The bound's numbers are floats, or per-lane
    tuples (a pack's objects, one per lane, against one ray splat). ``widen``: lanes of
    a distance every bound is widened by (a cone's radius at tmax; sdfc_cone)."""
    b = e.b
    if bound[0] == "half":
        _, nw, off, slack = bound
        at_o = e.sub(e.dot3(nw, o), off)
        low = e.add(at_o, e.min(e.mul(e.dot3(nw, d), tmax), 0.0))
        if widen is not None:  # the plane's value is |n| times the distance (shapes.sd_plane)
            low = e.sub(low, e.mul(widen, math.sqrt(sum(x * x for x in nw)) * 1.001))
        clear = b.fcmp_ordered(">", e.const(low), e.const(e.add(thr, slack)))
        return b.not_(clear, name="seg.keep")
    _, c, r = bound
    v = tuple(e.sub(c[i], o[i]) for i in range(3))
    s = e.min(e.max(e.dot3(v, d), 0.0), tmax)
    q = tuple(e.sub(v[i], e.mul(s, d[i])) for i in range(3))
    reach = e.add(thr, r)
    if widen is not None:
        reach = e.add(reach, widen)
    clear = b.fcmp_ordered(">", e.const(e.dot3(q, q)), e.const(e.mul(reach, reach)))
    return b.not_(clear, name="seg.keep")


def emit_along(e: Lanes, d, nw):
    """Lanes of 1 / -(n . d) where the ray runs towards the plane (n . d < 0), else +inf."""
    b = e.b
    nd = e.dot3(nw, d)
    towards = b.fcmp_ordered("<", e.const(nd), e.const(0.0))
    return b.select(towards, e.const(e.div(-1.0, nd)), e.const(float("inf")), name="plane.along")


def along_ray(e: Lanes, d, f):
    """A plane's value d at a point made the exact distance to it along the ray: d f
    where d > 0 (d <= 0: a hit, as it was; never 0 x inf)."""
    b = e.b
    d = e.const(d)
    return b.select(b.fcmp_ordered(">", d, e.const(0.0)), e.const(e.mul(d, f)), d, name="plane.step")


def prepare(e: Lanes, ray, source, threshold: Threshold, exact: bool = False) -> SegmentCull:
    """The keep lanes of every boundable code object of the object source for the rays
    of ``ray`` (one per lane), and the source's culling of the rest (table rows:
    ``prepare_rows``; only lanes of ``ray.live`` can need anything). ``exact``: also
    each plane's ``along`` factor (Plan.plane_steps; never for cones)."""
    out = SegmentCull()
    exact = exact and ray.widen is None
    thr = None
    for obj in source.code:
        bound = object_bound(obj, source.consts)
        if bound is None:
            continue
        thr = thr if thr is not None else clearance(e, ray.tmax, threshold)
        keep = emit_keep(e, ray.o, ray.d, ray.tmax, bound, thr, ray.widen)
        out.keep[obj.index] = keep
        out.any[obj.index] = any_lane(e.b, keep, e.width)
        if exact and bound[0] == "half":
            out.along[obj.index] = emit_along(e, ray.d, bound[1])
    out.rows = _rows(e, ray, source, threshold, thr, ray.live)
    return out


def _rows(e: Lanes, ray, source, threshold: Threshold, thr, live):
    if not source.rows_culled:
        return None
    thr = thr if thr is not None else clearance(e, ray.tmax, threshold)
    reach = thr if ray.widen is None else e.add(thr, ray.widen)
    return source.prepare_rows(e, ray, reach, live if live is not None else mask_const(e, True))


def prepare_packs(e: Lanes, ray, singles, packs, source, threshold: Threshold, exact: bool = False):
    """For the object layout: per ray (lane of ``ray``), a SegmentCull of its lone
    objects (scalars), of its packs (vectors over the pack's objects, padded as the
    pack is) and of the source's rows (``prepare``'s at one lane). The same tests as
    ``prepare`` on the same numbers, so a ray keeps the same objects in every layout
    (and, with ``exact``, steps to planes by the same factors)."""
    b = e.b
    consts = source.consts
    precision = "f32" if isinstance(e.scalar, ir.FloatType) else "f64"
    e1 = Lanes(b, 1, precision)
    lone = [(obj.index, bd) for obj in singles for bd in (object_bound(obj, consts),) if bd is not None]
    packed = [(pk, bd) for pk in packs for bd in (_pack_bound(pk, consts),) if bd is not None]
    out = []
    for lane in range(e.width):
        def pick(v):
            return v if e.width == 1 else b.extract_element(v, ir.IntType(32)(lane))

        o, d, tmax = tuple(pick(v) for v in ray.o), tuple(pick(v) for v in ray.d), pick(ray.tmax)
        thr = clearance(e1, tmax, threshold)
        one = SegmentCull()
        one.rows = _rows(e1, RayLanes(o, d, tmax), source, threshold, thr,
                         None if ray.live is None else pick(ray.live))
        for index, bound in lone:
            one.keep[index] = one.any[index] = emit_keep(e1, o, d, tmax, bound, thr)
            if exact and bound[0] == "half":
                one.along[index] = emit_along(e1, d, bound[1])
        for pk, bound in packed:
            ew = Lanes(b, pk.width, precision)
            sp = lambda v: splat(b, v, pk.width)  # noqa: E731
            keep = emit_keep(ew, tuple(map(sp, o)), tuple(map(sp, d)), sp(tmax), bound, sp(thr))
            # with plane steps, a pack of planes' factors too: lanes are its planes, for this ray
            along = emit_along(ew, tuple(map(sp, d)), bound[1]) if exact and bound[0] == "half" else None
            one.packs[id(pk)] = (keep, any_lane(b, keep, pk.width), along)
        out.append(one)
    return out


def _pack_bound(pk, consts):
    """A pack's bound: its objects' (``object_bound``) as per-lane tuples, padded as the
    pack is; None if any of them has none."""
    bounds = [object_bound(ob, consts) for ob in pk.objects]
    if any(bd is None for bd in bounds):
        return None
    bounds += [bounds[-1]] * (pk.width - len(bounds))
    lanes = tuple(bd[1:] for bd in bounds)
    per_lane = tuple(tuple(x[k] for x in lanes) for k in range(len(lanes[0])))
    if bounds[0][0] == "half":
        return "half", tuple(tuple(n[j] for n in per_lane[0]) for j in range(3)), per_lane[1], per_lane[2]
    return "ball", tuple(tuple(x[j] for x in per_lane[0]) for j in range(3)), per_lane[1]


def wanted(cfg, shadow: bool) -> bool:
    """Whether a march kernel of ``cfg`` culls by segment: the plan's on, and it is not
    the soft-shadow kernel (its penumbra estimate reads the near misses)."""
    return cfg.segment_cull and not (shadow and cfg.soft)


def apply(e: Lanes, cull: Optional[SegmentCull], index: int, evaluate):
    """``evaluate()`` (the object's distance lanes), left out where the lane's segment
    cannot reach it: +inf there, and not evaluated at all when no lane needs it."""
    if cull is None or index not in cull.keep:
        return evaluate()
    f = cull.along.get(index)
    if f is not None:
        plain = evaluate
        evaluate = lambda: along_ray(e, plain(), f)  # noqa: E731
    return _masked(e, cull.keep[index], cull.any[index], evaluate)


def apply_pack(e: Lanes, cull: Optional[SegmentCull], pack, evaluate):
    """``apply`` for an object-layout pack: its lanes are objects, of one ray."""
    if cull is None or id(pack) not in cull.packs:
        return evaluate()
    keep, anyone, f = cull.packs[id(pack)]
    if f is not None:
        plain = evaluate
        evaluate = lambda: along_ray(e, plain(), f)  # noqa: E731
    return _masked(e, keep, anyone, evaluate)


def _masked(e: Lanes, keep, anyone, evaluate):
    b = e.b
    inf = e.const(float("inf"))

    def then(vals):
        d = e.const(evaluate())
        return [d if keep is anyone else b.select(keep, d, inf)]

    return emit_if(b, anyone, [inf], then, "seg")[0]
