"""Write a scene model back as an ``.sdf`` script (``sdfc import``, ``to_sdf``).

Guarantee: for any scene whose transforms came from plain positions and Euler angles
(every paper JSON scene), ``parse_string(to_sdf(scene))`` equals ``scene`` exactly,
modulo spans. Floats are written with ``repr`` (so they round-trip), trimmed of a
trailing ``.0``; each Euler angle is searched for the shortest decimal form (or
else a float within ``ULP_REACH`` steps of the recovered angle) whose
``object_matrix`` is bit-identical to the stored matrix. Shared materials are
declared once; materials without a usable name are written inline.
"""
from __future__ import annotations

import math
import re
from dataclasses import fields
from typing import List, Optional

from .blocks import KEYWORDS
from .errors import SdfcError
from .model import DEG, OP_PARAM, Csg, Light, Material, Primitive, Scene, SceneObject, Settings, Transform, object_matrix
from .shapes import SHAPES
from .transforms import ZERO, object_euler

_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_DEFAULT_SETTINGS = Settings()
INDENT = "    "


def num(x: float) -> str:
    text = repr(float(x))
    return text[:-2] if text.endswith(".0") else text


def vec(v) -> str:
    return f"({num(v[0])}, {num(v[1])}, {num(v[2])})"


def _is_name(name: Optional[str]) -> bool:
    return bool(name) and _IDENT.match(name) is not None and name not in KEYWORDS


#: How far (in float steps) from the angle recovered from the matrix an exact angle is
#: looked for when no short decimal reproduces the matrix.
ULP_REACH = 16


def _candidates(x: float):
    """Shortest decimal forms of x first, then x itself, then the floats next to x, nearest first."""
    seen = set()
    for digits in range(0, 18):
        r = round(x, digits) + 0.0  # no -0.0
        if r not in seen:
            seen.add(r)
            yield r
    if x not in seen:  # a small angle (5.96e-8) has more than 17 decimals of its own
        seen.add(x)
        yield x
    up = down = x
    for _ in range(ULP_REACH):
        up, down = math.nextafter(up, math.inf), math.nextafter(down, -math.inf)
        for r in (up, down):
            if r not in seen:
                seen.add(r)
                yield r


def _solutions(starts, ok):
    """Every candidate (over the starts, in order) that satisfies ``ok``, lazily."""
    for x0 in starts:
        for x in _candidates(x0):
            if ok(x):
                yield x


def _rotation(q) -> tuple:
    """Degrees whose ``object_matrix`` is bit for bit ``q``, in their shortest form.

    ``object_matrix(r) = Rz(-c) Ry(-b) Rx(-a)``: entry 6 depends on b alone, entries 7
    and 8 on (a, b), entries 0 and 3 on (b, c). So each angle is searched on its own
    (short decimals of the angle ``object_euler`` recovers, then the floats next to it),
    from both Euler branches ((a, b, c) and (a + 180, 180 - b, c + 180)) and up to three
    turns either way. A turn is 2 pi / DEG degrees: the paper's degree factor is not
    exactly pi / 180, so 360 degrees is not exactly a turn, and r and r + 360 are
    different matrices. Falls back to the
    recovered angles, which ``sdfc import`` then reports, if no exact form exists
    (a matrix that is not one of object_matrix's, say from nested group rotations)."""
    raw = object_euler(q)
    for digits in range(0, 18):  # the common case: the angles rounded alike
        cand = tuple(round(x, digits) + 0.0 for x in raw)
        if object_matrix(cand) == q:
            return cand
    turn = 2.0 * math.pi / DEG  # one turn in the paper's degrees: 360 + 9e-10
    turns = [k * turn for k in (0, 1, -1, 2, -2, 3, -3)]
    for ra, rb, rc in (object_euler(q, 1.0), object_euler(q, -1.0)):
        for b in _solutions([rb + k for k in turns], lambda v: object_matrix((0.0, v, 0.0))[6] == q[6]):
            for a in _solutions([ra + k for k in turns], lambda v: object_matrix((v, b, 0.0))[7:9] == q[7:9]):
                for c in _solutions([rc + k for k in turns],
                                    lambda v: (lambda m: (m[0], m[3]) == (q[0], q[3]))(object_matrix((0.0, b, v)))):
                    if object_matrix((a, b, c)) == q:
                        return (a, b, c)
    return raw


def _placement(kind: str, t: Transform) -> tuple:
    """``(position, rotation, scale)`` of a primitive written in a group of scale ``scale``."""
    s = t.scale
    if kind in ("sphere", "plane"):
        return t.offset, ZERO, s
    q = t.matrix if s == 1.0 else tuple(s * m for m in t.matrix)
    ident = q == (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    return t.offset, ZERO if ident else _rotation(q), s


class _Writer:
    def __init__(self, scene: Scene):
        self.scene = scene
        self.lines: List[str] = []
        self.declared = {m.name for m in scene.materials if _is_name(m.name)}

    def material_ref(self, m: Material) -> str:
        if m.name in self.declared:
            return m.name
        return "{ " + self.material_props(m) + " }"

    @staticmethod
    def material_props(m: Material) -> str:
        out = f"color {vec(m.color)}"
        if m.reflection != 0.0:
            out += f"  reflection {num(m.reflection)}"
        if m.shininess != 0.0:
            out += f"  shininess {num(m.shininess)}"
        if m.ao != 0.0:
            out += f"  ao {num(m.ao)}"
        return out

    def header(self):
        cam = self.scene.camera
        parts = []
        if cam.position != ZERO:
            parts.append(f"position {vec(cam.position)}")
        if cam.rotation != ZERO:
            parts.append(f"rotation {vec(cam.rotation)}")
        parts.append(f"fov {num(cam.fov)}")
        self.lines.append("camera { " + "  ".join(parts) + " }")
        settings = []
        for f in fields(Settings):
            if f.name == "span":
                continue
            value = getattr(self.scene.settings, f.name)
            if value == getattr(_DEFAULT_SETTINGS, f.name):
                continue
            if isinstance(value, tuple):
                settings.append(f"{f.name} {vec(value)}")
            elif isinstance(value, float):
                settings.append(f"{f.name} {num(value)}")
            else:
                settings.append(f"{f.name} {value}")
        if settings:
            self.lines.append("render {")
            self.lines.extend(INDENT + s for s in settings)
            self.lines.append("}")

    def light(self, light: Light):
        text = f"light {{ position {vec(light.position)}  emission {vec(light.emission)}"
        if not light.shadows:
            text += "  shadows false"
        if light.softness != 0.0:
            text += f"  softness {num(light.softness)}"
        self.lines.append(text + " }")

    def primitive(self, p: Primitive, depth: int, name: Optional[str] = None, material: Optional[str] = None):
        position, rotation, scale = _placement(p.kind, p.transform)
        body = [f"{name} {vec(v) if isinstance(v, tuple) else num(v)}"
                for name, v in SHAPES[p.kind].values(p.params).items()]
        if scale != 1.0:
            # Written as a scaled group around the shape, which then sits at its origin.
            self.lines.append(INDENT * depth + f"group {{ translate {vec(position)}  scale {num(scale)}")
            position, depth = ZERO, depth + 1
        if position != ZERO:
            body.append(f"position {vec(position)}")
        if rotation != ZERO:
            body.append(f"rotation {vec(rotation)}")
        if material is not None:
            body.append(f"material {material}")
        head = p.kind + (f" {name}" if _is_name(name) else "")
        self.lines.append(INDENT * depth + head + " { " + "  ".join(body) + " }")
        if scale != 1.0:
            self.lines.append(INDENT * (depth - 1) + "}")

    def csg(self, c: Csg, depth: int, name: Optional[str] = None, material: Optional[str] = None):
        if c.op in ("repeat", "twist", "bend"):
            # Its shapes are stored placed in the world, its lattice or axis in the block's
            # frame: writing them back would need the inverse frame, which does not round-trip.
            raise SdfcError(f"a {c.op} block cannot be written back as a script (sdfc writes "
                            "scripts of primitives, groups and the other CSG blocks)", c.span)
        head = c.op + (f" {name}" if _is_name(name) else "")
        self.lines.append(INDENT * depth + head + " {")
        if c.op in OP_PARAM:
            self.lines.append(INDENT * (depth + 1) + f"{OP_PARAM[c.op]} {num(c.radius)}")
        if material is not None:
            self.lines.append(INDENT * (depth + 1) + f"material {material}")
        for child in c.children:
            self.node(child, depth + 1)
        self.lines.append(INDENT * depth + "}")

    def node(self, node, depth: int, name=None, material=None):
        if isinstance(node, Primitive):
            self.primitive(node, depth, name, material)
        else:
            self.csg(node, depth, name, material)

    def write(self, comment: Optional[str]) -> str:
        if comment:
            self.lines.extend("# " + line for line in comment.splitlines())
        self.header()
        if self.scene.lights:
            self.lines.append("")
            for light in self.scene.lights:
                self.light(light)
        declared = [m for m in self.scene.materials if m.name in self.declared]
        if declared:
            self.lines.append("")
            for m in declared:
                self.lines.append(f"material {m.name} {{ {self.material_props(m)} }}")
        if self.scene.objects:
            self.lines.append("")
        for obj in self.scene.objects:
            self.object(obj)
        return "\n".join(self.lines) + "\n"

    def object(self, obj: SceneObject):
        self.node(obj.node, 0, obj.name, self.material_ref(obj.material))


def to_sdf(scene: Scene, comment: Optional[str] = None) -> str:
    """The scene as an ``.sdf`` script, optionally headed by a ``#`` comment."""
    return _Writer(scene).write(comment)
