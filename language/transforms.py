"""Nested group transforms, resolved into each primitive's world -> local ``Transform``.

A *frame* is the local -> world map of the group a statement sits in,
``p_world = s * M @ p_local + t`` with ``M`` a rotation, or ``None`` for the world
itself (kept apart so that top-level shapes get exactly the matrices the paper's
loader computes, bit for bit). Group ``rotate`` uses the paper's object convention,
like shape ``rotation``: the group's world -> local rotation is ``object_matrix``.

Per kind, what ``place`` guarantees:

- sphere: rotation has no effect on the distance, so it is dropped; the matrix is
  ``I / scale``;
- plane: the rotation turns the normal, which is stored in world space in ``params``;
  the plane's transform is a pure offset (identity matrix, scale 1);
- box, boxframe, torus: ``matrix = (1/s) * Q_object @ M^T``, ``scale = s``.
"""
from __future__ import annotations

import math
from functools import lru_cache
from typing import Optional, Tuple

from . import model
from .model import DEG, IDENTITY, Mat3, Transform, Vec3, mat_mul, mat_transpose, mat_vec

# Scripts repeat a few rotations many times (loops); the matrices are pure functions.
object_matrix = lru_cache(maxsize=4096)(model.object_matrix)

Frame = Optional[Tuple[Mat3, float, Vec3]]

ZERO: Vec3 = (0.0, 0.0, 0.0)


def _scaled(m: Mat3, k: float) -> Mat3:
    return tuple(k * x for x in m)  # type: ignore[return-value]


def child_frame(frame: Frame, translate: Vec3, rotate: Vec3, scale: float) -> Frame:
    """The frame of a group with these properties, inside ``frame``."""
    if translate == ZERO and rotate == ZERO and scale == 1.0:
        return frame
    rot = IDENTITY if rotate == ZERO else mat_transpose(object_matrix(rotate))
    if frame is None:
        return rot, scale, translate
    m, s, t = frame
    mt = mat_vec(m, translate)
    return mat_mul(m, rot), s * scale, (t[0] + s * mt[0], t[1] + s * mt[1], t[2] + s * mt[2])


def frame_scale(frame: Frame) -> float:
    return 1.0 if frame is None else frame[1]


def place_point(frame: Frame, p: Vec3) -> Vec3:
    if frame is None:
        return p
    m, s, t = frame
    q = mat_vec(m, p)
    return (t[0] + s * q[0], t[1] + s * q[1], t[2] + s * q[2])


def place(frame: Frame, kind: str, params: tuple, position: Vec3, rotation: Vec3):
    """``(params, Transform)`` of a primitive at ``position``/``rotation`` in ``frame``."""
    offset = place_point(frame, position)
    if kind == "sphere":
        s = frame_scale(frame)
        if s == 1.0:
            return params, Transform(offset)
        inv = 1.0 / s
        return params, Transform(offset, (inv, 0.0, 0.0, 0.0, inv, 0.0, 0.0, 0.0, inv), s)
    if kind == "plane":
        normal = params
        if rotation != ZERO:
            normal = mat_vec(mat_transpose(object_matrix(rotation)), normal)
        if frame is not None:
            normal = mat_vec(frame[0], normal)
        return normal, Transform(offset)
    q = IDENTITY if rotation == ZERO else object_matrix(rotation)
    if frame is None:
        return params, Transform(offset, q)
    m, s, _ = frame
    return params, Transform(offset, _scaled(mat_mul(q, mat_transpose(m)), 1.0 / s), s)


def object_matrices(rotations):
    """``object_matrix`` of each row of ``rotations`` ((n, 3) degrees, numpy) as (n, 9):
    the same operations in the same order on arrays (each product and sum, the zeros and
    ones of the axis matrices included, and cos and sin from ``math``), so every entry
    is the scalar function's to the bit (tests/language/test_batch.py)."""
    import numpy as np

    n = len(rotations)
    angles = -(rotations * DEG)  # -(a * DEG): the axis matrices' arguments, x y z
    # each distinct angle once (generated scenes round them: a few thousand of 3 n)
    from .objects import distinct_rows

    uniq, inverse = distinct_rows(angles.reshape(-1, 1))
    flat = uniq.ravel().tolist()
    cos = np.array(list(map(math.cos, flat)))[inverse].reshape(n, 3)
    sin = np.array(list(map(math.sin, flat)))[inverse].reshape(n, 3)
    zero, one = np.zeros(n), np.ones(n)

    def axis(k):  # _rx, _ry, _rz of column k, as nine columns
        c, s = cos[:, k], sin[:, k]
        return [(one, zero, zero, zero, c, -s, zero, s, c),
                (c, zero, s, zero, one, zero, -s, zero, c),
                (c, -s, zero, s, c, zero, zero, zero, one)][k]

    def mul(a, b):  # model.mat_mul, entry by entry
        return tuple(0.0 + a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j]
                     for i in range(3) for j in range(3))

    return np.column_stack(mul(axis(2), mul(axis(1), axis(0))))


def look_at_rotation(position: Vec3, target: Vec3) -> Vec3:
    """Camera rotation (degrees, no roll) whose view direction points at ``target``.

    With ``d = Rz(0) Ry(ry) Rx(rx) (0, 0, -1) = (-sin ry cos rx, sin rx, -cos ry cos rx)``.
    """
    dx, dy, dz = (target[i] - position[i] for i in range(3))
    rx = math.atan2(dy, math.hypot(dx, dz))
    ry = math.atan2(-dx, -dz) if (dx or dz) else 0.0
    return (rx / DEG + 0.0, ry / DEG + 0.0, 0.0)  # + 0.0: no -0.0 in the model


def look_at_up_rotation(position: Vec3, target: Vec3, up: Vec3):
    """Camera rotation (degrees) looking at ``target`` with the image's up as close to
    ``up`` as the view allows (the up projected onto the image plane); None when ``up``
    is parallel to the view direction. camera_matrix(r) = object_matrix(-r), so the
    camera's Euler angles are ``-object_euler`` of its camera-to-world matrix."""
    f = [target[i] - position[i] for i in range(3)]
    n = math.sqrt(sum(x * x for x in f))
    f = [x / n for x in f]
    r = [f[1] * up[2] - f[2] * up[1], f[2] * up[0] - f[0] * up[2], f[0] * up[1] - f[1] * up[0]]
    rn = math.sqrt(sum(x * x for x in r))
    if rn <= 1e-9 * math.sqrt(sum(x * x for x in up)):
        return None
    r = [x / rn for x in r]
    u = [r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2], r[0] * f[1] - r[1] * f[0]]
    # columns: camera x -> right, y -> up, -z -> forward
    m = (r[0], u[0], -f[0], r[1], u[1], -f[1], r[2], u[2], -f[2])
    return tuple(-a + 0.0 for a in object_euler(m))


def object_euler(q: Mat3, branch: float = 1.0) -> Vec3:
    """Degrees ``r`` with ``object_matrix(r)`` approximately ``q`` (a rotation).

    ``branch``: the sign of cos b. Every rotation has two Euler triples, (a, b, c) and
    (a + 180, 180 - b, c + 180); -1 gives the second, computed from the matrix itself
    rather than by adding 180 to the first (which would round a small angle at the size
    of 180)."""
    # object_matrix(r) = Rz(c) Ry(b) Rx(a) with (a, b, c) = -r, in radians.
    h = math.hypot(q[7], q[8])
    b = math.atan2(-q[6], branch * h)
    if h > 0.0:  # cos b is never exactly 0 for an angle times DEG
        a = math.atan2(branch * q[7], branch * q[8])
        c = math.atan2(branch * q[3], branch * q[0])
    else:  # gimbal lock: only a - c (or a + c) is defined; put it all in a
        a = math.atan2(math.copysign(1.0, -q[6]) * q[1], q[4])
        c = 0.0
    return (-a / DEG + 0.0, -b / DEG + 0.0, -c / DEG + 0.0)
