"""Mixed layout: ray packets that hand their last few rays to the object layout.

A packet of W rays marches as in the ray layout while more than ``Plan.mixed_threshold``
lanes are live; once it is down to that many, each remaining ray continues alone in the
object layout (packs of objects in the lanes) from exactly where it stopped: same t,
same iteration count toward max_steps, same thresholds, and distances that agree bit
for bit with the packet's (compiler/emit_object.py). So the image does not depend on
where, or whether, the hand-over happened. The packet is identified as in the ray
layout, once every lane is done.

Counters: lanes[k] counts packet iterations with k live lanes (never <= threshold, those
are handed over); packet_iters also counts the handed-over rays' one-ray iterations, so
packet_iters - sum(lanes) is the work done in object layout. A handed-over ray reports
lowlane = 1 (it was in a packet at <= threshold live lanes).
"""
from __future__ import annotations

from llvmlite import ir

from . import abi_types as T
from .emit_common import (
    KernelConfig, MarchState, RayLanes, emit_identify, emit_march_kernel as emit_packet_kernel, emit_march_loop,
    mask_bits, mask_const, popcount,
)
from .emit_object import emit_object_distance, object_scene
from .emit_ray import emit_scene_distance
from .vexpr import Lanes


def _cttz(b):
    module = b.module
    name = "llvm.cttz.i32"
    if name in module.globals:
        return module.globals[name]
    return ir.Function(module, ir.FunctionType(T.I32, [T.I32, T.I1]), name=name)


def emit_handover(e: Lanes, cfg: KernelConfig, ray: RayLanes, end: MarchState, stats, distance):
    """Finish, one at a time, the lanes a packet left active before the step cap, with
    ``distance`` (one ray's scene distance); returns the packet's state as if they had
    been marched in it."""
    b = e.b
    w = e.width
    todo = b.select(b.icmp_signed("<", end.it, T.I32(cfg.max_steps)), end.active, mask_const(e, False))
    bits0 = mask_bits(b, todo, w)
    fn = b.function
    loop_bb = fn.append_basic_block("handover")
    done_bb = fn.append_basic_block("handover.done")
    pre_bb = b.block
    b.cbranch(b.icmp_unsigned("!=", bits0, T.I32(0)), loop_bb, done_bb)

    b.position_at_end(loop_bb)
    bits = b.phi(T.I32, name="todo")
    vals = {"t": end.t, "active": end.active, "hit": end.hit, "steps": end.steps, "low": end.low}
    phis = {k: b.phi(v.type, name=f"{k}.h") for k, v in vals.items() if v is not None}
    lane = b.call(_cttz(b), [bits, T.I1(1)], name="lane")
    e1 = Lanes(b, 1, cfg.precision)
    one = RayLanes(tuple(b.extract_element(v, lane) for v in ray.o), tuple(b.extract_element(v, lane) for v in ray.d),
                   b.extract_element(ray.tmax, lane))
    start = MarchState(b.extract_element(phis["t"], lane), T.I1(1), T.I1(0), end.it,
                       b.extract_element(phis["steps"], lane) if "steps" in phis else None,
                       T.I1(0) if "low" in phis else None)
    fin = emit_march_loop(e1, cfg, one, start, distance, stats, count_lanes=False)
    out = {"t": fin.t, "active": fin.active, "hit": fin.hit, "steps": fin.steps, "low": T.I1(1)}
    nxt = {k: b.insert_element(phis[k], out[k], lane) for k in phis}
    bits_n = b.and_(bits, b.sub(bits, T.I32(1)))
    end_bb = b.block
    b.cbranch(b.icmp_unsigned("!=", bits_n, T.I32(0)), loop_bb, done_bb)
    bits.add_incoming(bits0, pre_bb)
    bits.add_incoming(bits_n, end_bb)
    for k, ph in phis.items():
        ph.add_incoming(vals[k], pre_bb)
        ph.add_incoming(nxt[k], end_bb)

    b.position_at_end(done_bb)
    res = {}
    for k, ph in phis.items():
        m = b.phi(ph.type, name=f"{k}.packet")
        m.add_incoming(vals[k], pre_bb)
        m.add_incoming(nxt[k], end_bb)
        res[k] = m
    return MarchState(res["t"], res["active"], res["hit"], end.it, res.get("steps"), res.get("low"))


def emit_march_kernel(module: ir.Module, objects, cfg: KernelConfig, width: int, threshold: int,
                      object_min: int, *, shadow: bool):
    """sdfc_march or sdfc_shadow: packets of ``width`` rays, hand-over at <= threshold live."""
    scene = object_scene(objects, cfg.camera, width, object_min, cfg.cull)

    def packet_distance(e, p, active, stats):
        return emit_scene_distance(e, objects, cfg, p, active, stats)

    def ray_distance(e, p, active, stats):
        return emit_object_distance(e, scene, cfg, p, stats)

    def identify(e, p, t):
        return emit_identify(e, objects, cfg, p, t, e.width)

    def keep_going(e, m):
        return e.b.icmp_unsigned(">", popcount(e.b, m, e.width), T.I32(threshold))

    def handover(e, ray, end, stats):
        return emit_handover(e, cfg, ray, end, stats, ray_distance)

    return emit_packet_kernel(module, cfg, width, shadow=shadow, distance=packet_distance,
                              identify=identify if objects else None, handover=handover,
                              keep_going=keep_going)
