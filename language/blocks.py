"""What each block of the language accepts: its properties, their types and defaults.

One table drives the parser (which names are properties of which block), the evaluator
(type checks, defaults, required properties), the exporter and the reference test that
checks ``docs/language.md`` mentions every property. The ``render`` block is derived
from the ``Settings`` dataclass, so a new setting is a new property with no edit here.
"""
from __future__ import annotations

from dataclasses import fields

from .model import CSG_OPS, KINDS, OP_PARAM, Settings
from .shapes import SHAPES

# Value types, named as messages say them ("radius must be a number, got a vector").
NUM = "a number"
VEC = "a vector"
INT = "a whole number"
BOOL = "true or false"
WORD = "a name"
MATERIAL = "a material"

#: Placement shared by every primitive.
PLACEMENT = {"position": VEC, "rotation": VEC, "material": MATERIAL}

#: Own parameters per primitive kind, in the order they map onto ``PARAMS[kind]``
#: (language/shapes.py: a parameter of size 3 is a vector, of size 1 a number).
SHAPE_PARAMS = {kind: {p.name: VEC if p.size == 3 else NUM for p in shape.params}
                for kind, shape in SHAPES.items()}

#: Groups and CSG operations: a transform, an inherited material, and children.
CONTAINER_PROPS = {"translate": VEC, "rotate": VEC, "scale": NUM, "material": MATERIAL}

_SETTING_TYPES = {"int": INT, "float": NUM, "str": WORD, "Vec3": VEC}

PROPS = {
    "camera": {"position": VEC, "rotation": VEC, "look_at": VEC, "up": VEC, "fov": NUM},
    "render": {f.name: _SETTING_TYPES[str(f.type)] for f in fields(Settings) if f.name != "span"},
    "material": {"color": VEC, "reflection": NUM, "shininess": NUM, "ao": NUM},
    "light": {"position": VEC, "emission": VEC, "shadows": BOOL, "softness": NUM},
    "group": CONTAINER_PROPS,
    **{kind: {**SHAPE_PARAMS[kind], **PLACEMENT} for kind in KINDS},
    **{op: {**CONTAINER_PROPS, **({OP_PARAM[op]: NUM} if op in OP_PARAM else {})} for op in CSG_OPS},
    "repeat": {**CONTAINER_PROPS, "cell": VEC, "limit": VEC},
    "twist": {**CONTAINER_PROPS, "rate": NUM},
    "bend": {**CONTAINER_PROPS, "rate": NUM},
}

REQUIRED = {
    "material": ("color",),
    "light": ("position", "emission"),
    **{op: (name,) for op, name in OP_PARAM.items()},
    "repeat": ("cell",),
    "twist": ("rate",),
    "bend": ("rate",),
    **{kind: tuple(SHAPE_PARAMS[kind]) for kind in KINDS},
}

#: The allowed names of each ``WORD`` setting.
CHOICES = {
    "pattern": ("grid", "rotated", "random"),
    "normal_method": ("central", "tetra", "forward"),
    "precision": ("f32", "f64"),
    "display": ("linear", "srgb", "filmic"),
}

SHAPES = KINDS
CONTAINERS = ("group",) + CSG_OPS
#: Blocks that may appear as statements (``material`` also as a declaration).
BLOCKS = ("camera", "render", "material", "light") + SHAPES + CONTAINERS
KEYWORDS = ("let", "for", "in", "include", "true", "false")
STATEMENTS = ("let", "for", "include") + BLOCKS

