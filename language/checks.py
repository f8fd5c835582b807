"""Range checks and warnings for every value that reaches the scene model.

The checks are written once, against plain values, and used by the evaluator (which
knows where each value came from) and by the CLI (``--set`` overrides, no span). A
check raises ``Problem(prop, message)``; the caller attaches the span of ``prop``.
Warnings are returned as ``(prop, message)`` pairs: legal, but probably not meant.
"""
from __future__ import annotations

import math
from dataclasses import fields
from functools import lru_cache
from typing import Dict, List, Optional, Tuple

from .blocks import CHOICES
from .errors import SdfcError, did_you_mean, format_diagnostic
from .model import Settings, Span
from .shapes import SHAPES

MAX_SIDE = 16384
#: Shapes and lights a scene may hold (a script's evaluation and a paper JSON scene alike).
MAX_OBJECTS = 100_000
MAX_PIXELS = 2 ** 28
MAX_SAMPLES = 64
MAX_STEPS = 10 ** 8
MAX_REFLECTION_DEPTH = 64
MAX_EXPOSURE = 30
#: Every number of a scene is at most this in magnitude, and every scale (and its
#: inverse, nested scales multiplied) at most MAX_SCALE, so the kernels' arithmetic
#: (local coordinates, squares and sums of squares, in f32 as well) stays finite.
MAX_MAGNITUDE = 1e12
MAX_SCALE = 1e6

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


#: The highest frame number a sequence may have (a day at 24 fps is 2 million).
MAX_FRAME = 9_999_999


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
    if s.frame_last < s.frame_first:
        raise Problem("frame_last", f"the frame range {s.frame_first}..{s.frame_last} is reversed "
                                    "(both ends are included: write first..last, first <= last)")
    if s.frame_first < 0:
        raise Problem("frame_first", f"frames are numbered from 0, got {s.frame_first}")
    _bounded("frame_last", s.frame_last, 0, MAX_FRAME)
    _positive("fps", s.fps)
    if min(s.background) < 0.0:
        raise Problem("background", f"background components must be >= 0, got {vec(s.background)}")
    if min(s.ambient) < 0.0:
        raise Problem("ambient", f"ambient components must be >= 0, got {vec(s.ambient)}")
    check_f32("ambient", s.ambient, "ambient")
    _positive("ao_radius", s.ao_radius)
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


def check_material(color, reflection: float, shininess: float, ao: float = 0.0) -> Warnings:
    if not 0.0 <= ao <= 1.0:
        raise Problem("ao", f"ao must be between 0 and 1, got {num(ao)}")
    if min(color) < 0.0:
        raise Problem("color", f"color components must be >= 0, got {vec(color)}")
    check_f32("color", color, "color")
    if not 0.0 <= reflection <= 1.0:
        raise Problem("reflection", f"reflection must be between 0 and 1, got {num(reflection)}")
    _non_negative("shininess", shininess)
    if max(color) > 1.0:
        return [("color", f"color {vec(color)} has a component above 1; surfaces will reflect more light than they receive")]
    return []


#: The largest finite f32: lights, colours and shape sizes reach the runtime and the f32
#: kernels as f32, so a value above it would arrive as inf (docs/numerics.md).
F32_MAX = 3.4028234663852886e38


def check_f32(prop: str, values, what: str):
    """Every value representable as a finite f32, else a Problem naming it."""
    for v in values:
        if abs(v) > F32_MAX:
            raise Problem(prop, f"{what} {num(v)} is beyond the renderer's 32-bit range "
                                f"(at most {num(F32_MAX)})")


#: The largest light softness: a penumbra of about a radian either side.
MAX_SOFTNESS = 1.0


def check_light(emission, softness: float = 0.0, shadows: bool = True) -> Warnings:
    if not 0.0 <= softness <= MAX_SOFTNESS:
        raise Problem("softness", f"softness must be between 0 and {num(MAX_SOFTNESS)} (the light's radius "
                                  f"over its distance), got {num(softness)}")
    if softness > 0.0 and not shadows:
        return [("softness", "this light casts no shadows (shadows false), so its softness does nothing")]
    if min(emission) < 0.0:
        raise Problem("emission", f"emission components must be >= 0, got {vec(emission)}")
    check_f32("emission", emission, "emission")
    if max(emission) == 0.0:
        return [("emission", "this light emits nothing")]
    return []


def check_shape(kind: str, params: tuple) -> Warnings:
    """Check a primitive's own parameters (in ``model.PARAMS`` order): the kind's own
    check in language/shapes.py; the first error is raised, warnings are returned."""
    problem, warnings = _shape_findings(kind, params)
    if problem is None and not warnings:
        return []
    # the words of a finding for these very numbers (the cache takes -0.0 for 0.0)
    problem, warnings = _shape_findings.__wrapped__(kind, params)
    if problem is not None:
        raise Problem(*problem)
    return list(warnings)


@lru_cache(maxsize=4096)
def _shape_findings(kind: str, params: tuple):
    """(first error or None, warnings) of ``check_shape``: a pure function of the kind and
    its numbers, so kept for the parameters seen last (a scene of 10^5 spheres has a few
    radii: one check per radius, not per sphere)."""
    errors, warnings = SHAPES[kind].check(params)
    if errors:
        return errors[0], ()
    try:
        for p, v in zip((q.name for q in SHAPES[kind].params for _ in range(q.size)), params):
            check_f32(p, (v,), f"{kind} {p}")
    except Problem as err:
        return (err.prop, err.message), ()
    return None, tuple(warnings)


def check_scale(scale: float):
    _positive("scale", scale)
    if not 1.0 / MAX_SCALE <= scale <= MAX_SCALE:
        raise Problem("scale", f"scale must be between {num(1.0 / MAX_SCALE)} and {num(MAX_SCALE)}, got {num(scale)}")


def check_magnitudes(prop: str, values) -> None:
    """Every value finite and at most MAX_MAGNITUDE in magnitude."""
    for v in values:
        if type(v) is bool or type(v) not in (int, float):
            raise Problem(prop, f"{prop} must be a number, got {v!r}"[:200])
        if not -MAX_MAGNITUDE <= v <= MAX_MAGNITUDE:  # also false for nan
            if not math.isfinite(v):
                raise Problem(prop, f"{prop} must be a finite number, got {v}")
            raise Problem(prop, f"{prop} {num(v)} is too large; numbers in a scene are at most "
                                f"{num(MAX_MAGNITUDE)} in magnitude")


def coincident_cut(solid, cutters) -> Optional[str]:
    """A warning when a box cutter of a subtract has a face on a face of the box it cuts
    (axis-aligned boxes, the common through-hole): max(a, -b) is exactly 0 on the shared
    face, a skin that renders the hole closed (docs/language.md). None otherwise."""
    from .model import Primitive

    def box(node):
        if isinstance(node, Primitive) and node.kind == "box" and not node.transform.rotated:
            s = node.transform.scale
            return node.transform.offset, tuple(h * s for h in node.params[:3])
        return None

    outer = box(solid)
    if outer is None:
        return None
    c, e = outer
    for cutter in cutters:
        inner = box(cutter)
        if inner is None:
            continue
        k, f = inner
        lo = [max(c[i] - e[i], k[i] - f[i]) for i in range(3)]
        hi = [min(c[i] + e[i], k[i] + f[i]) for i in range(3)]
        if any(h <= l for l, h in zip(lo, hi)):
            continue  # the cutter does not reach into the box
        for i in range(3):
            for side in (1.0, -1.0):
                a, b = c[i] + side * e[i], k[i] + side * f[i]
                if abs(a - b) <= 1e-9 * max(1.0, abs(a)):
                    line = getattr(cutter.span, "line", 0)
                    at = f" (the box at line {line})" if line > 0 else ""
                    return (f"a cutter{at} has its face at {'xyz'[i]} = {num(a)} on the face of the box it cuts: "
                            "the subtraction leaves a skin of zero thickness there, so the hole renders closed; "
                            "make the cutter a little longer than the box")
    return None


# -- bounded work --------------------------------------------------------------------

#: The stated budget of one frame: its worst case (every ray marching max_steps, every
#: sample bouncing reflection_depth times, a shadow ray per light at every hit) in march
#: steps. Past MAX_MARCH_STEPS a render is refused; past WARN_MARCH_STEPS it is warned
#: about with an estimate. The defaults at 640x480 are 1.5e11 with two lights.
MAX_MARCH_STEPS = 1e15
WARN_MARCH_STEPS = 1e12
STEPS_PER_SECOND = 2e8  # a rough march rate for one small object, for the estimate only


def march_budget(s: Settings, n_lights: int) -> Optional[str]:
    """Raise ``Problem`` past the budget; a warning text past the warning level, else None."""
    rays = (1 + s.reflection_depth) * (1 + n_lights)
    samples = s.width * s.height * s.samples * s.samples
    worst = float(samples) * rays * s.max_steps
    what = (f"{s.width}x{s.height} with {s.samples}x{s.samples} samples, up to {rays} rays each "
            f"(reflection_depth {s.reflection_depth}, {n_lights} light(s)), max_steps {s.max_steps}")
    if worst > MAX_MARCH_STEPS:
        raise Problem("max_steps", f"the worst case of this frame is {worst:.3g} march steps ({what}); "
                                   f"the budget is {MAX_MARCH_STEPS:.0e}: lower max_steps, samples, "
                                   "reflection_depth or the size")
    if worst > WARN_MARCH_STEPS:
        hours = worst / STEPS_PER_SECOND / 3600
        return (f"the worst case of this frame is {worst:.3g} march steps ({what}), about "
                f"{hours:.3g} hours if no ray finds a surface; real scenes take far less")
    return None


# -- the whole model: one validation for scripts, JSON, the API and hand-built scenes --


def _vec3(prop: str, v):
    if type(v) is not tuple or len(v) != 3:
        raise Problem(prop, f"{prop} must be a vector of 3 numbers, got {v!r}"[:200])
    check_magnitudes(prop, v)


def _check_node(node):
    """Iterative over CSG trees (a hand-built tree may be deep)."""
    from .model import CSG_OPS, KINDS, OP_PARAM, Csg, Primitive

    stack = [node]
    count = 0
    while stack:
        n = stack.pop()
        count += 1
        if count > 1_000_000:
            raise Problem("node", "the scene has more than 1,000,000 shapes")
        if isinstance(n, Primitive):
            if n.kind not in KINDS:
                raise Problem("kind", f"unknown shape kind {n.kind!r}{did_you_mean(str(n.kind), KINDS)}"[:200])
            shape = SHAPES[n.kind]
            want = shape.arity
            if type(n.params) is not tuple or len(n.params) != want:
                names = ", ".join(f"{p.name}" + (" (3 numbers)" if p.size == 3 else "") for p in shape.params)
                raise Problem("params", f"a {n.kind} has {want} number{'s' if want != 1 else ''} "
                                        f"({names}), got {n.params!r}"[:200])
            check_magnitudes(f"{n.kind} parameter", n.params)
            check_shape(n.kind, n.params)
            t = n.transform
            _vec3("position", t.offset)
            if type(t.matrix) is not tuple or len(t.matrix) != 9:
                raise Problem("transform", "a transform matrix has 9 numbers")
            check_magnitudes("transform matrix", t.matrix)
            check_magnitudes("scale", (t.scale,))
            check_scale(t.scale)
        elif isinstance(n, Csg):
            if n.op not in CSG_OPS:
                raise Problem("op", f"unknown CSG operation {n.op!r}{did_you_mean(str(n.op), CSG_OPS)}"[:200])
            if type(n.children) is not tuple or not n.children:
                raise Problem("children", f"a {n.op} needs a tuple of at least one shape")
            check_magnitudes("radius", (n.radius,))
            if n.op in OP_PARAM:
                check_op_param(n.op, OP_PARAM[n.op], n.radius)
            stack.extend(n.children)
        else:
            raise Problem("node", f"expected a Primitive or a Csg, got {type(n).__name__}")
    return count


def scene_problems(scene) -> Warnings:
    """Raise ``Problem`` (its ``span`` attribute set to the element's span) for the first
    value of a scene model that the front end would not have produced; returns the
    settings' warnings. Costs a few microseconds per object."""
    from .model import Camera, Light, Material, SceneObject, Settings as _Settings

    def at(element, fn, *args):
        try:
            return fn(*args)
        except Problem as p:
            p.span = getattr(element, "span", None)
            raise

    if not isinstance(scene.settings, _Settings):
        raise Problem("settings", "scene.settings must be a Settings")
    found = at(scene.settings, settings_problems, scene.settings)
    at(scene.settings, lambda: check_magnitudes("setting", [getattr(scene.settings, f) for f in
                                                            ("max_distance", "t_start", "shadow_t_start",
                                                             "ao_radius")]))
    at(scene.settings, _vec3, "ambient", scene.settings.ambient)
    at(scene.settings, _vec3, "background", scene.settings.background)
    cam = scene.camera
    if not isinstance(cam, Camera):
        raise Problem("camera", "scene.camera must be a Camera")
    at(cam, lambda: (_vec3("camera position", cam.position), _vec3("camera rotation", cam.rotation),
                     check_magnitudes("fov", (cam.fov,)), check_fov(cam.fov)))
    for light in scene.lights:
        if not isinstance(light, Light):
            raise Problem("lights", f"scene.lights must hold Light values, got {type(light).__name__}")
        at(light, lambda: (_vec3("light position", light.position), _vec3("emission", light.emission),
                           check_magnitudes("softness", (light.softness,)),
                           check_light(light.emission, light.softness, light.shadows)))
    for obj in scene.objects:
        if not isinstance(obj, SceneObject):
            raise Problem("objects", f"scene.objects must hold SceneObject values, got {type(obj).__name__}")
        mat = obj.material
        if not isinstance(mat, Material):
            raise Problem("material", "an object's material must be a Material")
        at(mat, lambda: (_vec3("color", mat.color), check_magnitudes("material", (mat.reflection, mat.shininess)),
                         check_magnitudes("ao", (mat.ao,)),
                         check_material(mat.color, mat.reflection, mat.shininess, mat.ao)))
        at(obj, _check_node, obj.node)
    return found


def check_scene(scene) -> List[str]:
    """``scene_problems`` as an ``SdfcError`` at the element's place; returns warnings."""
    try:
        found = scene_problems(scene)
    except Problem as p:
        span = getattr(p, "span", None)
        if span is not None and span.line <= 0:
            span = None
        raise SdfcError(p.message, span) from None
    return [format_diagnostic("warning", msg, None) for _, msg in found]


def check_repeat(cell, limit) -> Warnings:
    """A repeat's cell (each >= 0, not all 0: 0 leaves that axis alone) and limit (whole
    numbers >= 0, the copies on each side; 0 on a repeated axis: one copy there)."""
    if min(cell) < 0.0 or max(cell) == 0.0:
        raise Problem("cell", f"repeat cell sizes must be >= 0 and not all 0, got {vec(cell)}")
    if limit is not None and any(x < 0.0 or x != int(x) or x > 1e6 for x in limit):
        raise Problem("limit", f"repeat limit must be whole numbers from 0 to 1000000, got {vec(limit)}")
    return []


def check_repeat_fits(gaps, cell, reach) -> None:
    """The shapes of a repeat must fit inside their cell, else neighbours overlap and the
    per-cell distance would overstate the true one."""
    for axis, g in zip("xyz", gaps):
        if g <= 0.0:
            i = "xyz".index(axis)
            raise Problem("cell", f"the shapes of this repeat reach {num(reach[i])} from the centre of "
                                  f"their cell along {axis}, which needs a cell larger than {num(2 * reach[i])}, "
                                  f"got {num(cell[i])}")


def check_op_param(op: str, name: str, value: float):
    """An operator's one number (model.OP_PARAM): a blend radius, offset or thickness > 0."""
    _positive(name, value, f"{op} {name}")
