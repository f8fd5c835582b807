"""The hit-object rule, once: which object a ray that stopped at point p has hit.

The rule (the paper's): the first object in kind order (plane, sphere, box, boxframe,
torus, then CSG; file order within a kind) whose distance is within the hit threshold
``hit_epsilon * t``; where none is (a ray that ran out of steps), the nearest object,
ties to the first; no object when every distance is +inf or NaN.

"First in kind order" is "smallest key": ``key_of(obj) = kind rank << INDEX_BITS |
index``, so the rule is a fold of per-object states under one associative, commutative
``combine``, and every layout and object source evaluates it the way it evaluates
distances: one object after another (code objects, in key order: ``add(ordered=True)``
drops the key comparisons that order makes redundant), the rows of a table in a loop
(``add``), or the lanes of an object-layout pack folded pairwise (``leaf`` + ``combine``
+ ``fold``). The result is the same object whichever way the fold went.

A state is (first, near_d, near): the smallest key within the threshold (NO_KEY: none),
the smallest finite distance seen, and the smallest key at that distance (NO_KEY: none).
"""
from __future__ import annotations

from llvmlite import ir

from sdfc.language.model import KINDS

from .lanes import I32, Lanes, int_const, poison, splat

_KIND_RANK = {k: i for i, k in enumerate(KINDS)}
INDEX_BITS = 24  # key = kind rank << INDEX_BITS | object index
NO_KEY = 0x7FFFFFFF


def kind_key(kind: str) -> int:
    """The high bits of the keys of a kind's objects."""
    return _KIND_RANK.get(kind, len(KINDS)) << INDEX_BITS


def key_of(obj) -> int:
    return kind_key(obj.kind) | obj.index


class Identify:
    """The rule over the lanes of ``e`` (W rays, or one ray at W = 1), at threshold
    ``thr`` (an operand of e's width)."""

    def __init__(self, e: Lanes, thr):
        self.e, self.b = e, e.b
        self.thr = e.const(thr)
        self.width = e.width

    def _key(self, value: int, width: int = 0):
        return int_const(width or self.width, value)

    def start(self):
        return [self._key(NO_KEY), self.e.const(float("inf")), self._key(NO_KEY)]

    def add(self, state, d, key, ordered: bool = False):
        """One object's distance ``d`` with key ``key`` folded into ``state``.
        ``ordered``: every key added so far is smaller than this one (code objects
        in kind order), so 'first' is 'not yet found' and 'nearest' is strictly closer."""
        e, b = self.e, self.b
        first, near_d, near = state
        d = e.const(d)
        within = e.le(d, self.thr)
        closer = e.lt(d, near_d)
        if ordered:
            within = b.and_(b.icmp_signed("==", first, self._key(NO_KEY)), within)
        elif not isinstance(first, ir.Constant):  # something may be there already
            within = b.and_(within, b.icmp_signed("<", key, first))
            tie = b.and_(b.fcmp_ordered("==", d, near_d), b.icmp_signed("<", key, near))
            closer = b.or_(closer, b.and_(tie, e.lt(d, float("inf"))))
        return [b.select(within, key, first), b.select(closer, d, near_d), b.select(closer, key, near)]

    # -- folds over lanes (object-layout packs: one ray, objects in the lanes) ----------
    def leaf(self, d, keys, width: int):
        """The states of ``width`` objects side by side (d and keys: vectors, or scalars
        at width 1), at this rule's scalar threshold."""
        b = self.b
        ew = Lanes(b, width, "f32" if self.e.scalar == ir.FloatType() else "f64")
        thr = splat(b, self.thr, width)
        no = self._key(NO_KEY, width)
        finite = ew.lt(d, float("inf"))  # false for +inf and NaN: never 'nearest'
        return [b.select(ew.le(d, thr), keys, no), b.select(finite, d, ew.const(float("inf"))),
                b.select(finite, keys, no)]

    def combine(self, x, y):
        """The state of two disjoint sets of objects from theirs (any width, lane-wise)."""
        b = self.b
        (f1, d1, k1), (f2, d2, k2) = x, y
        first = b.select(b.icmp_signed("<", f2, f1), f2, f1)
        closer = b.or_(b.fcmp_ordered("<", d2, d1),
                       b.and_(b.fcmp_ordered("==", d2, d1), b.icmp_signed("<", k2, k1)))
        return [first, b.select(closer, d2, d1), b.select(closer, k2, k1)]

    def fold(self, state, width: int):
        """A state of ``width`` lanes folded to one lane (one ray)."""
        b = self.b
        while width > 1:
            half = width // 2
            lo = [_half(b, v, width, 0) for v in state]
            hi = [_half(b, v, width, half) for v in state]
            state = self.combine(lo, hi)
            width = half
        return state

    def result(self, state, name: str = "obj.id"):
        """Object index per lane, -1 for none."""
        b = self.b
        first, _, near = state
        no = self._key(NO_KEY)
        key = b.select(b.icmp_signed("!=", first, no), first, near)
        index = b.and_(key, self._key((1 << INDEX_BITS) - 1))
        return b.select(b.icmp_signed("==", key, no), self._key(-1), index, name=name)


def _half(b, v, width: int, start: int):
    """Lanes start .. start + width/2 of v (one scalar when that is one lane)."""
    half = width // 2
    if half == 1:
        return b.extract_element(v, I32(start))
    mask = ir.Constant(ir.VectorType(I32, half), [I32(start + i) for i in range(half)])
    return b.shuffle_vector(v, poison(v.type), mask)

