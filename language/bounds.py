"""Bounding balls of the scene model's nodes: a ball (c, R) that contains a node's
surface and satisfies d(p) >= |p - c| - R for the node's distance d.

Exact distances satisfy it by the triangle inequality; the bound kinds do by their own
formulas (docs/shapes.md, "Culling by bounding balls"); CSG: union keeps a ball of all
children, intersect the smallest, subtract the first child's; smooth_union widens by
k/4, round by r, onion by t; a finite repeat holds every copy; an infinite one has none.
The compiler culls by them (compiler/bounds.py, centres relative to the camera) and the
front end checks that a repeat's shapes fit in their cell by them.
"""
from __future__ import annotations

import math
from typing import Optional, Tuple

from .model import Csg, Node, Primitive
from .shapes import SHAPES

Ball = Tuple[Tuple[float, float, float], float]

ORIGIN = (0.0, 0.0, 0.0)


def _prim_ball(prim: Primitive, camera) -> Optional[Ball]:
    """The kind's own bound (language/shapes.py) about the primitive's centre."""
    bound = SHAPES[prim.kind].bound
    if bound is None:
        return None
    tr = prim.transform
    c = tuple(o - k for o, k in zip(tr.offset, camera))
    return c, bound(prim.params) * tr.scale


def rows_of(tuples, k: int):
    """An (n, k) float64 array of n k-tuples of numbers (2-3x numpy.array's speed on a list of tuples)."""
    import itertools

    import numpy as np

    return np.fromiter(itertools.chain.from_iterable(tuples), np.float64, k * len(tuples)).reshape(-1, k)


def merge_balls(balls) -> Ball:
    """A ball containing all given balls (centroid of centres; not minimal, always valid)."""
    n = len(balls)
    c = tuple(sum(b[0][i] for b in balls) / n for i in range(3))
    r = max(math.dist(c, b[0]) + b[1] for b in balls)
    return c, r


def node_ball(node: Node, camera=ORIGIN) -> Optional[Ball]:
    """The node's ball, its centre relative to ``camera`` (computed in f64)."""
    if isinstance(node, Primitive):
        return _prim_ball(node, camera)
    assert isinstance(node, Csg)
    if node.op == "repeat":
        return repeat_ball(node, camera)
    if node.op in DEFORMS:
        return DEFORMS[node.op].of(node).ball(child_balls(node, camera), camera)
    if node.op in ("subtract", "smooth_subtract"):  # never below the first child's distance
        return node_ball(node.children[0], camera)
    kids = [node_ball(c, camera) for c in node.children]
    if node.op in ("intersect", "smooth_intersect"):  # never below any child's distance
        known = [k for k in kids if k is not None]
        return min(known, key=lambda b: b[1]) if known else None
    if any(k is None for k in kids):
        return None
    c, r = merge_balls(kids)
    # smooth_union subtracts at most k/4; round grows by r and onion's shell by t
    grow = {"smooth_union": node.radius / 4.0, "round": node.radius, "onion": node.radius}
    return c, r + grow.get(node.op, 0.0)


def repeat_ball(node: Csg, camera=ORIGIN) -> Optional[Ball]:
    """Every copy of a finite repeat: the cell-0 ball about its centre, grown by the
    farthest copy's offset; none for a repeat without a limit on a repeated axis."""
    rep = Repeat.of(node)
    kid = union_ball(node, camera)
    if kid is None or any(c > 0.0 and lim < 0.0 for c, lim in zip(rep.cell, rep.limit)):
        return None
    far = math.sqrt(sum((c * max(lim, 0.0)) ** 2 for c, lim in zip(rep.cell, rep.limit)))
    return kid[0], kid[1] + rep.scale * far


def union_ball(node: Csg, camera=ORIGIN) -> Optional[Ball]:
    """The ball of a node's children taken together (None if any is unbounded)."""
    kids = child_balls(node, camera)
    return None if kids is None else merge_balls(kids)


def child_balls(node: Csg, camera=ORIGIN):
    """Each child's ball, or None if any child is unbounded."""
    kids = [node_ball(c, camera) for c in node.children]
    return None if any(k is None for k in kids) else kids


class Repeat:
    """A repeat node's numbers (``Csg.params``): its frame (local -> world:
    p_world = scale * rotation @ p_local + origin), its cell in local units (0: that
    axis is not repeated) and its limit per axis (copies -l..l; -1: no limit)."""

    def __init__(self, origin, rotation, scale, cell, limit):
        self.origin, self.rotation, self.scale, self.cell, self.limit = origin, rotation, scale, cell, limit

    @classmethod
    def of(cls, node: Csg) -> "Repeat":
        p = node.params
        return cls(tuple(p[0:3]), tuple(p[3:12]), p[12], tuple(p[13:16]), tuple(p[16:19]))

    def pack(self) -> tuple:
        return tuple(self.origin) + tuple(self.rotation) + (self.scale,) + tuple(self.cell) + tuple(self.limit)

    def local(self, v):
        """A world vector (relative to the origin) in local units: rotation^T v / scale."""
        m = self.rotation
        return tuple((m[i] * v[0] + m[3 + i] * v[1] + m[6 + i] * v[2]) / self.scale for i in range(3))

    def reach(self, balls, camera=ORIGIN):
        """Per axis, local units: how far the cell-0 shapes reach from the origin along
        it, the largest over the children's balls of |centre| + radius."""
        out = [0.0, 0.0, 0.0]
        for centre, r in balls:
            c = self.local(tuple(centre[i] - (self.origin[i] - camera[i]) for i in range(3)))
            out = [max(o, abs(ci) + r / self.scale) for o, ci in zip(out, c)]
        return tuple(out)

    def extents(self, balls, camera=ORIGIN):
        """Per axis, local units: how far every copy reaches from the origin, or None
        for an axis repeated without a limit."""
        return tuple(r if c <= 0.0 else (c * lim + r if lim >= 0.0 else None)
                     for c, lim, r in zip(self.cell, self.limit, self.reach(balls, camera)))

    def gaps(self, balls, camera=ORIGIN):
        """Per repeated axis, local units: half the cell minus the reach. A copy's
        neighbours lie at least this far beyond the cell's faces; it must be > 0 (the
        shapes fit in their cell). Balls: the children's, with ``camera`` subtracted."""
        return tuple(cell / 2.0 - r if cell > 0.0 else math.inf for cell, r in zip(self.cell, self.reach(balls, camera)))


#: A twist whose step scale 1 / L falls below this gets a warning: marching it is slow.
LOOSE_TWIST = 4.0


class Twist:
    """A twist node's numbers (``Csg.params``): its frame, as a repeat's, and its rate in
    radians per local unit along the local y axis. The turn is about that axis (AXIS),
    so it keeps every point's distance from it and its height along it."""

    AXIS = 1

    def __init__(self, origin, rotation, scale, rate):
        self.origin, self.rotation, self.scale, self.rate = origin, rotation, scale, rate

    @classmethod
    def of(cls, node: Csg) -> "Twist":
        p = node.params
        return cls(tuple(p[0:3]), tuple(p[3:12]), p[12], p[13])

    def pack(self) -> tuple:
        return tuple(self.origin) + tuple(self.rotation) + (self.scale, self.rate)

    def _local(self, centre, camera):
        return Repeat(self.origin, self.rotation, self.scale, (0.0,) * 3, (0.0,) * 3).local(
            tuple(centre[i] - (self.origin[i] - camera[i]) for i in range(3)))

    def reach(self, balls, camera=ORIGIN) -> float:
        """How far from the local axis (y) the shapes reach (local units); the turn keeps it."""
        out = 0.0
        across = [i for i in range(3) if i != self.AXIS]
        for centre, r in balls:
            c = self._local(centre, camera)
            out = max(out, math.hypot(c[across[0]], c[across[1]]) + r / self.scale)
        return out

    def lipschitz(self, balls, camera=ORIGIN) -> float:
        """L of the twisted distance within the reach: the twist's Jacobian has norm
        a / 2 + sqrt(1 + a^2 / 4) with a = |rate| * reach."""
        a = abs(self.rate) * self.reach(balls, camera)
        return a / 2.0 + math.sqrt(1.0 + a * a / 4.0)

    def ball(self, balls, camera=ORIGIN) -> Optional[Ball]:
        """A ball on the axis holding the twisted shapes: they stay within the reach of
        the axis and within the children's ball's height along it."""
        if balls is None:
            return None
        (c, r) = merge_balls(balls)
        y = self._local(c, camera)[self.AXIS]
        m, s, k = self.rotation, self.scale, self.AXIS
        centre = tuple(self.origin[i] - camera[i] + s * m[3 * i + k] * y for i in range(3))
        return centre, s * math.hypot(self.reach(balls, camera), r / s)


class Bend(Twist):
    """A bend node's numbers, as a twist's: the shapes' local xy plane turned about the
    local z axis (AXIS) by ``rate`` radians per unit of local x, so a bar along x curves
    towards +y at both ends for a positive rate. The turn keeps every point's distance
    from the z axis and its z."""

    AXIS = 2

    def lipschitz(self, balls, camera=ORIGIN) -> float:
        """L of the bent distance within the reach: the bend's Jacobian is a rotation
        times I + u e_x^T with |u| = |rate| |q_xy|, of norm at most 1 + a (a = |rate|
        reach; reached where u is along e_x)."""
        return 1.0 + abs(self.rate) * self.reach(balls, camera)


#: The deforming operators, by name: their numbers (``Csg.params``) and bounds.
DEFORMS = {"twist": Twist, "bend": Bend}
