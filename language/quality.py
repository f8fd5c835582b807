"""Quality presets: named sets of ``Settings`` overrides, chosen from the accuracy study.

``sdfc render --quality NAME`` (and every command that compiles a scene) applies a
preset before any ``--set``, so ``--set`` still wins; from Python,
``load(path, **preset(NAME))``. Every preset sets the same fields, so moving between
presets changes exactly these and nothing else; the values come from
bench/results/accuracy.md and docs/accuracy.md says why.

Presets only touch scale-free knobs (relative thresholds, counts, method names,
precision). Lengths in scene units (``max_distance``, ``normal_epsilon``, the start
offsets) depend on how big the scene is, so they stay as the scene sets them.
"""
from __future__ import annotations

from typing import Dict

from .errors import SdfcError
from .model import Settings

_D = Settings()

PRESETS: Dict[str, Dict[str, object]] = {
    "draft": {
        "samples": 1, "pattern": "rotated", "hit_epsilon": 1e-3, "max_steps": 256,
        "shadow_epsilon": 1e-3, "normal_method": "tetra", "reflection_depth": 1, "precision": "f32",
    },
    "default": {
        "samples": _D.samples, "pattern": _D.pattern, "hit_epsilon": _D.hit_epsilon,
        "max_steps": _D.max_steps, "shadow_epsilon": _D.shadow_epsilon,
        "normal_method": _D.normal_method, "reflection_depth": _D.reflection_depth,
        "precision": _D.precision,
    },
    "high": {
        "samples": 3, "pattern": "rotated", "hit_epsilon": 1e-5, "max_steps": 10000,
        "shadow_epsilon": 1e-5, "normal_method": "central", "reflection_depth": 5, "precision": "f32",
    },
    "reference": {
        "samples": 8, "pattern": "rotated", "hit_epsilon": 1e-7, "max_steps": 1000000,
        "shadow_epsilon": 1e-7, "normal_method": "central", "reflection_depth": 8, "precision": "f64",
    },
}
QUALITY_NAMES = tuple(PRESETS)


def preset(name: str) -> Dict[str, object]:
    """The overrides of preset ``name`` (a fresh dict)."""
    if name not in PRESETS:
        raise SdfcError(f"unknown quality '{name}' (expected {', '.join(QUALITY_NAMES)})")
    return dict(PRESETS[name])
