"""Range checks and warnings for every value that reaches the scene model.

The checks are written once, against plain values, and used by the evaluator (which
knows where each value came from) and by the CLI (``--set`` overrides, no span). A
check raises ``Problem(prop, message)``; the caller attaches the span of ``prop``.
Warnings are returned as ``(prop, message)`` pairs: legal, but probably not meant.
"""
from __future__ import annotations

import math
from dataclasses import fields
from typing import Dict, List, Optional, Tuple

from .blocks import CHOICES
from .errors import SdfcError, did_you_mean, format_diagnostic
from .model import Settings, Span
from .shapes import SHAPES

MAX_SIDE = 16384
MAX_PIXELS = 2 ** 28
MAX_SAMPLES = 64
MAX_STEPS = 10 ** 8
MAX_REFLECTION_DEPTH = 64
MAX_EXPOSURE = 30

Warnings = List[Tuple[str, str]]


class Problem(Exception):
    def __init__(self, prop: str, message: str):
        super().__init__(message)
        self.prop = prop
        self.message = message


def num(x: float) -> str:
    """A number as messages show it: short, and whole numbers without a fraction."""
    return f"{x:.6g}"


def vec(v) -> str:
    return "(" + ", ".join(num(c) for c in v) + ")"


def _positive(prop: str, value: float, what: Optional[str] = None):
    if not value > 0.0:
        raise Problem(prop, f"{what or prop} must be > 0, got {num(value)}")


def _non_negative(prop: str, value: float, what: Optional[str] = None):
    if not value >= 0.0:
        raise Problem(prop, f"{what or prop} must be >= 0, got {num(value)}")


def _bounded(prop: str, value: int, low: int, high: int):
    if value < low:
        raise Problem(prop, f"{prop} must be at least {low}, got {value}")
    if value > high:
        raise Problem(prop, f"{prop} must be at most {high}, got {value}")


# -- render settings -----------------------------------------------------------------


def _check_types(s: Settings):
    for f in fields(Settings):
        if f.name == "span":
            continue
        v = getattr(s, f.name)
        t = str(f.type)
        if t == "int":
            ok = type(v) is int
            want = "a whole number"
        elif t == "float":
            ok = type(v) in (int, float) and math.isfinite(v)
            want = "a finite number"
        elif t == "str":
            ok = type(v) is str
            want = "a name"
        else:
            ok = type(v) is tuple and len(v) == 3 and all(
                type(c) in (int, float) and math.isfinite(c) for c in v)
            want = "a vector of 3 finite numbers"
        if not ok:
            raise Problem(f.name, f"{f.name} must be {want}, got {v!r}")


def settings_problems(s: Settings) -> Warnings:
    """Raise ``Problem`` for the first bad setting; return the warnings."""
    _check_types(s)
    _bounded("width", s.width, 1, MAX_SIDE)
    _bounded("height", s.height, 1, MAX_SIDE)
    if s.width * s.height > MAX_PIXELS:
        raise Problem("width", f"{s.width}x{s.height} is {s.width * s.height} pixels; the limit is {MAX_PIXELS} (2^28)")
    _bounded("samples", s.samples, 1, MAX_SAMPLES)
    for prop, choices in CHOICES.items():
        value = getattr(s, prop)
        if value not in choices:
            hint = did_you_mean(value, choices, cutoff=0.7) or f"; expected {', '.join(choices[:-1])} or {choices[-1]}"
            raise Problem(prop, f"unknown {prop} '{value}'{hint}")
    _positive("max_distance", s.max_distance)
    for prop in ("hit_epsilon", "shadow_epsilon", "normal_epsilon"):
        _positive(prop, getattr(s, prop))
    for prop in ("t_start", "shadow_t_start"):
        _non_negative(prop, getattr(s, prop))
    if s.t_start >= s.max_distance:
        raise Problem("t_start", f"t_start ({num(s.t_start)}) must be less than max_distance ({num(s.max_distance)})")
    _bounded("max_steps", s.max_steps, 1, MAX_STEPS)
    _bounded("reflection_depth", s.reflection_depth, 0, MAX_REFLECTION_DEPTH)
    if not -MAX_EXPOSURE <= s.exposure <= MAX_EXPOSURE:
        raise Problem("exposure", f"exposure must be between -{MAX_EXPOSURE} and {MAX_EXPOSURE} stops, got {num(s.exposure)}")
    if min(s.background) < 0.0:
        raise Problem("background", f"background components must be >= 0, got {vec(s.background)}")
    warnings: Warnings = []
    for prop in ("hit_epsilon", "shadow_epsilon"):
        if getattr(s, prop) >= 0.01:
            warnings.append((prop, f"{prop} {num(getattr(s, prop))} is relative to the distance "
                                   "along the ray; values this large blur every surface"))
    if s.normal_epsilon >= 0.1:
        warnings.append(("normal_epsilon", f"normal_epsilon {num(s.normal_epsilon)} is large; normals will be smeared"))
    if s.max_steps < 32:
        warnings.append(("max_steps", f"max_steps {s.max_steps} is small; rays may stop far from any surface"))
    return warnings


def check_settings(settings: Settings, spans: Optional[Dict[str, Span]] = None,
                   source: Optional[str] = None) -> List[str]:
    """Validate render settings; raises ``SdfcError``, returns formatted warnings.

    ``spans`` maps a setting name to where it was written; the CLI passes none, so its
    messages read ``sdfc: error: width must be at least 1, got 0``.
    """
    spans = spans or {}
    try:
        found = settings_problems(settings)
    except Problem as p:
        raise SdfcError(p.message, spans.get(p.prop), source) from None
    return [format_diagnostic("warning", msg, spans.get(prop), source) for prop, msg in found]


# -- scene elements ------------------------------------------------------------------


def check_fov(fov: float):
    if not 0.0 < fov < 180.0:
        raise Problem("fov", f"fov must be between 0 and 180 degrees (exclusive), got {num(fov)}")


def check_material(color, reflection: float, shininess: float) -> Warnings:
    if min(color) < 0.0:
        raise Problem("color", f"color components must be >= 0, got {vec(color)}")
    if not 0.0 <= reflection <= 1.0:
        raise Problem("reflection", f"reflection must be between 0 and 1, got {num(reflection)}")
    _non_negative("shininess", shininess)
    if max(color) > 1.0:
        return [("color", f"color {vec(color)} has a component above 1; surfaces will reflect more light than they receive")]
    return []


def check_light(emission) -> Warnings:
    if min(emission) < 0.0:
        raise Problem("emission", f"emission components must be >= 0, got {vec(emission)}")
    if max(emission) == 0.0:
        return [("emission", "this light emits nothing")]
    return []


def check_shape(kind: str, params: tuple) -> Warnings:
    """Check a primitive's own parameters (in ``model.PARAMS`` order): the kind's own
    check in language/shapes.py; the first error is raised, warnings are returned."""
    errors, warnings = SHAPES[kind].check(params)
    if errors:
        raise Problem(*errors[0])
    return warnings


def check_scale(scale: float):
    _positive("scale", scale)


def check_blend_radius(radius: float):
    _positive("radius", radius, "smooth_union radius")
