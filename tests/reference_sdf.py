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
    else:
        raise ValueError(k)
    return d * tr.scale


def node_distance(node, p):
    if isinstance(node, Primitive):
        return primitive_distance(node, p)
    ds = [node_distance(c, p) for c in node.children]
    acc = ds[0]
    for d in ds[1:]:
        if node.op == "union":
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
