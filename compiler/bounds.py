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

from dataclasses import dataclass
from typing import Optional

from sdfc.language.bounds import Ball, merge_balls, node_ball  # noqa: F401 - the balls, once

LEAF_SIZE = 3  # a node with at most this many objects evaluates them without a test
MARGIN = 1e-4  # relative widening of every ball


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

