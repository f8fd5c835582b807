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

The hierarchy (``build_flat``, and ``build_hierarchy`` over it) is built for traversal:
binary, each node cut along its centres' widest axis where the surface-area cost of the
two parts' boxes is least, built top-down in C (runtime/tree.c: the items sorted along
each axis once and the orders split per node, O(n log n); 10^5 objects in 0.1-0.16 s),
each node's ball the
smaller of two candidates over all of its objects, and its box the axis-aligned box of
their balls. The object tables read it as preorder arrays (``FlatTree``); the inlined
code as ``BoundsNode``s. The inlined code
(emit_ray) is emitted under it in a fixed order and tests balls; the table walk and the
identify step (compiler/tables.py) go over it nearest child first and test boxes
(``box_bound``): a box holding a ball is nowhere farther than the ball, so its signed
distance is a lower bound as well, and for a flat cluster (spheres on a floor, whose
ball reaches far above them) a much tighter one.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

from sdfc.language.bounds import Ball, merge_balls, node_ball  # noqa: F401 - the balls, once

Box = tuple  # ((lo x, y, z), (hi x, y, z))

LEAF_SIZE = 3  # a node with at most this many objects evaluates them without a test
MARGIN = 1e-4  # relative widening of every ball


@dataclass
class BoundsNode:
    ball: Optional[Ball]  # None: never culled
    objects: tuple  # KernelObjects evaluated directly (leaf)
    children: tuple  # BoundsNodes
    box: Optional[Box] = None  # (lo, hi): the axis-aligned box of the objects' balls, widened

    @property
    def size(self) -> int:
        return len(self.objects) + sum(c.size for c in self.children)


def widen(ball: Ball) -> Ball:
    c, r = ball
    return c, r * (1.0 + 10 * MARGIN) + MARGIN * (1.0 + max(abs(x) for x in c))


def box_bound(p, box) -> float:
    """The signed distance from point p to a box (the bound the table walk tests): a box
    holding a ball holds every point of it, so this is at most |p - c| - r for each
    ball (c, r) inside, hence at most each of their objects' distances; negative inside."""
    (lo, hi) = box
    q = [max(l - x, x - h) for x, l, h in zip(p, lo, hi)]
    return math.sqrt(sum(max(v, 0.0) ** 2 for v in q)) + min(max(q), 0.0)


@dataclass
class FlatTree:
    """A binary hierarchy as arrays, its nodes in preorder (a node's left child is the
    node after it). Per node: its ball (``centre``, ``radius``, widened) and box (``lo``,
    ``hi``, widened), the preorder index of its right child (``right``, -1 for a leaf)
    and for a leaf its items, ``items[first:first + count]`` (positions in the input, in
    the order the build left them; leaves follow one another in preorder)."""

    centre: object  # (N, 3) float64
    radius: object  # (N,)
    lo: object  # (N, 3)
    hi: object  # (N, 3)
    right: object  # (N,) int64
    first: object  # (N,) int64, 0 for inner nodes
    count: object  # (N,) int64, 0 for inner nodes
    items: object  # (n,) int64
    depth: int  # nodes on the longest root-to-leaf path

    @property
    def size(self) -> int:
        return len(self.right)


def build_flat(centres, radii, leaf_size: int) -> FlatTree:
    """The tree over n items (balls: ``centres`` (n, 3), ``radii``, raw), built top-down
    by runtime/tree.c: each node's items sorted along the widest axis of their centres
    and cut where the surface-area cost area(box of the first k balls) * k + area(box
    of the rest) * (m - k) is least, ties to the most even cut; from depth
    ceil(log2 n) on every cut is the most even one (surface-area cuts can peel off one
    object at a time where objects share a centre; this keeps the depth within
    2 ceil(log2 n) + 1 whatever the scene). A node's ball is the smaller of two about
    its items, its box theirs, both widened by ``widen``'s margins. In C, O(n log n):
    10^5 objects in 0.1-0.16 s, where the same build level by level in numpy took ~2 s."""
    from sdfc.runtime.library import Runtime

    t = Runtime.load().build_tree(centres, radii, leaf_size)
    return FlatTree(t["centre"], t["radius"], t["lo"], t["hi"], t["right"], t["first"], t["count"], t["items"],
                    t["depth"])


def _build(items, balls, leaf_size: int) -> BoundsNode:
    """``build_flat`` over ``items`` (with their raw balls) as BoundsNodes, for the
    inlined code; built from the last node back, so no recursion."""
    flat = build_flat([b[0] for b in balls], [b[1] for b in balls], leaf_size)
    cs, rs, los, his = flat.centre.tolist(), flat.radius.tolist(), flat.lo.tolist(), flat.hi.tolist()
    right, first, count, at = flat.right.tolist(), flat.first.tolist(), flat.count.tolist(), flat.items.tolist()
    nodes = [None] * flat.size
    for i in range(flat.size - 1, -1, -1):
        ball, box = (tuple(cs[i]), rs[i]), (tuple(los[i]), tuple(his[i]))
        if right[i] < 0:
            nodes[i] = BoundsNode(ball, tuple(items[j] for j in at[first[i]:first[i] + count[i]]), (), box)
        else:
            nodes[i] = BoundsNode(ball, (), (nodes[i + 1], nodes[right[i]]), box)
    return nodes[0]


def build_hierarchy(objects, camera, leaf_size: int = LEAF_SIZE, balls_of=None) -> BoundsNode:
    """Root: unbounded objects first (evaluated always), then a binary tree over the
    bounded ones, cut by surface-area cost (``_build``). ``balls_of``: every object's
    ``node_ball``, in order, when the caller has them already."""
    unbounded, bounded, balls = [], [], []
    for i, obj in enumerate(objects):
        ball = node_ball(obj.node, camera) if balls_of is None else balls_of[i]
        if ball is None:
            unbounded.append(obj)
        else:
            bounded.append(obj)
            balls.append(ball)
    kids = (_build(bounded, balls, leaf_size),) if bounded else ()
    return BoundsNode(None, tuple(unbounded), kids)


def depth(node: BoundsNode) -> int:
    """Nodes on the longest path from ``node`` down to a leaf, ``node`` included."""
    return 1 + max((depth(c) for c in node.children), default=0)
