"""Ray layout: W rays per vector op, the scene's distance inlined in the march loop.

Each packet of W consecutive rays of a batch marches until every lane has hit, left
tmax or run out of steps; the whole scene (every object, constants folded) is emitted
inline in the loop body, so a step costs no call. The march kernel ends with the shared
identify step; the shadow kernel exits a lane at its first occlusion.

Guarantees: a lane's result depends only on its own ray (packet boundaries never change
the image); lanes at index >= n are dead from the start; NaN directions end as misses.
"""
from __future__ import annotations

from llvmlite import ir

from . import abi_types as T
from .emit_common import (
    KernelConfig, any_lane, emit_identify, lane_iota, load_field, load_lanes, popcount, splat_i32, stats_add, store_lanes, to_f32, to_kernel_precision,
)
from .bounds import LEAF_SIZE, build_hierarchy
from .scene_sdf import emit_node, ir_name
from .vexpr import Lanes


def emit_scene_distance(e: Lanes, objects, cfg: KernelConfig, p, active=None):
    """min over every object. With ``cfg.cull``, clusters of the bounding hierarchy whose
    ball is no closer than the running minimum on every live lane are branched over;
    the minimum is exactly the same either way (compiler/bounds.py)."""
    if not cfg.cull or len(objects) <= LEAF_SIZE:
        d = float("inf")
        for obj in objects:
            d = e.min(d, emit_node(e, p, obj.node, cfg.camera, name=ir_name(obj.label)))
        return e.const(d)
    tree = build_hierarchy(objects, cfg.camera)
    if active is None:
        active = ir.Constant(e.mask_ty, [T.I1(1)] * e.width) if e.width > 1 else T.I1(1)
    return e.const(_emit_bounds_node(e, tree, cfg, p, e.const(float("inf")), active))


def _emit_bounds_node(e: Lanes, node, cfg, p, dmin, active):
    b = e.b
    for obj in node.objects:
        dmin = e.const(e.min(dmin, emit_node(e, p, obj.node, cfg.camera, name=ir_name(obj.label))))
    if not node.children:
        return dmin
    if node.ball is None:
        for child in node.children:
            dmin = _emit_bounds_node(e, child, cfg, p, dmin, active)
        return dmin
    c, r = node.ball
    bd = e.sub(e.length3(tuple(e.sub(p[i], c[i]) for i in range(3))), r, name="bound")
    need = b.and_(active, e.lt(bd, dmin))
    fn = b.function
    then_bb = fn.append_basic_block("cull.eval")
    merge_bb = fn.append_basic_block("cull.merge")
    before = b.block
    b.cbranch(any_lane(b, need, e.width), then_bb, merge_bb)
    b.position_at_end(then_bb)
    inner = dmin
    for child in node.children:
        inner = _emit_bounds_node(e, child, cfg, p, inner, active)
    after = b.block
    b.branch(merge_bb)
    b.position_at_end(merge_bb)
    ph = b.phi(e.ty, name="dmin")
    ph.add_incoming(dmin, before)
    ph.add_incoming(inner, after)
    return ph


class _Packet:
    """Loads of one packet of W rays from an sdfc_rays batch."""

    def __init__(self, e: Lanes, rays, base, width: int):
        b = e.b
        self.e, self.b, self.base, self.width = e, b, base, width
        self.arrays = {
            f: load_field(b, T.RAYS, T.RAYS_FIELDS, rays, f, T.PTR)
            for f in ("ox", "oy", "oz", "dx", "dy", "dz", "t", "tmax", "obj", "steps", "lowlane")
        }
        self.n = load_field(b, T.RAYS, T.RAYS_FIELDS, rays, "n", T.I32)

    def load(self, name):
        v = load_lanes(self.b, self.arrays[name], self.base, T.F32, self.width, name=name)
        return to_kernel_precision(self.e, self.b, v)

    def live(self):
        """Lanes whose index is < n."""
        b, w = self.b, self.width
        if w == 1:
            return b.icmp_signed("<", self.base, self.n)
        idx = b.add(splat_i32(b, self.base, w), lane_iota(w))
        return b.icmp_signed("<", idx, splat_i32(b, self.n, w))


def _count_iteration(e: Lanes, b, stats, active, width: int, n_objects: int):
    live = popcount(b, active, width)
    live64 = b.zext(live, T.I64)
    stats_add(b, stats, "steps", live64)
    stats_add(b, stats, "evals", b.mul(live64, T.I64(n_objects)))
    stats_add(b, stats, "packet_iters", T.I64(1))
    stats_add(b, stats, "lanes", T.I64(1), lane_index=live)


def emit_march_kernel(module: ir.Module, objects, cfg: KernelConfig, width: int, *, shadow: bool):
    """sdfc_march (first hit, identified) or sdfc_shadow (any hit, early exit)."""
    name = "sdfc_shadow" if shadow else "sdfc_march"
    fn = ir.Function(module, T.MARCH_FN, name=name)
    rays, stats = fn.args
    rays.name, stats.name = "rays", "stats"
    entry = fn.append_basic_block("entry")
    b = ir.IRBuilder(entry)
    e = Lanes(b, width, cfg.precision)
    n = load_field(b, T.RAYS, T.RAYS_FIELDS, rays, "n", T.I32)
    packet_bb = fn.append_basic_block("packet")
    march_bb = fn.append_basic_block("march")
    done_bb = fn.append_basic_block("packet.done")
    exit_bb = fn.append_basic_block("exit")
    b.cbranch(b.icmp_signed(">", n, T.I32(0)), packet_bb, exit_bb)

    # -- per packet: load rays ---------------------------------------------------
    b.position_at_end(packet_bb)
    base = b.phi(T.I32, name="base")
    base.add_incoming(T.I32(0), entry)
    pk = _Packet(e, rays, base, width)
    o = tuple(pk.load(f) for f in ("ox", "oy", "oz"))
    dvec = tuple(pk.load(f) for f in ("dx", "dy", "dz"))
    t0 = pk.load("t")
    tmax = pk.load("tmax")
    active0 = b.and_(pk.live(), e.lt(t0, tmax), name="active0")
    mty = e.mask_ty
    ity = T.I32 if width == 1 else ir.VectorType(T.I32, width)
    zero_i = ir.Constant(ity, 0) if width == 1 else ir.Constant(ity, [T.I32(0)] * width)
    false_m = ir.Constant(mty, 0) if width == 1 else ir.Constant(mty, [T.I1(0)] * width)
    b.cbranch(any_lane(b, active0, width), march_bb, done_bb)
    pre_bb = b.block

    # -- the march loop ----------------------------------------------------------
    b.position_at_end(march_bb)
    t = b.phi(e.ty, name="t")
    active = b.phi(mty, name="active")
    hit = b.phi(mty, name="hit")
    it = b.phi(T.I32, name="iter")
    steps = b.phi(ity, name="steps") if cfg.stats else None
    low = b.phi(mty, name="low") if cfg.stats else None
    p = tuple(e.fma(t, dvec[i], o[i]) for i in range(3))
    dist = emit_scene_distance(e, objects, cfg, p, active)
    thr = e.mul(t, cfg.hit_epsilon)
    close = e.le(dist, thr, name="close")
    newhit = b.and_(active, close)
    hit_n = b.or_(hit, newhit, name="hit.next")
    go = b.and_(active, b.not_(close))
    t_adv = e.add(t, dist)
    t_n = b.select(go, t_adv, t, name="t.next")
    active_n = b.and_(go, e.lt(t_n, tmax), name="active.next")
    it_n = b.add(it, T.I32(1), name="iter.next")
    if cfg.stats:
        _count_iteration(e, b, stats, active, width, len(objects))
        steps_n = b.add(steps, b.zext(active, ity) if width > 1 else b.zext(active, T.I32))
        quarter = T.I32(max(1, width // 4))
        is_low = b.icmp_unsigned("<=", popcount(b, active, width), quarter)
        low_n = b.or_(low, b.and_(active, b.select(is_low, ir.Constant(mty, [T.I1(1)] * width) if width > 1 else T.I1(1), false_m)))
    more = b.and_(any_lane(b, active_n, width), b.icmp_signed("<", it_n, T.I32(cfg.max_steps)))
    b.cbranch(more, march_bb, done_bb)
    loop_end = b.block

    t.add_incoming(t0, pre_bb)
    t.add_incoming(t_n, loop_end)
    active.add_incoming(active0, pre_bb)
    active.add_incoming(active_n, loop_end)
    hit.add_incoming(false_m, pre_bb)
    hit.add_incoming(hit_n, loop_end)
    it.add_incoming(T.I32(0), pre_bb)
    it.add_incoming(it_n, loop_end)
    if cfg.stats:
        steps.add_incoming(zero_i, pre_bb)
        steps.add_incoming(steps_n, loop_end)
        low.add_incoming(false_m, pre_bb)
        low.add_incoming(low_n, loop_end)

    # -- packet epilogue: results --------------------------------------------------
    b.position_at_end(done_bb)
    t_f = b.phi(e.ty, name="t.final")
    t_f.add_incoming(t0, pre_bb)
    t_f.add_incoming(t_n, loop_end)
    hit_f = b.phi(mty, name="hit.final")
    hit_f.add_incoming(false_m, pre_bb)
    hit_f.add_incoming(hit_n, loop_end)
    left = b.phi(mty, name="exhausted")  # still marching when the step cap ended the loop
    left.add_incoming(false_m, pre_bb)
    left.add_incoming(active_n, loop_end)
    if cfg.stats:
        steps_f = b.phi(ity, name="steps.final")
        steps_f.add_incoming(zero_i, pre_bb)
        steps_f.add_incoming(steps_n, loop_end)
        low_f = b.phi(mty, name="low.final")
        low_f.add_incoming(false_m, pre_bb)
        low_f.add_incoming(low_n, loop_end)
        stats_add(b, stats, "exhausted", b.zext(popcount(b, left, width), T.I64))
        store_lanes(b, steps_f, pk.arrays["steps"], base, T.I32)
        lty = T.I8 if width == 1 else ir.VectorType(T.I8, width)
        store_lanes(b, b.zext(low_f, lty), pk.arrays["lowlane"], base, T.I8)
    minus1 = ir.Constant(ity, -1) if width == 1 else ir.Constant(ity, [T.I32(-1)] * width)
    if shadow:
        # Occluded lanes report 0; an exhausted shadow ray counts as unoccluded.
        obj = b.select(hit_f, zero_i, minus1, name="occluder")
    else:
        found = b.or_(hit_f, left)
        pf = tuple(e.fma(t_f, dvec[i], o[i]) for i in range(3))
        ident = emit_identify(e, objects, cfg, pf, t_f, width) if objects else minus1
        obj = b.select(found, ident, minus1, name="obj")
        store_lanes(b, to_f32(e, b, t_f, width), pk.arrays["t"], base, T.F32)
    store_lanes(b, obj, pk.arrays["obj"], base, T.I32)
    base_n = b.add(base, T.I32(width), name="base.next")
    base.add_incoming(base_n, b.block)
    b.cbranch(b.icmp_signed("<", base_n, n), packet_bb, exit_bb)

    b.position_at_end(exit_bb)
    b.ret_void()
    return fn


def emit_eval_kernel(module: ir.Module, objects, cfg: KernelConfig, width: int, name: str = "sdfc_eval"):
    """Testing aid: scene distance at each point of an sdfc_points batch, written to nx."""
    fn = ir.Function(module, T.NORMAL_FN, name=name)
    pts = fn.args[0]
    entry = fn.append_basic_block("entry")
    b = ir.IRBuilder(entry)
    e = Lanes(b, width, cfg.precision)
    arr = {f: load_field(b, T.POINTS, T.POINTS_FIELDS, pts, f, T.PTR) for f in ("px", "py", "pz", "nx")}
    n = load_field(b, T.POINTS, T.POINTS_FIELDS, pts, "n", T.I32)
    loop = fn.append_basic_block("packet")
    exit_bb = fn.append_basic_block("exit")
    b.cbranch(b.icmp_signed(">", n, T.I32(0)), loop, exit_bb)
    b.position_at_end(loop)
    base = b.phi(T.I32, name="base")
    base.add_incoming(T.I32(0), entry)
    p = tuple(to_kernel_precision(e, b, load_lanes(b, arr[f], base, T.F32, width)) for f in ("px", "py", "pz"))
    d = emit_scene_distance(e, objects, cfg, p)
    store_lanes(b, to_f32(e, b, d, width), arr["nx"], base, T.F32)
    base_n = b.add(base, T.I32(width))
    base.add_incoming(base_n, b.block)
    b.cbranch(b.icmp_signed("<", base_n, n), loop, exit_bb)
    b.position_at_end(exit_bb)
    b.ret_void()
    return fn
