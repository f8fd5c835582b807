"""Ray layout: W rays per vector op, the scene's distance inlined in the march loop.

Each packet of W consecutive rays of a batch marches until every lane has hit, left
tmax or run out of steps; the object source's code objects (every object, constants
folded) are emitted inline in the loop body under the exact bounding hierarchy, so a
step costs no call, and the source adds what is not code (compiler/sources.py). The
march kernel ends with the source's identify step; the shadow kernel exits a lane at
its first occlusion. The loop itself is compiler/march.py's, shared by every layout.

Guarantees: a lane's result depends only on its own ray (packet boundaries never change
the image); lanes at index >= n are dead from the start; NaN directions end as misses.
"""
from __future__ import annotations

from llvmlite import ir

from sdfc.language.model import convex

from .bounds import LEAF_SIZE, build_hierarchy
from .lanes import Lanes, any_lane, count_evals, emit_if, int_const, mask_const, skip_own
from .march import CONE_MARGIN, KernelConfig, Threshold, emit_cone_kernel as emit_cone, emit_march_kernel as emit_packet_kernel, \
    emit_points_kernel
from .objects import emit_node, ir_name
from . import segments



def emit_scene_distance(e: Lanes, source, cfg: KernelConfig, p, active=None, stats=None, origin=None, cull=None):
    """min over every object of the source at p, for e.width rays: the code objects
    inline (``emit_code_distance``), then what the source adds (tables: their walk).
    ``origin``: i32 lanes, each ray's own object, left out where convex (code and rows).
    ``cull``: the packet's segment culling of code objects (compiler/segments.py)."""
    if active is None:
        active = mask_const(e, True)
    d = emit_code_distance(e, source.code, source.consts, cfg.cull, p, active, stats, origin, cull)
    return source.add_ray_distance(e, p, d, active, stats, origin, cull)


def _object_distance(e: Lanes, obj, consts, p, origin, cull=None):
    """One code object's distance at p; +inf on the lanes whose ray is cast from it, when
    it is convex and p is outside it (d > 0): such a ray left it outwards and never
    meets it again. A ray that starts inside its object (a camera inside a solid: the
    'hit' is at t_start, not on the surface) keeps it, and is occluded as before.
    ``cull``: +inf, and no evaluation, where the ray's segment cannot reach it."""
    def evaluate():
        d = emit_node(e, p, obj.node, consts, name=ir_name(obj.label))
        if origin is None or not convex(obj.node):
            return d
        return skip_own(e, d, origin, int_const(e.width, obj.index), ir_name(obj.label))

    return segments.apply(e, cull, obj.index, evaluate)


def emit_code_distance(e: Lanes, objects, consts, cull: bool, p, active, stats=None, origin=None, segs=None):
    """min over ``objects``, emitted as code. With ``cull``, clusters of the bounding
    hierarchy whose ball is no closer than the running minimum on every live lane are
    branched over; the minimum is exactly the same either way (compiler/bounds.py).
    With ``stats``, evals grows by live lanes x objects actually evaluated. ``origin``:
    ``_object_distance``; ``segs``: the packet's segment culling."""
    if not cull or len(objects) <= LEAF_SIZE:
        d = float("inf")
        for obj in objects:
            d = e.min(d, _object_distance(e, obj, consts, p, origin, segs))
        _count(e, stats, active, objects, segs)
        return e.const(d)
    tree = build_hierarchy(objects, consts.camera)
    return e.const(_emit_bounds_node(e, tree, consts, p, e.const(float("inf")), active, stats, origin, segs))


def _count(e: Lanes, stats, active, objects, segs):
    """Evaluations: live lanes x objects, without those segment culling branched over."""
    if stats is None:
        return
    if segs is None:
        count_evals(e.b, stats, active, e.width, len(objects))
        return
    for obj in objects:
        if obj.index in segs.any:
            emit_if(e.b, segs.any[obj.index], [], lambda v: count_evals(e.b, stats, active, e.width, 1) or [],
                    "seg.count")
        else:
            count_evals(e.b, stats, active, e.width, 1)


def _emit_bounds_node(e: Lanes, node, consts, p, dmin, active, stats, origin=None, segs=None):
    b = e.b
    for obj in node.objects:
        dmin = e.const(e.min(dmin, _object_distance(e, obj, consts, p, origin, segs)))
    _count(e, stats, active, node.objects, segs)
    if not node.children:
        return dmin
    if node.ball is None:
        for child in node.children:
            dmin = _emit_bounds_node(e, child, consts, p, dmin, active, stats, origin, segs)
        return dmin
    c, r = consts.ball(e, _under(node), node.ball)
    bd = e.sub(e.length3(tuple(e.sub(p[i], c[i]) for i in range(3))), r, name="bound")
    need = b.and_(active, e.lt(bd, dmin))

    def children(vals):
        inner = vals[0]
        for child in node.children:
            inner = _emit_bounds_node(e, child, consts, p, inner, active, stats, origin, segs)
        return [inner]

    return emit_if(b, any_lane(b, need, e.width), [dmin], children, "cull")[0]


def _under(node):
    """Every object of a bounding-hierarchy node's subtree."""
    out = list(node.objects)
    for child in node.children:
        out.extend(_under(child))
    return out


def emit_march_kernel(module: ir.Module, source, cfg: KernelConfig, plan, *, shadow: bool, shadow_cfg=None):
    """sdfc_march (first hit, identified) or sdfc_shadow (any hit, early exit); with
    ``shadow_cfg``, one body that is both (compiler/march.py ``mergeable``)."""
    def distance(e, p, active, stats, origin=None, cull=None):
        return emit_scene_distance(e, source, cfg, p, active, stats, origin, cull)

    def identify(e, p, t):
        return source.identify(e, p, t, cfg.hit_epsilon)

    def prepare(e, ray):
        return segments.prepare(e, ray, source, ray.threshold, exact=cfg.plane_steps)

    return emit_packet_kernel(module, cfg, plan.width, shadow=shadow, distance=distance,
                              identify=identify if source.objects else None,
                              prepare=prepare if segments.wanted(cfg, shadow) else None, shadow_cfg=shadow_cfg)


def emit_cone_kernel(module: ir.Module, source, cfg: KernelConfig, plan):
    """sdfc_cone: the march loop on cone axes, distance minus the cone's radius. With
    segment culling, an object the whole cone (its axis segment, every bound widened by
    the cone's radius at tmax) cannot come near is left out, as for a ray."""
    def distance(e, p, active, stats, cull=None):
        return emit_scene_distance(e, source, cfg, p, active, stats, cull=cull)

    def prepare(e, ray):
        return segments.prepare(e, ray, source, Threshold(cfg.hit_epsilon * CONE_MARGIN))

    return emit_cone(module, cfg, plan.width, distance=distance, prepare=prepare if cfg.segment_cull else None)


def emit_eval_kernel(module: ir.Module, source, cfg: KernelConfig, plan, name: str = "sdfc_eval"):
    """Testing aid: scene distance at each point of an sdfc_points batch, written to nx."""
    return emit_points_kernel(module, name, plan.width, cfg.precision,
                              lambda e, p: emit_scene_distance(e, source, cfg, p))
