"""Compile-time bounding spheres and a bounding hierarchy, for exact culling in the march.

Every shape sdfc compiles (except planes) satisfies d(p) >= |p - c| - R for a ball
(c, R) that contains it: exact distances do by the triangle inequality, and so do the
bounds sdfc uses (spindle torus, CSG: union/intersect keep a ball of all children,
subtract the first child's, smooth_union widens it by k/4). So when a cluster's ball
is no closer than the current minimum for every live lane, skipping the cluster leaves
the minimum exactly as it was: the image and the step counts do not change, only the
work does. Balls are widened by a relative margin far above float rounding so the
skip test errs on the side of evaluating.

Centres are camera-relative, like every other kernel constant.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

from sdfc.language.model import Csg, Node, Primitive
from sdfc.language.shapes import SHAPES

Ball = Tuple[Tuple[float, float, float], float]

LEAF_SIZE = 3  # a node with at most this many objects evaluates them without a test
MARGIN = 1e-4  # relative widening of every ball


def _prim_ball(prim: Primitive, camera) -> Optional[Ball]:
    """The kind's own bound (language/shapes.py) about the primitive's centre."""
    bound = SHAPES[prim.kind].bound
    if bound is None:
        return None
    tr = prim.transform
    c = tuple(o - k for o, k in zip(tr.offset, camera))
    return c, bound(prim.params) * tr.scale


def merge_balls(balls) -> Ball:
    """A ball containing all given balls (centroid of centres; not minimal, always valid)."""
    n = len(balls)
    c = tuple(sum(b[0][i] for b in balls) / n for i in range(3))
    r = max(math.dist(c, b[0]) + b[1] for b in balls)
    return c, r


def node_ball(node: Node, camera) -> Optional[Ball]:
    if isinstance(node, Primitive):
        return _prim_ball(node, camera)
    assert isinstance(node, Csg)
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


@dataclass
class BoundsNode:
    ball: Optional[Ball]  # None: never culled
    objects: tuple  # KernelObjects evaluated directly (leaf)
    children: tuple  # BoundsNodes

    @property
    def size(self) -> int:
        return len(self.objects) + sum(c.size for c in self.children)


def widen(ball: Ball) -> Ball:
    c, r = ball
    return c, r * (1.0 + 10 * MARGIN) + MARGIN * (1.0 + max(abs(x) for x in c))


def _split(items, leaf_size: int) -> BoundsNode:
    balls = [b for _, b in items]
    ball = widen(merge_balls(balls))
    if len(items) <= leaf_size:
        return BoundsNode(ball, tuple(o for o, _ in items), ())
    spread = [max(b[0][i] for b in balls) - min(b[0][i] for b in balls) for i in range(3)]
    axis = spread.index(max(spread))
    items = sorted(items, key=lambda it: (it[1][0][axis], it[0].index))
    mid = len(items) // 2
    return BoundsNode(ball, (), (_split(items[:mid], leaf_size), _split(items[mid:], leaf_size)))


def build_hierarchy(objects, camera, leaf_size: int = LEAF_SIZE) -> BoundsNode:
    """Root: unbounded objects first (evaluated always), then a median-split tree."""
    unbounded, bounded = [], []
    for obj in objects:
        ball = node_ball(obj.node, camera)
        (bounded if ball is not None else unbounded).append((obj, ball))
    kids = (_split(bounded, leaf_size),) if bounded else ()
    return BoundsNode(None, tuple(o for o, _ in unbounded), kids)

