"""Mixed layout: ray packets that hand their last few rays to the object layout.

A packet of W rays marches as in the ray layout while more than ``Plan.mixed_threshold``
lanes are live; once it is down to that many, the remaining rays are gathered into one
object-layout march of that many rays side by side (packs of objects in the lanes,
compiler/emit_object.py), each continuing from exactly where it stopped: same t, same
iteration count toward max_steps, same thresholds, and distances that agree with the
packet's. So the image does not depend on where, or whether, the hand-over happened.
The results are scattered back and the packet is identified as in the ray layout.

Counters: lanes[k] counts packet iterations with k live lanes (never <= threshold, those
are handed over); packet_iters also counts the hand-over marches' iterations, so
packet_iters - sum(lanes) is the work done in object layout. A handed-over ray reports
lowlane = 1 (it was in a packet at <= threshold live lanes).
"""
from __future__ import annotations

from llvmlite import ir

from . import abi_types as T
from . import segments
from .emit_object import emit_lanes_distance, object_scene, segment_prepare
from .emit_ray import emit_scene_distance
from .lanes import Lanes, cttz, mask_bits, mask_const, poison, popcount

from .march import KernelConfig, MarchState, RayLanes, emit_march_kernel as emit_packet_kernel, emit_march_loop


def emit_handover(e: Lanes, cfg: KernelConfig, ray: RayLanes, end: MarchState, stats, distance, slots: int,
                  prepare=None):
    """Finish the lanes a packet left active before the step cap (at most ``slots`` of
    them): gather them into a march of ``slots`` rays in flight with ``distance`` (the
    object layout's per-ray distance), then scatter the results back, so the packet's
    state is as if they had been marched in it. ``prepare(es, sub)``: the segment
    culling of the gathered rays, when the packet had one (the same per-ray tests, so
    a ray keeps the same objects after the hand-over as before)."""
    b = e.b
    todo = b.select(b.icmp_signed("<", end.it, T.I32(cfg.max_steps)), end.active, mask_const(e, False))
    bits0 = mask_bits(b, todo, e.width)
    fn = b.function
    run_bb = fn.append_basic_block("handover")
    done_bb = fn.append_basic_block("handover.done")
    pre_bb = b.block
    b.cbranch(b.icmp_unsigned("!=", bits0, T.I32(0)), run_bb, done_bb)

    b.position_at_end(run_bb)
    es = Lanes(b, slots, cfg.precision)
    lanes, valid = [], []
    bits = bits0
    for _ in range(slots):
        ok = b.icmp_unsigned("!=", bits, T.I32(0))
        lanes.append(b.select(ok, cttz(b, bits), T.I32(0)))  # an empty slot reads lane 0, unused
        valid.append(ok)
        bits = b.and_(bits, b.sub(bits, T.I32(1)))

    def gather(v, ty):
        if slots == 1:
            return b.extract_element(v, lanes[0])
        out = poison(ir.VectorType(ty, slots))
        for j, lane in enumerate(lanes):
            out = b.insert_element(out, b.extract_element(v, lane), T.I32(j))
        return out

    sty = e.scalar
    if slots == 1:
        active = valid[0]
    else:
        active = poison(es.mask_ty)
        for j, ok in enumerate(valid):
            active = b.insert_element(active, ok, T.I32(j))
    sub = RayLanes(tuple(gather(v, sty) for v in ray.o), tuple(gather(v, sty) for v in ray.d), gather(ray.tmax, sty))
    if ray.soft is not None:  # a soft-shadow march: its softness and penumbra go along
        sub.soft, sub.soft_thr = gather(ray.soft, sty), gather(ray.soft_thr, sty)
    if ray.origin is not None:  # each ray's own object (Plan.skip_origin) goes along too
        sub.origin = gather(ray.origin, T.I32)
    if ray.cull is not None and prepare is not None:
        sub.live = active
        sub.cull = prepare(es, sub)
    start = MarchState(gather(end.t, sty), active, mask_const(es, False), end.it,
                       gather(end.steps, T.I32) if end.steps is not None else None,
                       mask_const(es, False) if end.low is not None else None,
                       gather(end.pen, sty) if end.pen is not None else None,
                       *((gather(v, sty) for v in (end.step, end.dprev, end.omega)) if end.omega is not None
                         else ()))
    fin = emit_march_loop(es, cfg, sub, start, distance, stats, packets=False)

    def scatter(packet_v, slot_v):
        for j, (lane, ok) in enumerate(zip(lanes, valid)):
            x = slot_v if slots == 1 else b.extract_element(slot_v, T.I32(j))
            packet_v = b.select(ok, b.insert_element(packet_v, x, lane), packet_v)
        return packet_v

    out = {"t": scatter(end.t, fin.t), "active": scatter(end.active, fin.active), "hit": scatter(end.hit, fin.hit)}
    if end.steps is not None:
        out["steps"] = scatter(end.steps, fin.steps)
    if end.pen is not None:
        out["pen"] = scatter(end.pen, fin.pen)
    if end.omega is not None:  # over-relaxation: the gathered rays' step state goes back too
        for k in ("step", "dprev", "omega"):
            out[k] = scatter(getattr(end, k), getattr(fin, k))
    if end.low is not None:  # a handed-over ray sat in a packet at <= threshold live lanes
        out["low"] = b.or_(end.low, todo)
    after_bb = b.block
    b.branch(done_bb)

    b.position_at_end(done_bb)
    res = {}
    for k, v in out.items():
        ph = b.phi(v.type, name=f"{k}.packet")
        ph.add_incoming(getattr(end, k), pre_bb)
        ph.add_incoming(v, after_bb)
        res[k] = ph
    return MarchState(res["t"], res["active"], res["hit"], end.it, res.get("steps"), res.get("low"), res.get("pen"),
                      res.get("step"), res.get("dprev"), res.get("omega"))


def emit_march_kernel(module: ir.Module, source, cfg: KernelConfig, plan, *, shadow: bool):
    """sdfc_march or sdfc_shadow: packets of ``plan.width`` rays, hand-over at <=
    ``plan.mixed_threshold`` live lanes."""
    width, threshold = plan.width, plan.mixed_threshold
    scene = object_scene(source.code, source.camera, width, plan.object_min, cfg.cull)

    def packet_distance(e, p, active, stats, origin=None, cull=None):
        return emit_scene_distance(e, source, cfg, p, active, stats, origin, cull)

    def ray_distance(e, p, active, stats, origin=None, cull=None):
        return emit_lanes_distance(e, scene, source, cfg, p, active, stats, origin, cull)

    def identify(e, p, t):
        return source.identify(e, p, t, cfg.hit_epsilon)

    def keep_going(e, m):
        return e.b.icmp_unsigned(">", popcount(e.b, m, e.width), T.I32(threshold))

    ray_prepare = segment_prepare(scene, source, cfg, shadow)

    def handover(e, ray, end, stats):
        return emit_handover(e, cfg, ray, end, stats, ray_distance, max(1, min(threshold, width)), ray_prepare)

    def packet_prepare(e, ray):
        return segments.prepare(e, ray, source, ray.threshold, exact=cfg.plane_steps)

    return emit_packet_kernel(module, cfg, width, shadow=shadow, distance=packet_distance,
                              identify=identify if source.objects else None, handover=handover,
                              keep_going=keep_going, prepare=packet_prepare if ray_prepare else None)
