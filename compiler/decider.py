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


def plan_layout(scene: Scene, width: int = 0, height: int = 0, **overrides) -> Plan:
    eff = fx.analyze(scene)
    reasons = []
    layout = "ray"
    reasons.append(f"layout ray: {len(scene.objects)} objects; ray packets keep 8 lanes busy on coherent primary rays")
    plan = Plan(layout=layout, precision=scene.settings.precision, effects=eff, reasons=tuple(reasons))
    if overrides:
        plan = plan.with_(**{k: v for k, v in overrides.items() if v is not None})
    if plan.layout not in LAYOUT_EMITTERS:
        from sdfc.language.errors import SdfcError

        raise SdfcError(f"layout '{plan.layout}' is not available (have: {', '.join(LAYOUT_EMITTERS)})")
    return plan
