"""Scalar layout: one ray and one object at a time, the baseline every speedup is over.

The ray layout's code at W = 1: the same march loop (compiler/march.py), the same
inlined scene distance with the same exact bounding-hierarchy culling, the same
identify step, all in scalar registers. So "speedup over scalar" measures what the
vectorization buys, not culling or constant folding, and the image is the ray layout's.

Counters: lanes histogram is not kept (a one-lane loop has nothing to report); evals
are objects evaluated per step.
"""
from __future__ import annotations

from llvmlite import ir

from . import emit_ray
from .march import KernelConfig

WIDTH = 1


def emit_march_kernel(module: ir.Module, source, cfg: KernelConfig, plan, *, shadow: bool, shadow_cfg=None):
    """sdfc_march or sdfc_shadow (with ``shadow_cfg``: both, one body) for one ray at a time."""
    return emit_ray.emit_march_kernel(module, source, cfg, plan.with_(width=WIDTH), shadow=shadow,
                                      shadow_cfg=shadow_cfg)


def emit_eval_kernel(module: ir.Module, source, cfg: KernelConfig, plan, name: str = "sdfc_eval"):
    """Testing aid: scene distance at each point, one point at a time."""
    return emit_ray.emit_eval_kernel(module, source, cfg, plan.with_(width=WIDTH), name)
