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


def box_from_q(e: Lanes, q):
    """The box formula on q = |p| - e, however q was computed (far_box_q)."""
    return _box_q(e, q)


def boxframe_from_q(e: Lanes, pp, thickness):
    """The box frame formula on p' = |p| - e, however p' was computed (far_box_q)."""
    q = tuple(e.sub(e.abs(e.add(c, thickness)), thickness) for c in pp)
    a = _box_q(e, (pp[0], q[1], q[2]))
    b = _box_q(e, (q[0], pp[1], q[2]))
    c = _box_q(e, (q[0], q[1], pp[2]))
    return e.min(a, e.min(b, c))


def far_sphere(e: Lanes, p, centre, radius):
    """|p - c| - r as (|p|^2 - 2 p.c + K) / (|p - c| + r), K = |c|^2 - r^2 = (|c| - r)
    (|c| + r) in f64 by the compiler: for a sphere far larger than its distance from the
    camera (at the origin) the terms are of the size of p times c, not of c squared, so
    f32 rounds the distance at about 2^-24 |p| instead of 2^-24 r (compiler/objects.py
    GIANT_RATIO chooses it; the same value as sd_sphere's in exact arithmetic)."""
    import math

    norm = math.hypot(*centre)
    k = (norm - radius) * (norm + radius)
    pp = e.dot3(p, p)
    pc = e.dot3(p, centre)
    num = e.add(e.fma(pc, -2.0, pp), k, name="far.num")
    rel = tuple(e.sub(p[i], centre[i]) for i in range(3))
    return e.div(num, e.add(e.length3(rel), radius), name="far.sphere")


def far_torus(e: Lanes, u, shift, r1, r2):
    """sd_torus for a ring far larger than its distance from the camera: with x = ux - sx,
    z = uz - sz (u = M p the camera-relative point in the torus's axes, s its centre
    there), the ring term sqrt(x^2 + z^2) - r1 is (ux^2 + uz^2 - 2 (ux sx + uz sz) + K) /
    (sqrt(x^2 + z^2) + r1) with K = sx^2 + sz^2 - r1^2 in f64 by the compiler, as
    far_sphere's in the ring's plane; the tube term is sd_torus's (it does not cancel
    while the tube is not itself giant)."""
    k = shift[0] * shift[0] + shift[2] * shift[2] - r1 * r1
    x, z = e.sub(u[0], shift[0]), e.sub(u[2], shift[2])
    lin = e.fma(u[2], shift[2], e.mul(u[0], shift[0]))
    num = e.add(e.fma(lin, -2.0, e.fma(u[2], u[2], e.mul(u[0], u[0]))), k, name="far.ring.num")
    ring = e.div(num, e.add(e.length2(x, z), r1), name="far.ring")
    return e.sub(e.length2(ring, e.sub(u[1], shift[1])), r2)


def far_box_q(e: Lanes, u, shift, extents):
    """|u - s| - e per axis as max(u - (s + e), (s - e) - u), with s + e and s - e in
    f64 by the compiler: u = M p is the camera-relative point turned into the box's axes
    (of the size of p), s the centre there; the two planes of each axis are then
    constants of the size of their distance from the camera, so nothing of the box's
    size cancels in f32 (exactly |u - s| - e in exact arithmetic)."""
    return tuple(e.max(e.sub(u[i], shift[i] + extents[i]), e.sub(shift[i] - extents[i], u[i]))
                 for i in range(3))


def sd_boxframe(e: Lanes, p, extents, thickness):
    """p' = |p| - e, q = |p' + t| - t; min of the box formula on (p'x, qy, qz),
    (qx, p'y, qz), (qx, qy, p'z). Exact. Lipschitz 1. (Inigo Quilez, sdBoxFrame.)
    """
    pp = tuple(e.sub(e.abs(c), h) for c, h in zip(p, extents))
    return boxframe_from_q(e, pp, thickness)


def sd_torus(e: Lanes, p, r1, r2):
    """sqrt((sqrt(x^2 + z^2) - r1)^2 + y^2) - r2, ring in the local xz plane. Exact.
    Lipschitz 1. For r2 > r1 (spindle torus) the inner part is a bound. (Hart 1996.)
    """
    ring = e.sub(e.length2(p[0], p[2]), r1)
    return e.sub(e.length2(ring, p[1]), r2)


def _clamp01(e: Lanes, x):
    return e.min(e.max(x, 0.0), 1.0)


def _capped(e: Lanes, dx, dy):
    """min(max(dx, dy), 0) + |max((dx, dy), 0)|: a 2-D box distance from its (dx, dy)."""
    return e.add(e.min(e.max(dx, dy), 0.0), e.length2(e.max(dx, 0.0), e.max(dy, 0.0)))


def sd_capsule(e: Lanes, p, a, b, radius):
    """h = clamp(dot(p - a, b - a) / dot(b - a, b - a), 0, 1); |p - a - (b - a) h| - r.
    Exact. Lipschitz 1. (Inigo Quilez, "distance functions", sdCapsule.)
    """
    ba = tuple(e.sub(y, x) for x, y in zip(a, b))
    return _capsule(e, p, a, ba, e.div(1.0, e.dot3(ba, ba)), radius)


def _capsule(e: Lanes, p, a, ba, inv_dd, radius):
    pa = tuple(e.sub(c, k) for c, k in zip(p, a))
    h = _clamp01(e, e.mul(e.dot3(pa, ba), inv_dd))
    return e.sub(e.length3(tuple(e.sub(c, e.mul(k, h)) for c, k in zip(pa, ba))), radius)


def sd_cylinder(e: Lanes, p, radius, height):
    """d = (sqrt(x^2 + z^2) - r, |y| - h); min(max(dx, dy), 0) + |max(d, 0)|, axis along
    the local y. Exact. Lipschitz 1. (Inigo Quilez, "distance functions", sdCappedCylinder.)
    """
    return _capped(e, e.sub(e.length2(p[0], p[2]), radius), e.sub(e.abs(p[1]), height))


def sd_cone(e: Lanes, p, height, bottom, top):
    """q = (sqrt(x^2 + z^2), y); ca = (qx - min(qx, y < 0 ? r1 : r2), |y| - h);
    cb = q - (r2, h) + k t, k = (r2 - r1, 2h), t = clamp(dot((r2, h) - q, k) / dot(k, k), 0, 1);
    -sqrt(min(|ca|^2, |cb|^2)) where cbx < 0 and cay < 0, else +sqrt(min(|ca|^2, |cb|^2)).
    Exact. Lipschitz 1. (Inigo Quilez, "distance functions", sdCappedCone.)
    """
    kx, ky = e.sub(top, bottom), e.mul(2.0, height)
    return _cone(e, p, height, bottom, top, kx, ky, e.div(1.0, e.fma(kx, kx, e.mul(ky, ky))))


def _cone(e: Lanes, p, height, bottom, top, kx, ky, inv_kk):
    qx, qy = e.length2(p[0], p[2]), p[1]
    below = e.lt(qy, 0.0)
    cax = e.sub(qx, e.min(qx, e.select(below, bottom, top)))
    cay = e.sub(e.abs(qy), height)
    t = _clamp01(e, e.mul(e.fma(e.sub(top, qx), kx, e.mul(e.sub(height, qy), ky)), inv_kk))
    cbx = e.fma(kx, t, e.sub(qx, top))
    cby = e.fma(ky, t, e.sub(qy, height))
    dist = e.sqrt(e.min(e.fma(cax, cax, e.mul(cay, cay)), e.fma(cbx, cbx, e.mul(cby, cby))))
    inside = e.b.and_(e.lt(cbx, 0.0), e.lt(cay, 0.0))
    return e.select(inside, e.neg(dist), dist)


def sd_roundbox(e: Lanes, p, extents, radius):
    """q = |p| - (e - r); |max(q, 0)| + min(max(qx, qy, qz), 0) - r. Exact. Lipschitz 1.
    (Inigo Quilez, "distance functions", sdRoundBox.)
    """
    return _roundbox(e, p, tuple(e.sub(h, radius) for h in extents), radius)


def _roundbox(e: Lanes, p, inner, radius):
    return e.sub(_box_q(e, tuple(e.sub(e.abs(c), h) for c, h in zip(p, inner))), radius)


def sd_ellipsoid(e: Lanes, p, radii):
    """max(min(r) (|p / r| - 1), |p| - max(r)), p / r per component. A bound (exact for
    equal radii): |p / r| grows at most 1 / min(r) per unit, so the first term never
    exceeds the distance, and the second is the distance to the bounding ball, which
    makes culling by that ball exact. Lipschitz 1. (Inigo Quilez, "ellipsoid SDF", its
    first, Lipschitz-safe form.)
    """
    inv = tuple(e.div(1.0, r) for r in radii)
    rmin = e.min(radii[0], e.min(radii[1], radii[2]))
    return _ellipsoid(e, p, inv, rmin, e.max(radii[0], e.max(radii[1], radii[2])))


def _ellipsoid(e: Lanes, p, inv, rmin, rmax):
    k = tuple(e.mul(c, r) for c, r in zip(p, inv))
    return e.max(e.mul(e.sub(e.length3(k), 1.0), rmin), e.sub(e.length3(p), rmax))


#: 1 / sqrt(3): the octahedron's face normal (1, 1, 1) / sqrt(3), and the step scale of its bound.
_INV_SQRT3 = 0.57735026918962576


def sd_octahedron(e: Lanes, p, size):
    """max((|x| + |y| + |z| - s) / sqrt(3), |p| - s). A bound (exact where the nearest point
    is inside a face): the second term is the distance to the bounding ball, which makes
    culling by that ball exact. Lipschitz 1. (Inigo Quilez, "distance functions",
    sdOctahedron, its fast form.)
    """
    s = e.add(e.abs(p[0]), e.add(e.abs(p[1]), e.abs(p[2])))
    return e.max(e.mul(e.sub(s, size), _INV_SQRT3), e.sub(e.length3(p), size))


#: The hexagon's fold direction (-sqrt(3)/2, 1/2) and half its side over its inradius.
_HEX_KX, _HEX_KY, _HEX_KZ = -0.86602540378443865, 0.5, _INV_SQRT3


def sd_hexprism(e: Lanes, p, radius, height):
    """u = |x|, v = |z|, folded by f = 2 min(dot(k, (u, v)), 0), k = (-sqrt(3)/2, 1/2):
    (u, v) -= f k; dx = |(u - clamp(u, -r/sqrt(3), r/sqrt(3)), v - r)| sign(v - r), dy = |y| - h;
    min(max(dx, dy), 0) + |max((dx, dy), 0)|, hexagon in the local xz plane with inradius r,
    axis along the local y. Exact. Lipschitz 1. (Inigo Quilez, "distance functions", sdHexPrism.)
    """
    return _hexprism(e, p, radius, e.mul(radius, _HEX_KZ), height)


def _hexprism(e: Lanes, p, radius, half, height):
    u, v = e.abs(p[0]), e.abs(p[2])
    f = e.mul(2.0, e.min(e.fma(_HEX_KX, u, e.mul(_HEX_KY, v)), 0.0))
    u = e.sub(u, e.mul(f, _HEX_KX))
    v = e.sub(v, e.mul(f, _HEX_KY))
    side = e.sub(v, radius)
    edge = e.length2(e.sub(u, e.min(e.max(u, e.neg(half)), half)), side)
    dx = e.select(e.lt(side, 0.0), e.neg(edge), edge)
    return _capped(e, dx, e.sub(e.abs(p[1]), height))


def sd_link(e: Lanes, p, length, major, minor):
    """q = (x, max(|y| - l, 0), z); sqrt((sqrt(qx^2 + qy^2) - r1)^2 + qz^2) - r2: a torus in the
    local xy plane stretched by 2l along y. Exact. Lipschitz 1. (Inigo Quilez, "distance
    functions", sdLink.)
    """
    qy = e.max(e.sub(e.abs(p[1]), length), 0.0)
    return e.sub(e.length2(e.sub(e.length2(p[0], qy), major), p[2]), minor)


def op_smooth_intersect(e: Lanes, a, b, k):
    """Polynomial smooth maximum: h = max(k - |a - b|, 0) / k; max(a, b) + h^2 k / 4.

    A bound (it is never below max(a, b), and its gradient is a convex combination of the
    operands'). Lipschitz 1 for Lipschitz-1 operands. (Inigo Quilez, "smooth minimum",
    quadratic polynomial, mirrored.)
    """
    h = e.mul(e.max(e.sub(k, e.abs(e.sub(a, b))), 0.0), 1.0 / k)
    return e.add(e.max(a, b), e.mul(e.mul(h, h), 0.25 * k))


def op_smooth_subtract(e: Lanes, a, b, k):
    """The smooth maximum of a and -b: a with b carved out, the seam blended over k.

    A bound (never below max(a, -b)). Lipschitz 1 for Lipschitz-1 operands. (Inigo
    Quilez, "smooth minimum", quadratic polynomial, mirrored.)
    """
    return op_smooth_intersect(e, a, e.neg(b), k)


def op_round(e: Lanes, d, r):
    """d - r: the children's union grown by r, its edges rounded. Exact outside where d is
    exact, a bound inside. Lipschitz that of d. (Inigo Quilez, "distance functions",
    opRound.)
    """
    return e.sub(d, r)


def op_onion(e: Lanes, d, t):
    """|d| - t: a shell of thickness 2t about the children's surface. Exact where d is
    exact, a bound where d is. Lipschitz that of d. (Inigo Quilez, "distance functions",
    opOnion.)
    """
    return e.sub(e.abs(d), t)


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


def _capsule_constants(p):
    a, b = p[:3], p[3:6]
    ba = tuple(y - x for x, y in zip(a, b))
    return tuple(a) + ba + (1.0 / sum(c * c for c in ba), p[6])


def _cone_constants(p):
    h, r1, r2 = p
    k = (r2 - r1, 2.0 * h)
    return (h, r1, r2) + k + (1.0 / (k[0] * k[0] + k[1] * k[1]),)


#: The formula of every primitive evaluated in a local frame (p_local = M p - shift,
#: distance * scale; compiler/objects.py): kind -> (constants, formula). ``constants``
#: maps the model's flat parameter tuple to the numbers the formula reads, computed once
#: in f64 (a capsule's 1 / |b - a|^2, an ellipsoid's 1 / r): inlined code folds them,
#: object packs put them in lanes and object tables in rows, so every emitter rounds
#: the same numbers and computes the same value bit for bit. ``formula`` is
#: f(e, q, constants). Spheres and planes fold their transform into their constants and
#: have formulas of their own above. Every emitter (each layout, object tables, the
#: normal kernel) reaches a local-frame kind through this table only.
_SAME = tuple
LOCAL_SHAPES = {
    "box": (_SAME, lambda e, q, c: sd_box(e, q, c[:3])),
    "boxframe": (_SAME, lambda e, q, c: sd_boxframe(e, q, c[:3], c[3])),
    "torus": (_SAME, lambda e, q, c: sd_torus(e, q, c[0], c[1])),
    "capsule": (_capsule_constants, lambda e, q, c: _capsule(e, q, c[:3], c[3:6], c[6], c[7])),
    "cylinder": (_SAME, lambda e, q, c: sd_cylinder(e, q, c[0], c[1])),
    "cone": (_cone_constants, lambda e, q, c: _cone(e, q, *c[:6])),
    "roundbox": (lambda p: tuple(x - p[3] for x in p[:3]) + (p[3],),
                 lambda e, q, c: _roundbox(e, q, c[:3], c[3])),
    "ellipsoid": (lambda p: tuple(1.0 / r for r in p) + (min(p), max(p)),
                  lambda e, q, c: _ellipsoid(e, q, c[:3], c[3], c[4])),
    "octahedron": (_SAME, lambda e, q, c: sd_octahedron(e, q, c[0])),
    "hexprism": (lambda p: (p[0], p[0] * _HEX_KZ, p[1]), lambda e, q, c: _hexprism(e, q, *c[:3])),
    "link": (_SAME, lambda e, q, c: sd_link(e, q, c[0], c[1], c[2])),
}


def constants_are_params(kind: str) -> bool:
    """A local-frame kind's formula reads its parameters as they are (``constants`` is
    the identity), so a table's constants are its parameter columns."""
    return LOCAL_SHAPES[kind][0] is _SAME


def constants(kind: str, params) -> tuple:
    """The numbers a local-frame kind's formula reads, from the model's parameters."""
    return tuple(float(x) for x in LOCAL_SHAPES[kind][0](tuple(params)))


def op_repeat(e: Lanes, p, origin, rotation, scale, cell, limit, gaps, extents, ball, child):
    """q = R^T (p - o) / s; per repeated axis k = clamp(rint(q / c), -l, l), q' = q - c k;
    min(child(p - s R (c k)), s max(min over repeated axes of (b + g), max over limited
    axes of (|q| - x))), and for a finite repeat that term's max with the distance to the
    ball of all copies: b is the distance from q' to a face of its cell that has a
    neighbour, g how far the neighbours' shapes are beyond it, and x how far all copies
    reach along an axis that is not repeated or has a limit. A bound (exact where the
    cell's own copy is nearer than the others' term): that term is no more than the
    distance to every other copy. Lipschitz 1 for a Lipschitz-1 child. (Inigo Quilez,
    "distance functions", opRep and opRepLim; the others' term is sdfc's.)
    """
    m = rotation
    rel = tuple(e.sub(p[i], origin[i]) for i in range(3))
    inv = 1.0 / scale
    q = [e.mul(e.fma(m[6 + i], rel[2], e.fma(m[3 + i], rel[1], e.mul(m[i], rel[0]))), inv) for i in range(3)]
    shift = [0.0, 0.0, 0.0]  # c k in local units
    faces = None
    for i in range(3):
        c, lim = cell[i], limit[i]
        if c <= 0.0:
            continue
        k = e.rint(e.mul(q[i], 1.0 / c))
        if lim >= 0.0:
            k = e.min(e.max(k, -lim), lim)
        shift[i] = e.mul(k, c)
        qi = e.sub(q[i], shift[i])
        half = c / 2.0
        if lim < 0.0:
            b = e.sub(half, e.abs(qi))
        else:  # a face has a neighbour only inside the limit
            up = e.select(e.lt(k, lim), e.sub(half, qi), 1e30)
            down = e.select(e.lt(-lim, k), e.add(half, qi), 1e30)
            b = e.min(up, down)
        term = e.add(b, gaps[i])
        faces = term if faces is None else e.min(faces, term)
    world = [e.mul(e.fma(m[3 * i + 2], shift[2], e.fma(m[3 * i + 1], shift[1], e.mul(m[3 * i], shift[0]))), scale)
             for i in range(3)]
    d = child(tuple(e.sub(p[i], world[i]) for i in range(3)))
    for i in range(3):
        if extents[i] is not None:
            faces = e.max(faces, e.sub(e.abs(q[i]), extents[i]))
    others = e.mul(faces, scale)
    if ball is not None:  # keeps d >= |p - c| - R, so culling by that ball stays exact
        c, r = ball
        others = e.max(others, e.sub(e.length3(tuple(e.sub(p[i], c[i]) for i in range(3))), r))
    return e.min(d, others)


def op_twist(e: Lanes, p, origin, rotation, scale, rate, reach, ball, child):
    """q = R^T (p - o) / s, t = k qy; max(child(o + s R (qx cos t - qz sin t, qy,
    qx sin t + qz cos t)) / L, |p - c| - B): the shapes turned about the local y axis by k
    per unit, L = a / 2 + sqrt(1 + a^2 / 4) with a = |k| max(|qxz|, r), r the shapes' reach
    from the axis, and (c, B) the ball of the twisted shapes. A bound: L is the twist's
    Lipschitz factor in the cylinder about the axis that holds both p and the shapes, so
    the child's value over L is no more than the distance. Lipschitz 1 within the reach
    for a Lipschitz-1 child. (Inigo Quilez, "distance functions", opTwist; the step scale
    is sdfc's.)
    """
    m = rotation
    rel = tuple(e.sub(p[i], origin[i]) for i in range(3))
    inv = 1.0 / scale
    q = [e.mul(e.fma(m[6 + i], rel[2], e.fma(m[3 + i], rel[1], e.mul(m[i], rel[0]))), inv) for i in range(3)]
    sn, cs = e.sincos(e.mul(q[1], rate))
    u = (e.sub(e.mul(q[0], cs), e.mul(q[2], sn)), q[1], e.fma(q[0], sn, e.mul(q[2], cs)))
    world = tuple(e.add(origin[i], e.mul(e.fma(m[3 * i + 2], u[2], e.fma(m[3 * i + 1], u[1], e.mul(m[3 * i], u[0]))),
                                         scale)) for i in range(3))
    half_a = e.mul(e.max(e.length2(q[0], q[2]), reach), 0.5 * abs(rate))  # a / 2
    lip = e.add(half_a, e.sqrt(e.fma(half_a, half_a, 1.0)))
    d = e.div(child(world), lip)
    c, r = ball
    return e.max(d, e.sub(e.length3(tuple(e.sub(p[i], c[i]) for i in range(3))), r))


def op_bend(e: Lanes, p, origin, rotation, scale, rate, reach, ball, child):
    """q = R^T (p - o) / s, t = k qx; max(child(o + s R (qx cos t + qy sin t, qy cos t - qx sin t, qz)) / L, |p - c| - B): the shapes' xy plane turned about the local z axis by k per unit of x (a bar along x bends towards +y at both ends for k > 0), L = 1 + a with a = |k| max(|qxy|, r), r the shapes' reach from the z axis, and (c, B) the ball of the bent shapes.
    A bound: L is the bend's Lipschitz factor (its Jacobian is a rotation times I + u e_x^T with |u| = |k| |qxy|) in the cylinder about the z axis that holds both p and the shapes, so the child's value over L is no more than the distance.
    Lipschitz 1 within the reach for a Lipschitz-1 child.
    (Inigo Quilez, "distance functions", opCheapBend; the step scale is sdfc's.)
    """
    m = rotation
    rel = tuple(e.sub(p[i], origin[i]) for i in range(3))
    inv = 1.0 / scale
    q = [e.mul(e.fma(m[6 + i], rel[2], e.fma(m[3 + i], rel[1], e.mul(m[i], rel[0]))), inv) for i in range(3)]
    sn, cs = e.sincos(e.mul(q[0], rate))
    u = (e.fma(q[0], cs, e.mul(q[1], sn)), e.sub(e.mul(q[1], cs), e.mul(q[0], sn)), q[2])
    world = tuple(e.add(origin[i], e.mul(e.fma(m[3 * i + 2], u[2], e.fma(m[3 * i + 1], u[1], e.mul(m[3 * i], u[0]))),
                                         scale)) for i in range(3))
    a = e.mul(e.max(e.length2(q[0], q[1]), reach), abs(rate))
    d = e.div(child(world), e.add(a, 1.0))
    c, r = ball
    return e.max(d, e.sub(e.length3(tuple(e.sub(p[i], c[i]) for i in range(3))), r))


#: CSG operators: op -> f(e, a, b, radius) (radius is a smooth operator's blend, else
#: unused), folded left over the children.
OPERATORS = {
    "union": lambda e, a, b, k: op_union(e, a, b),
    "intersect": lambda e, a, b, k: op_intersect(e, a, b),
    "subtract": lambda e, a, b, k: op_subtract(e, a, b),
    "smooth_union": lambda e, a, b, k: op_smooth_union(e, a, b, k),
    "smooth_subtract": lambda e, a, b, k: op_smooth_subtract(e, a, b, k),
    "smooth_intersect": lambda e, a, b, k: op_smooth_intersect(e, a, b, k),
}

#: Operators on one distance: op -> f(e, d, value), applied to the union of the children.
UNARY = {
    "round": lambda e, d, r: op_round(e, d, r),
    "onion": lambda e, d, t: op_onion(e, d, t),
}


def local_distance(e: Lanes, q, kind: str, consts):
    """A local-frame primitive's distance at q, already in its local frame, from its
    ``constants`` (operands: folded numbers, lanes or table columns)."""
    return LOCAL_SHAPES[kind][1](e, q, consts)


def emit_operator(e: Lanes, op: str, a, b, radius: float = 0.0):
    return OPERATORS[op](e, a, b, radius)


def emit_combined(e: Lanes, op: str, ds, radius: float = 0.0):
    """A CSG node's distance from its children's: a binary operator folded left, or a
    unary one on their union."""
    acc = ds[0]
    for d in ds[1:]:
        acc = emit_operator(e, "union" if op in UNARY else op, acc, d, radius)
    return UNARY[op](e, acc, radius) if op in UNARY else acc
