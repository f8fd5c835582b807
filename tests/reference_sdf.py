"""Plain numpy distances of the scene model, written from the formulas in the paper's
README, independently of the code generator: the oracle every layout is tested against.
Points are world-space float64 arrays of shape (N, 3)."""
from __future__ import annotations

import numpy as np

from sdfc.language.model import Csg, Primitive


def _length(v):
    return np.sqrt(np.sum(v * v, axis=-1))


def _box_q(q):
    return _length(np.maximum(q, 0.0)) + np.minimum(np.max(q, axis=-1), 0.0)


def primitive_distance(prim: Primitive, p):
    tr = prim.transform
    m = np.array(tr.matrix, dtype=np.float64).reshape(3, 3)
    q = (p - np.array(tr.offset)) @ m.T
    k, pr = prim.kind, prim.params
    if k == "sphere":
        return _length(p - np.array(tr.offset)) - pr[0] * tr.scale
    if k == "plane":
        n = np.array(pr)
        return (q @ n) * tr.scale
    if k == "box":
        d = _box_q(np.abs(q) - np.array(pr))
    elif k == "boxframe":
        e = pr[3]
        pp = np.abs(q) - np.array(pr[:3])
        qq = np.abs(pp + e) - e
        a = _box_q(np.stack([pp[:, 0], qq[:, 1], qq[:, 2]], 1))
        b = _box_q(np.stack([qq[:, 0], pp[:, 1], qq[:, 2]], 1))
        c = _box_q(np.stack([qq[:, 0], qq[:, 1], pp[:, 2]], 1))
        d = np.minimum(a, np.minimum(b, c))
    elif k == "torus":
        ring = np.sqrt(q[:, 0] ** 2 + q[:, 2] ** 2) - pr[0]
        d = np.sqrt(ring**2 + q[:, 1] ** 2) - pr[1]
    elif k == "capsule":
        a, b, r = np.array(pr[:3]), np.array(pr[3:6]), pr[6]
        pa, ba = q - a, b - a
        h = np.clip(pa @ ba / (ba @ ba), 0.0, 1.0)
        d = _length(pa - h[:, None] * ba) - r
    elif k == "cylinder":
        d = _box2(np.hypot(q[:, 0], q[:, 2]) - pr[0], np.abs(q[:, 1]) - pr[1])
    elif k == "cone":
        d = _cone(q, *pr)
    elif k == "roundbox":
        d = _box_q(np.abs(q) - (np.array(pr[:3]) - pr[3])) - pr[3]
    elif k == "ellipsoid":
        r = np.array(pr)
        d = np.maximum((_length(q / r) - 1.0) * r.min(), _length(q) - r.max())
    elif k == "octahedron":
        d = np.maximum((np.abs(q).sum(axis=1) - pr[0]) / np.sqrt(3.0), _length(q) - pr[0])
    elif k == "hexprism":
        d = _hexprism(q, pr[0], pr[1])
    elif k == "link":
        qy = np.maximum(np.abs(q[:, 1]) - pr[0], 0.0)
        d = np.hypot(np.hypot(q[:, 0], qy) - pr[1], q[:, 2]) - pr[2]
    else:
        raise ValueError(k)
    return d * tr.scale


def _box2(dx, dy):
    """Distance to a 2-D box from (|u| - half sizes) per axis."""
    return np.minimum(np.maximum(dx, dy), 0.0) + np.hypot(np.maximum(dx, 0.0), np.maximum(dy, 0.0))


def _cone(q, h, r1, r2):
    """Capped cone, axis y, radius r1 at y = -h and r2 at y = +h: the distance in the
    (radial, y) half plane to the trapezoid, computed as the nearest of its two slanted
    and flat edges (not IQ's formula, a plain one: nearest points on segments)."""
    x, y = np.hypot(q[:, 0], q[:, 2]), q[:, 1]
    pts = np.stack([x, y], 1)
    corners = [np.array([0.0, -h]), np.array([r1, -h]), np.array([r2, h]), np.array([0.0, h])]
    dist = np.full(len(q), np.inf)
    for a, b in zip(corners, corners[1:]):
        ba = b - a
        t = np.clip((pts - a) @ ba / (ba @ ba), 0.0, 1.0) if ba @ ba > 0 else np.zeros(len(q))
        dist = np.minimum(dist, _length(pts - a - t[:, None] * ba))
    # inside: between the caps and within the radius interpolated along y
    rad = r1 + (r2 - r1) * (y + h) / (2.0 * h)
    inside = (np.abs(y) <= h) & (x <= rad)
    return np.where(inside, -dist, dist)


def _hexprism(q, r, h):
    """Hexagonal prism, axis y, inradius r in xz: the 2-D hexagon distance by its six half
    planes (outside: nearest point on the edges; inside: the nearest side), then capped."""
    u, v = q[:, 0], q[:, 2]
    angles = np.deg2rad(90.0 + 60.0 * np.arange(6))  # side normals; one side is z = r
    normals = np.stack([np.cos(angles), np.sin(angles)], 1)
    pts = np.stack([u, v], 1)
    corner_r = r / np.cos(np.pi / 6)
    cang = np.deg2rad(60.0 + 60.0 * np.arange(7))
    corners = np.stack([np.cos(cang), np.sin(cang)], 1) * corner_r
    edge = np.full(len(q), np.inf)
    for a, b in zip(corners[:-1], corners[1:]):
        ba = b - a
        t = np.clip((pts - a) @ ba / (ba @ ba), 0.0, 1.0)
        edge = np.minimum(edge, _length(pts - a - t[:, None] * ba))
    plane = (pts @ normals.T - r).max(axis=1)
    d2 = np.where(plane > 0, edge, plane)
    return _box2(d2, np.abs(q[:, 1]) - h)


def node_distance(node, p):
    if isinstance(node, Primitive):
        return primitive_distance(node, p)
    if node.op == "repeat":
        return _repeat(node, p)
    if node.op == "twist":
        return _twist(node, p)
    if node.op == "bend":
        return _bend(node, p)
    ds = [node_distance(c, p) for c in node.children]
    acc = ds[0]
    if node.op in ("round", "onion"):
        u = np.min(ds, axis=0)
        return u - node.radius if node.op == "round" else np.abs(u) - node.radius
    for d in ds[1:]:
        if node.op in ("smooth_intersect", "smooth_subtract"):
            k = node.radius
            b = d if node.op == "smooth_intersect" else -d
            h = np.maximum(k - np.abs(acc - b), 0.0) / k
            acc = np.maximum(acc, b) + h * h * k * 0.25
        elif node.op == "union":
            acc = np.minimum(acc, d)
        elif node.op == "intersect":
            acc = np.maximum(acc, d)
        elif node.op == "subtract":
            acc = np.maximum(acc, -d)
        else:
            k = node.radius
            h = np.maximum(k - np.abs(acc - d), 0.0) / k
            acc = np.minimum(acc, d) - h * h * k * 0.25
    return acc


def _repeat_frame(node):
    pr = node.params
    o, m, s = np.array(pr[0:3]), np.array(pr[3:12]).reshape(3, 3), pr[12]
    return o, m, s, np.array(pr[13:16]), np.array(pr[16:19])


def _children(node, p):
    return np.min([node_distance(c, p) for c in node.children], axis=0)


def _repeat(node, p):
    """The repeat's formula, written from docs/shapes.md: the own cell's copy, and the
    faces of the cell that have neighbours, each plus the gap to the neighbours' ball
    (the ball: every child's, merged as docs/shapes.md says)."""
    o, m, s, cell, lim = _repeat_frame(node)
    q = (p - o) @ m / s  # R^T (p - o) / s, row vectors
    rep = cell > 0
    k = np.zeros_like(q)
    k[:, rep] = np.round(q[:, rep] / cell[rep])
    for i in np.nonzero(rep & (lim >= 0))[0]:
        k[:, i] = np.clip(k[:, i], -lim[i], lim[i])
    own = _children(node, p - (cell * k) @ m.T * s)
    balls = [_ball(c) for c in node.children]
    reach = np.max([np.abs(m.T @ (b[0] - o) / s) + b[1] / s for b in balls], axis=0)
    faces = np.full(len(p), np.inf)
    for i in np.nonzero(rep)[0]:
        qi = q[:, i] - cell[i] * k[:, i]
        up = np.where((lim[i] < 0) | (k[:, i] < lim[i]), cell[i] / 2 - qi, np.inf)
        down = np.where((lim[i] < 0) | (k[:, i] > -lim[i]), cell[i] / 2 + qi, np.inf)
        gap = cell[i] / 2 - reach[i]
        faces = np.minimum(faces, np.minimum(up, down) + gap)
    for i in range(3):
        if not rep[i] or lim[i] >= 0:
            extent = reach[i] + (cell[i] * lim[i] if rep[i] else 0.0)
            faces = np.maximum(faces, np.abs(q[:, i]) - extent)
    others = faces * s
    if np.all(~rep | (lim >= 0)):  # finite: every copy is in the ball of the copies
        centre = np.mean([b[0] for b in balls], axis=0)
        r = max(np.linalg.norm(centre - b[0]) + b[1] for b in balls)
        far = np.sqrt(np.sum((cell * np.maximum(lim, 0)) ** 2))
        others = np.maximum(others, _length(p - centre) - (r + s * far))
    return np.minimum(own, others)


def _twist(node, p):
    """The twist's formula, written from docs/shapes.md."""
    o, m, s = np.array(node.params[0:3]), np.array(node.params[3:12]).reshape(3, 3), node.params[12]
    k = node.params[13]
    q = (p - o) @ m / s
    t = k * q[:, 1]
    u = np.stack([q[:, 0] * np.cos(t) - q[:, 2] * np.sin(t), q[:, 1], q[:, 0] * np.sin(t) + q[:, 2] * np.cos(t)], 1)
    d = _children(node, o + (u @ m.T) * s)
    balls = [_ball(c) for c in node.children]
    loc = [(m.T @ (b[0] - o) / s, b[1] / s) for b in balls]
    reach = max(np.hypot(c[0], c[2]) + r for c, r in loc)
    a = abs(k) * np.maximum(np.hypot(q[:, 0], q[:, 2]), reach)
    v = d / (a / 2 + np.sqrt(1 + a * a / 4))
    centre = np.mean([b[0] for b in balls], axis=0)
    r_all = max(np.linalg.norm(centre - b[0]) + b[1] for b in balls)
    y = (m.T @ (centre - o) / s)[1]
    c = o + s * m[:, 1] * y
    return np.maximum(v, _length(p - c) - s * np.hypot(reach, r_all / s))


def _bend(node, p):
    """The bend's formula, written from docs/shapes.md."""
    o, m, s = np.array(node.params[0:3]), np.array(node.params[3:12]).reshape(3, 3), node.params[12]
    k = node.params[13]
    q = (p - o) @ m / s
    t = k * q[:, 0]
    u = np.stack([q[:, 0] * np.cos(t) + q[:, 1] * np.sin(t), q[:, 1] * np.cos(t) - q[:, 0] * np.sin(t), q[:, 2]], 1)
    d = _children(node, o + (u @ m.T) * s)
    balls = [_ball(c) for c in node.children]
    loc = [(m.T @ (b[0] - o) / s, b[1] / s) for b in balls]
    reach = max(np.hypot(c[0], c[1]) + r for c, r in loc)
    v = d / (1 + abs(k) * np.maximum(np.hypot(q[:, 0], q[:, 1]), reach))
    centre = np.mean([b[0] for b in balls], axis=0)
    r_all = max(np.linalg.norm(centre - b[0]) + b[1] for b in balls)
    z = (m.T @ (centre - o) / s)[2]
    c = o + s * m[:, 2] * z
    return np.maximum(v, _length(p - c) - s * np.hypot(reach, r_all / s))


def _ball(node):
    """(centre, radius) of a primitive or a union (what the repeat tests use)."""
    from sdfc.language.shapes import SHAPES
    if isinstance(node, Primitive):
        return np.array(node.transform.offset), SHAPES[node.kind].bound(node.params) * node.transform.scale
    balls = [_ball(c) for c in node.children]
    centre = np.mean([b[0] for b in balls], axis=0)
    return centre, max(np.linalg.norm(centre - b[0]) + b[1] for b in balls)


def repeat_true_distance(node, p, reach: int = 2):
    """Brute force: the minimum over the copies of the children in cells k +- reach
    around p's cell (within the limit), for checking that the formula is a bound."""
    import itertools
    o, m, s, cell, lim = _repeat_frame(node)
    q = (p - o) @ m / s
    rep = cell > 0
    base = np.zeros_like(q)
    base[:, rep] = np.round(q[:, rep] / cell[rep])
    for i in np.nonzero(rep & (lim >= 0))[0]:
        base[:, i] = np.clip(base[:, i], -lim[i], lim[i])
    best = np.full(len(p), np.inf)
    for dk in itertools.product(range(-reach, reach + 1), repeat=3):
        dk = np.array(dk, dtype=float) * rep
        k = base + dk
        ok = np.ones(len(p), bool)
        for i in np.nonzero(rep & (lim >= 0))[0]:
            ok &= np.abs(k[:, i]) <= lim[i]
        k = np.where(ok[:, None], k, base)
        best = np.minimum(best, _children(node, p - (cell * k) @ m.T * s))
    return best


def scene_distance(scene, p):
    d = np.full(len(p), np.inf)
    for o in scene.objects:
        d = np.minimum(d, node_distance(o.node, p))
    return d
