"""Distance functions of the primitives and CSG operators, written once for every layout.

Each ``sd_*`` takes a ``Lanes`` emitter, a point already in the primitive's local frame
(a 3-tuple of operands) and the primitive's parameters (operands: splats in ray layout,
per-lane constants in object layout). The docstrings state the formula's source, whether
it is an exact distance or a bound, and its Lipschitz factor; ``docs/shapes.md`` is
checked against them by tests/language/test_docs_shapes.py.
"""
from __future__ import annotations

from .lanes import Lanes


def sd_sphere(e: Lanes, p, radius):
    """|p| - r. Exact. Lipschitz 1. (Hart 1996.)"""
    return e.sub(e.length3(p), radius)


def sd_plane(e: Lanes, p, normal, offset=0.0):
    """dot(n, p) - offset, n as given (not normalized: the paper's convention).

    Exact for |n| = 1; for |n| != 1 the value is |n| times the distance, so it is a
    bound only when |n| <= 1. Lipschitz |n|. (Hart 1996.)
    """
    return e.sub(e.dot3(normal, p), offset)


def _box_q(e: Lanes, q):
    """|max(q, 0)| + min(max(qx, qy, qz), 0): the box formula on q = |p| - extents."""
    outside = e.length3(tuple(e.max(c, 0.0) for c in q))
    inside = e.min(e.max(q[0], e.max(q[1], q[2])), 0.0)
    return e.add(outside, inside)


def sd_box(e: Lanes, p, extents):
    """q = |p| - e; |max(q, 0)| + min(max(qx, qy, qz), 0). Exact. Lipschitz 1.

    (Inigo Quilez, "distance functions", sdBox.)
    """
    q = tuple(e.sub(e.abs(c), h) for c, h in zip(p, extents))
    return _box_q(e, q)


def sd_boxframe(e: Lanes, p, extents, thickness):
    """p' = |p| - e, q = |p' + t| - t; min of the box formula on (p'x, qy, qz),
    (qx, p'y, qz), (qx, qy, p'z). Exact. Lipschitz 1. (Inigo Quilez, sdBoxFrame.)
    """
    pp = tuple(e.sub(e.abs(c), h) for c, h in zip(p, extents))
    q = tuple(e.sub(e.abs(e.add(c, thickness)), thickness) for c in pp)
    a = _box_q(e, (pp[0], q[1], q[2]))
    b = _box_q(e, (q[0], pp[1], q[2]))
    c = _box_q(e, (q[0], q[1], pp[2]))
    return e.min(a, e.min(b, c))


def sd_torus(e: Lanes, p, r1, r2):
    """sqrt((sqrt(x^2 + z^2) - r1)^2 + y^2) - r2, ring in the local xz plane. Exact.
    Lipschitz 1. For r2 > r1 (spindle torus) the inner part is a bound. (Hart 1996.)
    """
    ring = e.sub(e.length2(p[0], p[2]), r1)
    return e.sub(e.length2(ring, p[1]), r2)


def op_union(e: Lanes, a, b):
    """min(a, b). Exact outside, a bound inside. Lipschitz max of the operands'."""
    return e.min(a, b)


def op_intersect(e: Lanes, a, b):
    """max(a, b). A bound (exact inside). Lipschitz max of the operands'."""
    return e.max(a, b)


def op_subtract(e: Lanes, a, b):
    """max(a, -b): a with b removed. A bound. Lipschitz max of the operands'."""
    return e.max(a, e.neg(b))


def op_smooth_union(e: Lanes, a, b, k):
    """Polynomial smooth minimum: h = max(k - |a - b|, 0) / k; min(a, b) - h^2 k / 4.

    A bound (it never exceeds min(a, b)). Lipschitz 1 for Lipschitz-1 operands.
    (Inigo Quilez, "smooth minimum", quadratic polynomial.)
    """
    h = e.mul(e.max(e.sub(k, e.abs(e.sub(a, b))), 0.0), 1.0 / k)
    return e.sub(e.min(a, b), e.mul(e.mul(h, h), 0.25 * k))


#: The formula of every primitive evaluated in a local frame (p_local = M p - shift,
#: distance * scale; compiler/objects.py): kind -> f(e, q, params) on the model's flat
#: parameter tuple. Spheres and planes fold their transform into their constants and
#: have formulas of their own above. Every emitter (each layout, object tables, the
#: normal kernel) reaches a local-frame kind through this table only.
LOCAL_SHAPES = {
    "box": lambda e, q, params: sd_box(e, q, params[:3]),
    "boxframe": lambda e, q, params: sd_boxframe(e, q, params[:3], params[3]),
    "torus": lambda e, q, params: sd_torus(e, q, params[0], params[1]),
}

#: CSG operators: op -> f(e, a, b, radius) (radius is smooth_union's blend, else unused).
OPERATORS = {
    "union": lambda e, a, b, k: op_union(e, a, b),
    "intersect": lambda e, a, b, k: op_intersect(e, a, b),
    "subtract": lambda e, a, b, k: op_subtract(e, a, b),
    "smooth_union": lambda e, a, b, k: op_smooth_union(e, a, b, k),
}


def local_distance(e: Lanes, q, kind: str, params):
    """A local-frame primitive's distance at q, already in its local frame."""
    return LOCAL_SHAPES[kind](e, q, params)


def emit_operator(e: Lanes, op: str, a, b, radius: float = 0.0):
    return OPERATORS[op](e, a, b, radius)
