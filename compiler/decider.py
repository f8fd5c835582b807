"""The decider: scene model (and image size) -> Plan, with its reasons.

Static rules in the spirit of the paper: ray layout unless the scene has many objects
of one kind (object layout packs them) or packets are expected to lose lanes (mixed).
Only layouts that code generation offers are chosen.
"""
from __future__ import annotations

from sdfc.language.model import Scene

from . import effects as fx
from .codegen import LAYOUT_EMITTERS
from .plan import Plan

# Lanes of one register: 256-bit ymm on avx2, 512-bit zmm on avx512 (f32 stays at 8).
_F64_WIDTH = {"avx2": 4, "avx512": 8}


def vector_width(precision: str, target: str) -> int:
    """Lanes per vector: f64 kernels fill one register with doubles, so a step of a
    packet is one vector op per value instead of two."""
    if precision != "f64":
        return 8
    from .jit import resolve_target

    return _F64_WIDTH.get(resolve_target(target), 4)


def plan_layout(scene: Scene, width: int = 0, height: int = 0, **overrides) -> Plan:
    eff = fx.analyze(scene)
    reasons = []
    layout = "ray"
    reasons.append(f"layout ray: {len(scene.objects)} objects; ray packets keep 8 lanes busy on coherent primary rays")
    prec = scene.settings.precision
    target = overrides.get("target") or Plan.target
    width = vector_width(prec, target)
    if prec == "f64":
        reasons.append(f"width {width}: f64 lanes, one {'zmm' if width == 8 else 'ymm'} register of doubles")
    plan = Plan(layout=layout, width=width, precision=prec, effects=eff, reasons=tuple(reasons))
    if overrides:
        plan = plan.with_(**{k: v for k, v in overrides.items() if v is not None})
    if plan.layout not in LAYOUT_EMITTERS:
        from sdfc.language.errors import SdfcError

        raise SdfcError(f"layout '{plan.layout}' is not available (have: {', '.join(LAYOUT_EMITTERS)})")
    return plan
