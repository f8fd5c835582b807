"""Ray layout: W rays per vector op, the scene's distance inlined in the march loop.

Each packet of W consecutive rays of a batch marches until every lane has hit, left
tmax or run out of steps; the whole scene (every object, constants folded) is emitted
inline in the loop body, so a step costs no call. The march kernel ends with the shared
identify step; the shadow kernel exits a lane at its first occlusion. The loop itself is
emit_common.emit_march_loop, shared with every other layout.

Guarantees: a lane's result depends only on its own ray (packet boundaries never change
the image); lanes at index >= n are dead from the start; NaN directions end as misses.
"""
from __future__ import annotations

from llvmlite import ir

from .bounds import LEAF_SIZE, build_hierarchy
from .emit_common import (
    KernelConfig, any_lane, count_evals, emit_identify, emit_if, emit_march_kernel as emit_packet_kernel,
    emit_points_kernel, mask_const,
)
from .scene_sdf import emit_node, ir_name
from .vexpr import Lanes


def emit_scene_distance(e: Lanes, objects, cfg: KernelConfig, p, active=None, stats=None, tables: bool = True):
    """min over every object. With ``cfg.cull``, clusters of the bounding hierarchy whose
    ball is no closer than the running minimum on every live lane are branched over;
    the minimum is exactly the same either way (compiler/bounds.py). With ``stats``,
    evals grows by live lanes x objects actually evaluated. With ``cfg.tables``, the
    tabled objects are loops over their tables (compiler/tables.py), after the code of
    the rest; ``tables=False`` leaves them out (the caller adds them its own way)."""
    if active is None:
        active = mask_const(e, True)
    if cfg.tables:
        from .tables import emit_ray_distance

        d = _emit_inline_distance(e, cfg.tables.untabled(objects), cfg, p, active, stats)
        return emit_ray_distance(e, cfg.tables, p, d, active, stats) if tables else d
    return _emit_inline_distance(e, objects, cfg, p, active, stats)


def _emit_inline_distance(e: Lanes, objects, cfg: KernelConfig, p, active, stats):
    if not cfg.cull or len(objects) <= LEAF_SIZE:
        d = float("inf")
        for obj in objects:
            d = e.min(d, emit_node(e, p, obj.node, cfg.camera, name=ir_name(obj.label)))
        count_evals(e.b, stats, active, e.width, len(objects))
        return e.const(d)
    tree = build_hierarchy(objects, cfg.camera)
    return e.const(_emit_bounds_node(e, tree, cfg, p, e.const(float("inf")), active, stats))


def _emit_bounds_node(e: Lanes, node, cfg, p, dmin, active, stats):
    b = e.b
    for obj in node.objects:
        dmin = e.const(e.min(dmin, emit_node(e, p, obj.node, cfg.camera, name=ir_name(obj.label))))
    count_evals(b, stats, active, e.width, len(node.objects))
    if not node.children:
        return dmin
    if node.ball is None:
        for child in node.children:
            dmin = _emit_bounds_node(e, child, cfg, p, dmin, active, stats)
        return dmin
    c, r = node.ball
    bd = e.sub(e.length3(tuple(e.sub(p[i], c[i]) for i in range(3))), r, name="bound")
    need = b.and_(active, e.lt(bd, dmin))

    def children(vals):
        inner = vals[0]
        for child in node.children:
            inner = _emit_bounds_node(e, child, cfg, p, inner, active, stats)
        return [inner]

    return emit_if(b, any_lane(b, need, e.width), [dmin], children, "cull")[0]


def emit_march_kernel(module: ir.Module, objects, cfg: KernelConfig, width: int, *, shadow: bool):
    """sdfc_march (first hit, identified) or sdfc_shadow (any hit, early exit)."""
    def distance(e, p, active, stats):
        return emit_scene_distance(e, objects, cfg, p, active, stats)

    def identify(e, p, t):
        return emit_identify(e, objects, cfg, p, t, e.width)

    return emit_packet_kernel(module, cfg, width, shadow=shadow, distance=distance,
                              identify=identify if objects else None)


def emit_eval_kernel(module: ir.Module, objects, cfg: KernelConfig, width: int, name: str = "sdfc_eval"):
    """Testing aid: scene distance at each point of an sdfc_points batch, written to nx."""
    return emit_points_kernel(module, name, width, cfg.precision,
                              lambda e, p: emit_scene_distance(e, objects, cfg, p))
