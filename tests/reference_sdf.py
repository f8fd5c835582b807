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


def scene_distance(scene, p):
    d = np.full(len(p), np.inf)
    for o in scene.objects:
        d = np.minimum(d, node_distance(o.node, p))
    return d
