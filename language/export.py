"""Write a scene model back as an ``.sdf`` script (``sdfc import``, ``to_sdf``).

Guarantee: for any scene whose transforms came from plain positions and Euler angles
(every paper JSON scene), ``parse_string(to_sdf(scene))`` equals ``scene`` exactly,
modulo spans. Floats are written with ``repr`` (so they round-trip), trimmed of a
trailing ``.0``; each Euler angle triple is searched for the shortest decimal form
whose ``object_matrix`` is bit-identical to the stored matrix. Shared materials are
declared once; materials without a usable name are written inline.
"""
from __future__ import annotations

import itertools
import re
from dataclasses import fields
from typing import List, Optional

from .blocks import KEYWORDS
from .errors import SdfcError
from .model import OP_PARAM, Csg, Light, Material, Primitive, Scene, SceneObject, Settings, Transform, object_matrix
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


def _rotation(q) -> tuple:
    """Degrees whose ``object_matrix`` equals ``q`` exactly when some short form does."""
    raw = object_euler(q)
    for digits in range(0, 14):
        rounded = [round(a, digits) for a in raw]
        options = [(r, r + 360.0, r - 360.0) for r in rounded]
        for cand in itertools.product(*options):
            cand = tuple(c + 0.0 for c in cand)  # no -0.0
            if object_matrix(cand) == q:
                return cand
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
        if c.op in ("repeat", "twist"):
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
