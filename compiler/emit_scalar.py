"""Scalar layout: one ray and one object at a time, the baseline every speedup is over.

The ray layout's code at W = 1: the same march loop (emit_common.emit_march_loop), the
same inlined scene distance with the same exact bounding-hierarchy culling, the same
identify step, all in scalar registers. So "speedup over scalar" measures what the
vectorization buys, not culling or constant folding, and the image is the ray layout's.

Counters: lanes histogram is not kept (a one-lane loop has nothing to report); evals
are objects evaluated per step.
"""
from __future__ import annotations

from llvmlite import ir

from .emit_common import KernelConfig, emit_identify, emit_march_kernel as emit_packet_kernel, emit_points_kernel
from .emit_ray import emit_scene_distance

WIDTH = 1


def emit_march_kernel(module: ir.Module, objects, cfg: KernelConfig, *, shadow: bool):
    """sdfc_march or sdfc_shadow for one ray at a time."""
    def distance(e, p, active, stats):
        return emit_scene_distance(e, objects, cfg, p, active, stats)

    def identify(e, p, t):
        return emit_identify(e, objects, cfg, p, t, WIDTH)

    return emit_packet_kernel(module, cfg, WIDTH, shadow=shadow, distance=distance,
                              identify=identify if objects else None)


def emit_eval_kernel(module: ir.Module, objects, cfg: KernelConfig, name: str = "sdfc_eval"):
    """Testing aid: scene distance at each point, one point at a time."""
    return emit_points_kernel(module, name, WIDTH, cfg.precision,
                              lambda e, p: emit_scene_distance(e, objects, cfg, p))
