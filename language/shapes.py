"""The primitive kinds, once: per kind its parameters, checks, bound and character.

One entry per kind holds everything every layer needs to know about it apart from the
emitted formula (compiler/shapes.py, keyed by the same names):

- ``params``: the parameters in the language's spelling and order (a number, or a
  vector of 3); the model's flat ``Primitive.params`` tuple is them in this order, and
  the language, the model, ``sdfc dump``, the exporter and every message use these names;
- ``check``: (errors, warnings) for a parameter tuple, as (parameter, message) pairs;
- ``bound``: the radius of a ball about the local origin that contains the shape (the
  compiler's culling, compiler/bounds.py), or None for an unbounded kind;
- ``frame``: evaluated in a local frame, p_local = M (p - c) and the distance times the
  scale (a rotated kind pays a matrix multiply); spheres and planes fold their transform
  into their own constants instead;
- ``tableable``: big groups of it can be rows of a constant table (compiler/tables.py);
- ``exact`` and ``lipschitz``: what docs/shapes.md states, checked against it.

Kind order is the paper's: ties at a hit go to the first kind in it (``KINDS``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Dict, List, Optional, Tuple

Pairs = List[Tuple[str, str]]  # (parameter, message)


@dataclass(frozen=True)
class Param:
    name: str
    size: int  # 1: a number, 3: a vector


@dataclass(frozen=True)
class ShapeKind:
    name: str
    params: Tuple[Param, ...]
    check: Callable[[tuple], Tuple[Pairs, Pairs]]  # params -> (errors, warnings)
    bound: Optional[Callable[[tuple], float]]  # params -> radius about the local origin
    frame: bool
    tableable: bool
    exact: str
    lipschitz: str
    #: The solid is convex: a ray leaving its surface outwards never meets it again
    #: (compiler/march.py skips a shadow ray's own object when this holds: ``convex``).
    convex: bool = False

    @property
    def arity(self) -> int:
        """Numbers in the model's flat parameter tuple."""
        return sum(p.size for p in self.params)

    def values(self, params: tuple) -> Dict[str, object]:
        """The flat tuple as {name: number or 3-tuple}, in the language's spelling."""
        out, at = {}, 0
        for p in self.params:
            out[p.name] = params[at] if p.size == 1 else tuple(params[at:at + 3])
            at += p.size
        return out

    def flatten(self, values: Dict[str, object]) -> tuple:
        """{name: value} (every parameter given) -> the model's flat tuple."""
        out = []
        for p in self.params:
            v = values[p.name]
            out += [v] if p.size == 1 else list(v)
        return tuple(float(x) for x in out)


def _num(x: float) -> str:
    return f"{x:.6g}"


def _len(v) -> float:
    return math.sqrt(sum(c * c for c in v))


def _vec(v) -> str:
    return "(" + ", ".join(_num(c) for c in v) + ")"


def _positive(name: str, value: float, what: str) -> Pairs:
    return [] if value > 0.0 else [(name, f"{what} must be > 0, got {_num(value)}")]


#: A plane normal this close to unit length is taken as meant to be unit (the paper's
#: room walls are written to 4 decimals); past it the check warns.
NORMAL_TOLERANCE = 1e-3


def _check_plane(p) -> Tuple[Pairs, Pairs]:
    length = math.sqrt(sum(c * c for c in p[:3]))
    if length == 0.0:
        return [("normal", "plane normal has zero length")], []
    if abs(length - 1.0) > NORMAL_TOLERANCE:
        return [], [("normal", f"plane normal {_vec(p[:3])} has length {_num(length)}, not 1; "
                               "distances are scaled by that length")]
    return [], []


def _check_sphere(p) -> Tuple[Pairs, Pairs]:
    return _positive("radius", p[0], "sphere radius"), []


def _check_extents(kind: str, e) -> Tuple[Pairs, Pairs]:
    """Extents >= 0, at most one of them 0: a box (or frame) flat along one axis is a
    rectangle (the paper's renderer draws it, and its distance is exact); flat along two
    or three it is a segment or a point, which no ray can hit (refused)."""
    if min(e) < 0.0:
        return [("extents", f"{kind} extents must all be >= 0, got {_vec(e)}")], []
    zeros = sum(1 for c in e if c == 0.0)
    if zeros > 1:
        return [("extents", f"{kind} extents {_vec(e)} have {zeros} zeros: a {kind} needs at least "
                            "two positive extents")], []
    if zeros == 1:
        axis = "xyz"[list(e).index(0.0)]
        return [], [("extents", f"{kind} extents {_vec(e)} are 0 along {axis}: it is flat, a rectangle "
                                "of no thickness")]
    return [], []


def _check_box(p) -> Tuple[Pairs, Pairs]:
    return _check_extents("box", p[:3])


def _check_boxframe(p) -> Tuple[Pairs, Pairs]:
    errors, warnings = _check_extents("boxframe", p[:3])
    errors = errors or _positive("thickness", p[3], "boxframe thickness")
    smallest = min(c for c in p[:3] if c > 0.0) if not errors else 0.0
    if not errors and p[3] > smallest:
        errors = [("thickness", f"boxframe thickness {_num(p[3])} is larger than its smallest "
                                f"{'positive ' if min(p[:3]) == 0.0 else ''}extent {_num(smallest)}")]
    return errors, ([] if errors else warnings)


def _check_torus(p) -> Tuple[Pairs, Pairs]:
    """minor > 0 (a torus of minor radius 0 is a circle, which no ray can hit);
    major >= 0: major 0 is the limit of a spindle torus, a ball of the minor radius."""
    if p[0] < 0.0:
        return [("major", f"torus major radius must be >= 0, got {_num(p[0])}")], []
    errors = _positive("minor", p[1], "torus minor radius")
    if errors or p[1] <= p[0]:
        return errors, []
    if p[0] == 0.0:
        return [], [("major", f"torus major radius is 0: it is a ball of radius {_num(p[1])}")]
    return [], [("minor", f"torus minor radius {_num(p[1])} is larger than its major radius {_num(p[0])}; "
                          "the torus intersects itself and its distance is a bound")]


def _check_capsule(p) -> Tuple[Pairs, Pairs]:
    errors = _positive("radius", p[6], "capsule radius")
    if not errors and p[:3] == p[3:6]:
        errors = [("b", f"capsule ends a and b are the same point {_vec(p[:3])}; a sphere is meant")]
    return errors, []


def _check_cylinder(p) -> Tuple[Pairs, Pairs]:
    return _positive("radius", p[0], "cylinder radius") or _positive("height", p[1], "cylinder height"), []


def _check_cone(p) -> Tuple[Pairs, Pairs]:
    errors = _positive("height", p[0], "cone height")
    for name, r in (("bottom", p[1]), ("top", p[2])):
        if not errors and r < 0.0:
            errors = [(name, f"cone {name} radius must be >= 0, got {_num(r)}")]
    if not errors and p[1] == 0.0 and p[2] == 0.0:
        errors = [("bottom", "cone bottom and top radii are both 0; the cone is a line")]
    return errors, []


def _check_roundbox(p) -> Tuple[Pairs, Pairs]:
    errors = ([] if min(p[:3]) > 0.0 else [("extents", f"roundbox extents must all be > 0, got {_vec(p[:3])}")]
              or _positive("radius", p[3], "roundbox radius"))
    if not errors and p[3] > min(p[:3]):
        errors = [("radius", f"roundbox radius {_num(p[3])} is larger than its smallest extent "
                             f"{_num(min(p[:3]))}")]
    return errors, []


def _check_ellipsoid(p) -> Tuple[Pairs, Pairs]:
    if min(p[:3]) <= 0.0:
        return [("radii", f"ellipsoid radii must all be > 0, got {_vec(p[:3])}")], []
    return [], []


def _check_octahedron(p) -> Tuple[Pairs, Pairs]:
    return _positive("size", p[0], "octahedron size"), []


def _check_hexprism(p) -> Tuple[Pairs, Pairs]:
    return _positive("radius", p[0], "hexprism radius") or _positive("height", p[1], "hexprism height"), []


def _check_link(p) -> Tuple[Pairs, Pairs]:
    errors = (_positive("length", p[0], "link length") or _positive("major", p[1], "link major radius")
              or _positive("minor", p[2], "link minor radius"))
    if errors or p[2] <= p[1]:
        return errors, []
    return [], [("minor", f"link minor radius {_num(p[2])} is larger than its major radius {_num(p[1])}; "
                          "the link intersects itself")]


SHAPES: Dict[str, ShapeKind] = {k.name: k for k in (
    ShapeKind("plane", (Param("normal", 3),), _check_plane, None, frame=False, tableable=False,
              exact="exact for a unit normal", lipschitz="|n|", convex=True),
    ShapeKind("sphere", (Param("radius", 1),), _check_sphere, lambda p: p[0], frame=False, tableable=True,
              exact="exact", lipschitz="1", convex=True),
    ShapeKind("box", (Param("extents", 3),), _check_box, lambda p: math.sqrt(p[0] ** 2 + p[1] ** 2 + p[2] ** 2),
              frame=True, tableable=True, exact="exact", lipschitz="1", convex=True),
    ShapeKind("boxframe", (Param("extents", 3), Param("thickness", 1)), _check_boxframe,
              lambda p: math.sqrt(p[0] ** 2 + p[1] ** 2 + p[2] ** 2), frame=True, tableable=True,
              exact="exact", lipschitz="1"),
    ShapeKind("torus", (Param("major", 1), Param("minor", 1)), _check_torus, lambda p: p[0] + p[1],
              frame=True, tableable=True, exact="exact (a bound inside a spindle torus)", lipschitz="1"),
    ShapeKind("capsule", (Param("a", 3), Param("b", 3), Param("radius", 1)), _check_capsule,
              lambda p: max(_len(p[:3]), _len(p[3:6])) + p[6], frame=True, tableable=True,
              exact="exact", lipschitz="1", convex=True),
    ShapeKind("cylinder", (Param("radius", 1), Param("height", 1)), _check_cylinder,
              lambda p: math.hypot(p[0], p[1]), frame=True, tableable=True, exact="exact", lipschitz="1",
              convex=True),
    ShapeKind("cone", (Param("height", 1), Param("bottom", 1), Param("top", 1)), _check_cone,
              lambda p: math.hypot(p[0], max(p[1], p[2])), frame=True, tableable=True,
              exact="exact", lipschitz="1", convex=True),
    ShapeKind("roundbox", (Param("extents", 3), Param("radius", 1)), _check_roundbox,
              lambda p: _len(p[:3]), frame=True, tableable=True, exact="exact", lipschitz="1", convex=True),
    ShapeKind("ellipsoid", (Param("radii", 3),), _check_ellipsoid, lambda p: max(p[:3]), frame=True,
              tableable=True, exact="a bound (exact for equal radii)", lipschitz="1", convex=True),
    ShapeKind("octahedron", (Param("size", 1),), _check_octahedron, lambda p: p[0], frame=True,
              tableable=True, exact="a bound", lipschitz="1", convex=True),
    ShapeKind("hexprism", (Param("radius", 1), Param("height", 1)), _check_hexprism,
              lambda p: math.hypot(2.0 * p[0] / math.sqrt(3.0), p[1]), frame=True, tableable=True,
              exact="exact", lipschitz="1", convex=True),
    ShapeKind("link", (Param("length", 1), Param("major", 1), Param("minor", 1)), _check_link,
              lambda p: p[0] + p[1] + p[2], frame=True, tableable=True, exact="exact", lipschitz="1"),
)}

#: Kind order of the paper; ties at a hit go to the first kind in this order.
KINDS = tuple(SHAPES)
