"""Object layout: one ray per evaluation, objects of one kind packed into the lanes of a vector.

Objects of a kind with at least ``Plan.object_min`` members are cut into packs of up to
W (spatially sorted first, so a pack is a compact cluster; a kind smaller than W gets
the narrowest power-of-two vector that holds it); a pack's parameters are per-lane
constant vectors, the ray's point is a splat, and the pack's distances are folded to
one by a shuffle tree. A short last pack repeats its last object in the spare lanes (a
duplicate never changes a minimum). Kinds with fewer objects, and CSG objects, are
evaluated one at a time under the ray layout's bounding hierarchy at W = 1.

Culling: every bounded pack has a bounding ball (compiler/bounds.py). All balls are
tested in one vector op per 8 packs; the pack of the nearest ball is evaluated first,
then every other pack whose ball is closer than that minimum. Skipping a pack whose ball
is no closer than the minimum leaves the minimum exactly unchanged, so t, step counts
and hits are those of every other layout.

One ray's march is a chain of dependent operations, so the kernel marches
RAYS_IN_FLIGHT consecutive rays side by side, each lane's evaluation emitted on its own
(their chains interleave in the core); a finished ray's lane skips its evaluation.

Each object's distance is the same sequence of IEEE operations as objects.py's (a lane
of an unrotated object inside a rotated pack multiplies by an identity matrix, which is
exact), so the distances agree with the ray layout's (bit for bit on the paper's scenes;
tests/compiler/test_layouts.py). The identify step is compiler/identify.py's rule with
each pack's lanes folded pairwise. Objects that are not code (object tables) come from
the object source's hooks (compiler/sources.py), after the packs.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Tuple

from llvmlite import ir

from sdfc.language.model import KINDS, Primitive
from sdfc.language.shapes import SHAPES

from . import abi_types as T
from . import segments, shapes
from .bounds import Ball, merge_balls, node_ball
from .emit_ray import _object_distance, emit_code_distance
from .identify import Identify, key_of
from .lanes import Lanes, cttz, hmin, mask_const, poison, skip_own, splat, stats_add
from .march import KernelConfig, Threshold, emit_march_kernel as emit_packet_kernel, emit_points_kernel
from .objects import LocalFrame, local_frame, local_point, plane_constants

# Rays marched side by side: one ray's step is a chain of dependent operations, so four
# interleaved chains keep the core busy (bench: 1.2-1.6x over one at a time).
RAYS_IN_FLIGHT = 4


@dataclass(frozen=True)
class Pack:
    """Up to ``width`` objects of one primitive kind, evaluated in one vector."""

    kind: str
    objects: tuple  # KernelObjects, 1..width of them
    width: int
    ball: Optional[Ball]  # None for planes: never culled


@dataclass(frozen=True)
class ObjectScene:
    """The compile-time arrangement of a scene for the object layout.

    ``always``: packs without a bounding ball (planes), evaluated every step;
    ``bounded``: (pack, ball) pairs, culled by their balls; ``singles`` are evaluated
    one at a time under the ray layout's bounding hierarchy.
    """

    packs: Tuple[Pack, ...]
    singles: tuple  # KernelObjects evaluated one at a time
    always: tuple
    bounded: tuple
    cull: bool
    width: int = 8  # the plan's width: widest pack

    def describe(self) -> str:
        kinds = {}
        for pk in self.packs:
            kinds.setdefault((pk.kind, pk.width), []).append(len(pk.objects))
        parts = [f"{k} {sum(v)} in {len(v)} pack(s) of {w}" for (k, w), v in kinds.items()]
        if self.singles:
            parts.append(f"{len(self.singles)} one at a time")
        return ", ".join(parts) or "no objects"


def _spatial_order(items):
    """(payload, ball) items in the leaf order of a median split, for compact packs."""
    if len(items) <= 1:
        return list(items)
    cs = [b[0] for _, b in items]
    spread = [max(c[i] for c in cs) - min(c[i] for c in cs) for i in range(3)]
    axis = spread.index(max(spread))
    items = sorted(items, key=lambda it: (it[1][0][axis], it[0].index))
    mid = len(items) // 2
    return _spatial_order(items[:mid]) + _spatial_order(items[mid:])


def _widened(ball: Ball) -> Ball:
    """Wider by a margin far above float rounding: the skip test errs towards evaluating."""
    c, r = ball
    return c, r * 1.001 + 1e-4 * (1.0 + max(abs(x) for x in c))


def pack_width(count: int, width: int) -> int:
    """Lanes per pack: the plan's width, or the narrowest power of two that holds a
    smaller kind. Fewer, fuller packs win: a one-ray march is latency-bound and every
    pack adds a fold of its lanes and a cull test to the step."""
    w = 2
    while w < count and w < width:
        w *= 2
    return min(w, width)


def plan_packs(objects, camera, width: int, object_min: int):
    """Packs of kinds with >= object_min objects (and width > 1); the rest one at a time.
    (object_min 1 packs even a lone object, duplicated: the tests' way into packs.)"""
    by_kind = {}
    for obj in objects:
        if isinstance(obj.node, Primitive):
            by_kind.setdefault(obj.kind, []).append(obj)
    packed = set()
    packs = []
    for kind in KINDS:
        group = by_kind.get(kind, [])
        if width < 2 or not group or len(group) < object_min:
            continue
        w = pack_width(len(group), width)
        if kind == "plane":
            ordered = group
        else:
            ordered = [o for o, _ in _spatial_order([(o, node_ball(o.node, camera)) for o in group])]
        for i in range(0, len(ordered), w):
            chunk = tuple(ordered[i:i + w])
            ball = None if kind == "plane" else _widened(merge_balls([node_ball(o.node, camera) for o in chunk]))
            packs.append(Pack(kind, chunk, w, ball))
            packed.update(o.index for o in chunk)
    singles = tuple(o for o in objects if o.index not in packed)
    return tuple(packs), singles


def object_scene(objects, camera, width: int, object_min: int, cull: bool = True) -> ObjectScene:
    """How ``objects`` (an object source's code objects) are packed and culled."""
    packs, singles = plan_packs(objects, camera, width, object_min)
    always = tuple(pk for pk in packs if pk.ball is None)
    bounded = tuple((pk, pk.ball) for pk in packs if pk.ball is not None)
    return ObjectScene(packs, singles, always, bounded, cull and len(bounded) > 1, width)




# -- emission ----------------------------------------------------------------------------

def _lanes(pack: Pack, width: int, f):
    objs = list(pack.objects) + [pack.objects[-1]] * (width - len(pack.objects))
    return tuple(f(o.node) for o in objs)


def emit_pack_distance(e: Lanes, p, pack: Pack, consts):
    """W distances of a pack at the splat point p: per lane, objects.emit_primitive's
    formula with that lane's constants (in the generic build, loaded from data as
    emit_primitive loads a lone object's)."""
    w = e.width
    kind = pack.kind
    camera = consts.camera
    name = f"sdfc.data.pack.{kind}"
    if kind == "sphere":
        c = [_lanes(pack, w, lambda n, i=i: n.transform.offset[i] - camera[i]) for i in range(3)]
        r = _lanes(pack, w, lambda n: n.params[0] * n.transform.scale)
        *c, r = consts.pack_rows(e, name, c + [r])
        d = shapes.sd_sphere(e, tuple(e.sub(p[i], c[i]) for i in range(3)), r)
        d.name = f"pack.{kind}"
        return d
    if kind == "plane":
        folded = _lanes(pack, w, lambda n: plane_constants(n, camera))
        nw = [tuple(k[0][j] for k in folded) for j in range(3)]
        off = tuple(k[1] for k in folded)
        *nw, off = consts.pack_rows(e, name, nw + [off])
        return shapes.sd_plane(e, p, tuple(nw), off)
    frames = _lanes(pack, w, lambda n: local_frame(n, camera))
    shift = [tuple(f.shift[i] for f in frames) for i in range(3)]
    scale = tuple(f.scale for f in frames)
    if consts.generic:
        vals = consts.pack_rows(e, name, [tuple(f.linear[k] for f in frames) for k in range(9)] + shift + [scale])
        m, shift, scale = vals[:9], vals[9:12], vals[12]
    elif all(f.plain for f in frames):
        m = None
    else:
        m = [tuple(f.linear[k] for f in frames) for k in range(9)]
    q = local_point(e, p, LocalFrame(m, shift, 1.0, m is None))
    n_consts = len(shapes.constants(kind, pack.objects[0].node.params))
    pr = [_lanes(pack, w, lambda n, k=k: shapes.constants(kind, n.params)[k]) for k in range(n_consts)]
    return e.mul(shapes.local_distance(e, q, kind, pr), scale, name=f"pack.{kind}")


class _Emitter:
    """Scalar and packed emitters on one builder, with the ray's point in every width.
    ``origin``: the ray's own object (an i32), left out where convex and p is outside it
    (compiler/emit_ray.py ``_object_distance``), in packs as in lone objects. ``cull``:
    the ray's segment culling (compiler/segments.py), in packs as in lone objects."""

    def __init__(self, e: Lanes, consts, p, widths, origin=None, cull=None):
        self.e1, self.consts, self.p, self.origin, self.cull = e, consts, p, origin, cull
        self._lanes = {}
        precision = "f32" if e.scalar == T.F32 else "f64"
        for w in sorted(widths):  # splat here, in a block that dominates every use
            ew = Lanes(e.b, w, precision)
            self._lanes[w] = (ew, tuple(splat(e.b, c, w) for c in p))

    def lanes(self, width: int):
        """(Lanes of this width, the point splat to it)."""
        return self._lanes[width]

    def distance(self, item):
        """(distance vector or scalar, width) of a pack or of one object."""
        if isinstance(item, Pack):
            ew, pw = self.lanes(item.width)

            def evaluate():
                d = ew.const(emit_pack_distance(ew, pw, item, self.consts))
                if self.origin is not None and SHAPES[item.kind].convex:
                    index = [o.index for o in item.objects] + [item.objects[-1].index] * (item.width - len(item.objects))
                    d = skip_own(ew, d, splat(ew.b, self.origin, item.width),
                                 ir.Constant(ir.VectorType(T.I32, item.width), [T.I32(i) for i in index]),
                                 f"pack.{item.kind}")
                return d

            return ew.const(segments.apply_pack(ew, self.cull, item, evaluate)), item.width
        return self.e1.const(_object_distance(self.e1, item, self.consts, self.p, self.origin, self.cull)), 1

    def nearest(self, item):
        """One item's smallest distance, as a scalar."""
        d, w = self.distance(item)
        return hmin(self.e1.b, d, w) if w > 1 else d


def _count(item) -> int:
    return len(item.objects) if isinstance(item, Pack) else 1


def _bits(b, mask, width: int, ity):
    return b.zext(b.bitcast(mask, ir.IntType(width)), ity)


def emit_object_distance(e: Lanes, scene: ObjectScene, source, cfg: KernelConfig, p, stats=None, origin=None,
                         cull=None):
    """The scene distance at one ray's point p (scalar operands), packs vectorized.

    Objects one at a time go through the ray layout's bounding hierarchy at W = 1 (so a
    scene without packs is the scalar layout); then unbounded packs (planes); then, with
    culling, the bounded packs: the nearest ball's first, then every other whose ball is
    closer than the minimum so far (all balls tested in one vector op per 8 packs).
    ``cull``: the ray's segment culling (compiler/segments.prepare_packs)."""
    b = e.b
    em = _Emitter(e, source.consts, p, {pk.width for pk in scene.packs} | ({_BALLS} if scene.cull else set()), origin,
                  cull)
    first = scene.always + (() if scene.cull else tuple(it for it, _ in scene.bounded))
    found = [(em.distance(item)) for item in first]
    if scene.singles:
        found.append((emit_code_distance(e, scene.singles, source.consts, cfg.cull, p, mask_const(e, True), stats,
                                         origin, cull), 1))
    dmin = _combine(e, found)
    n = sum(_count(item) for item in first)
    if stats is not None and n:
        stats_add(b, stats, "evals", T.I64(n))
    if scene.cull:
        dmin = _emit_dispatch(em, scene.bounded, dmin, stats)
    if cull is not None and cull.rows is not None:  # rows segment culled: the ray's own rows, as in every layout
        return source.add_ray_distance(e, p, dmin, mask_const(e, True), stats, origin, cull)
    return source.add_pack_distance(e, p, dmin, lambda n: pack_width(n, scene.width), stats, origin)


_BALLS = 8  # balls tested per vector op


def _emit_dispatch(em: _Emitter, bounded, dmin, stats):
    e, b = em.e1, em.e1.b
    el, pl = em.lanes(_BALLS)
    items = [it for it, _ in bounded]
    n = len(items)
    groups = (n + _BALLS - 1) // _BALLS
    ity = ir.IntType(max(32, 1 << (groups * _BALLS - 1).bit_length()))
    lbs = []
    for g in range(groups):
        balls = [ball for _, ball in bounded[g * _BALLS:(g + 1) * _BALLS]]
        pad = _BALLS - len(balls)
        c = [tuple(ball[0][i] for ball in balls) + (0.0,) * pad for i in range(3)]
        r = tuple(ball[1] for ball in balls) + (float("-inf"),) * pad  # padding: bound +inf
        lbs.append(el.sub(el.length3(tuple(el.sub(pl[i], c[i]) for i in range(3))), r, name="bound"))

    def below(d):
        """Bit i set where item i's ball is closer than d."""
        ds = splat(b, d, _BALLS)
        acc = None
        for g, lb in enumerate(lbs):
            m = _bits(b, el.lt(lb, ds), _BALLS, ity)
            m = b.shl(m, ity(g * _BALLS)) if g else m
            acc = m if acc is None else b.or_(acc, m)
        return acc

    # Nearest ball first: it most often holds the minimum, which then culls the rest.
    lb_all = lbs[0]
    for lb in lbs[1:]:
        lb_all = el.min(lb_all, lb)
    lb_min = splat(b, hmin(b, lb_all, _BALLS), _BALLS)
    nearest = None
    for g, lb in enumerate(lbs):
        m = _bits(b, b.fcmp_ordered("==", lb, lb_min), _BALLS, ity)
        m = b.shl(m, ity(g * _BALLS)) if g else m
        nearest = m if nearest is None else b.or_(nearest, m)
    first = cttz(b, nearest)
    fn = b.function
    # Phase 1: the nearest ball's item, through a switch.
    join_bb = fn.append_basic_block("cull.first")
    sw = b.switch(first, join_bb)
    incoming = [(dmin, b.block)]
    for i, item in enumerate(items):
        case_bb = fn.append_basic_block(f"cull.first{i}")
        sw.add_case(ity(i), case_bb)
        b.position_at_end(case_bb)
        _count_evals(b, stats, item)
        incoming.append((e.const(e.min(dmin, em.nearest(item))), b.block))
        b.branch(join_bb)
    b.position_at_end(join_bb)
    d1 = b.phi(e.ty, name="dmin.first")
    for v, bb in incoming:
        d1.add_incoming(v, bb)
    # Phase 2: every other item whose ball is closer than that; each test depends on
    # phase 1 only, so the items' evaluations overlap.
    todo = b.and_(below(d1), b.not_(b.shl(ity(1), first)))
    found = [(d1, 1)]
    for i, item in enumerate(items):
        then_bb = fn.append_basic_block(f"cull.item{i}")
        merge_bb = fn.append_basic_block(f"cull.merge{i}")
        before = b.block
        b.cbranch(b.icmp_unsigned("!=", b.and_(todo, ity(1 << i)), ity(0)), then_bb, merge_bb)
        b.position_at_end(then_bb)
        _count_evals(b, stats, item)
        d, w = em.distance(item)
        after = b.block
        b.branch(merge_bb)
        b.position_at_end(merge_bb)
        ph = b.phi(d.type, name="d.item")
        ph.add_incoming(em.lanes(w)[0].const(float("inf")) if w > 1 else e.const(float("inf")), before)
        ph.add_incoming(d, after)
        found.append((ph, w))
    return _combine(e, found)


def _count_evals(b, stats, item):
    if stats is not None:
        stats_add(b, stats, "evals", T.I64(_count(item)))


def _combine(e: Lanes, values):
    """Smallest of (value, width) distances: a balanced tree per width, one fold of the
    lanes per width, a balanced tree of the scalars (short dependency chains: one ray's
    march is latency-bound)."""
    b = e.b
    by_width = {}
    for v, w in values:
        by_width.setdefault(w, []).append(v)

    def tree(vs):
        while len(vs) > 1:
            vs = [b.select(b.fcmp_ordered("<", x, y), x, y) if y is not None else x
                  for x, y in zip(vs[0::2], vs[1::2] + [None])]
        return vs[0]

    scalars = []
    for w, vs in sorted(by_width.items()):
        v = tree([e.const(x) if w == 1 else x for x in vs])
        scalars.append(hmin(b, v, w) if w > 1 else v)
    return tree(scalars) if scalars else e.const(float("inf"))


def emit_identify_packed(e: Lanes, scene: ObjectScene, source, cfg: KernelConfig, p, t):
    """Hit object of one ray at p (compiler/identify.py's rule): each pack's lanes as
    states folded pairwise, the one-at-a-time objects added in order, then whatever the
    source adds (table rows)."""
    em = _Emitter(e, source.consts, p, {pk.width for pk in scene.packs})
    ident = Identify(e, e.mul(t, cfg.hit_epsilon))
    by_width = {}
    for pk in scene.packs:
        d, w = em.distance(pk)
        objs = list(pk.objects) + [pk.objects[-1]] * (w - len(pk.objects))
        keys = ir.Constant(ir.VectorType(T.I32, w), [T.I32(key_of(o)) for o in objs])
        leaf = ident.leaf(d, keys, w)
        by_width[w] = leaf if w not in by_width else ident.combine(by_width[w], leaf)
    state = None  # (combining with the empty state would compare constants)
    for w, lanes in sorted(by_width.items()):
        folded = ident.fold(lanes, w)
        state = folded if state is None else ident.combine(state, folded)
    state = state or ident.start()
    for obj in scene.singles:
        state = ident.add(state, em.distance(obj)[0], T.I32(key_of(obj)))
    return ident.result(source.add_identify(ident, state, p))


def emit_lanes_distance(e: Lanes, scene: ObjectScene, source, cfg: KernelConfig, p, active, stats=None,
                        origin=None, cull=None):
    """The scene distance for each of e.width rays in flight: every lane is one ray's own
    object-layout evaluation (its code emitted once per lane, so the rays' dependency
    chains interleave), skipped for lanes no longer marching. ``origin``: i32 lanes,
    each ray's own object (``_Emitter``); ``cull``: per lane, the ray's segment culling
    (compiler/segments.prepare_packs)."""
    if e.width == 1:
        return emit_object_distance(e, scene, source, cfg, p, stats, origin, None if cull is None else cull[0])
    b = e.b
    e1 = Lanes(b, 1, cfg.precision)
    out = poison(e.ty)
    fn = b.function
    for r in range(e.width):
        lane = T.I32(r)
        run_bb = fn.append_basic_block(f"ray{r}")
        join_bb = fn.append_basic_block(f"ray{r}.done")
        before = b.block
        b.cbranch(b.extract_element(active, lane), run_bb, join_bb)
        b.position_at_end(run_bb)
        d = emit_object_distance(e1, scene, source, cfg, tuple(b.extract_element(c, lane) for c in p), stats,
                                 None if origin is None else b.extract_element(origin, lane),
                                 None if cull is None else cull[r])
        after = b.block
        b.branch(join_bb)
        b.position_at_end(join_bb)
        ph = b.phi(e1.ty, name=f"d.ray{r}")
        ph.add_incoming(e1.const(float("inf")), before)
        ph.add_incoming(d, after)
        out = b.insert_element(out, ph, lane)
    return out


def emit_lanes_identify(e: Lanes, scene: ObjectScene, source, cfg: KernelConfig, p, t):
    """emit_identify_packed for each ray in flight."""
    if e.width == 1:
        return emit_identify_packed(e, scene, source, cfg, p, t)
    b = e.b
    e1 = Lanes(b, 1, cfg.precision)
    out = poison(ir.VectorType(T.I32, e.width))
    for r in range(e.width):
        lane = T.I32(r)
        pr = tuple(b.extract_element(c, lane) for c in p)
        out = b.insert_element(out, emit_identify_packed(e1, scene, source, cfg, pr, b.extract_element(t, lane)),
                               lane)
    return out


def emit_march_kernel(module: ir.Module, source, cfg: KernelConfig, plan, *, shadow: bool):
    """sdfc_march or sdfc_shadow: RAYS_IN_FLIGHT rays side by side, packs of
    ``plan.width`` objects each."""
    scene = object_scene(source.code, source.camera, plan.width, plan.object_min, cfg.cull)

    def distance(e, p, active, stats, origin=None, cull=None):
        return emit_lanes_distance(e, scene, source, cfg, p, active, stats, origin, cull)

    def identify(e, p, t):
        return emit_lanes_identify(e, scene, source, cfg, p, t)

    return emit_packet_kernel(module, cfg, RAYS_IN_FLIGHT, shadow=shadow, distance=distance,
                              identify=identify if source.objects else None, packets=False,
                              prepare=segment_prepare(scene, source, cfg, shadow))


def segment_prepare(scene: ObjectScene, source, cfg: KernelConfig, shadow: bool):
    """The object layout's per-march segment culling (compiler/segments.py), or None
    when the kernel has none (the plan's off, a soft-shadow march)."""
    if not segments.wanted(cfg, shadow):
        return None
    return lambda e, ray: segments.prepare_packs(e, ray, scene.singles, scene.packs, source,
                                                 Threshold(cfg.hit_epsilon), exact=cfg.plane_steps)


def emit_eval_kernel(module: ir.Module, source, cfg: KernelConfig, plan, name: str = "sdfc_eval"):
    """Testing aid: scene distance at each point, one point at a time, packs vectorized."""
    scene = object_scene(source.code, source.camera, plan.width, plan.object_min, cfg.cull)
    return emit_points_kernel(module, name, 1, cfg.precision,
                              lambda e, p: emit_object_distance(e, scene, source, cfg, p))
