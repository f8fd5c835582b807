"""Load the paper's JSON scene format (../shared/seed-scenes/scenes) into the scene model.

The paper ignores rotation on spheres and planes; so does this loader. Materials are
deduplicated by value and named ``m0, m1, ...`` in first-use order, so the ``.sdf``
exporter can name each shared material once.
"""
from __future__ import annotations

import json
import math

from .errors import SdfcError
from .model import (
    Camera, Light, Material, Primitive, Scene, SceneObject, Settings, Span, Transform,
    object_matrix,
)


def _vec(d, key, span):
    try:
        v = d[key]
        out = (float(v["x"]), float(v["y"]), float(v["z"]))
    except (KeyError, TypeError, ValueError):
        raise SdfcError(f"expected an object {{x, y, z}} for '{key}'", span) from None
    if not all(math.isfinite(c) for c in out):
        raise SdfcError(f"'{key}' must be finite", span)
    return out


def _num(d, key, span):
    try:
        out = float(d[key])
    except (KeyError, TypeError, ValueError):
        raise SdfcError(f"expected a number for '{key}'", span) from None
    if not math.isfinite(out):
        raise SdfcError(f"'{key}' must be finite", span)
    return out


def load_paper_json(path: str) -> Scene:
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except OSError as exc:
        raise SdfcError(f"cannot read '{path}': {exc.strerror}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise SdfcError(f"invalid JSON: {exc.msg}", Span(path, exc.lineno, exc.colno, exc.colno + 1), text) from None
    top = Span(path, 1, 1, 2)
    if not isinstance(data, dict) or "camera" not in data or "objects" not in data:
        raise SdfcError("not a paper scene: expected 'camera' and 'objects'", top, text)

    cam = data["camera"]
    fov = _num(cam, "fov", top)
    if not 0.0 < fov < 180.0:
        raise SdfcError(f"fov must be in (0, 180) degrees, got {fov:g}", top, text)
    camera = Camera(_vec(cam, "position", top), _vec(cam, "rotation", top), fov, top)

    lights = tuple(
        Light(_vec(l, "position", top), _vec(l, "emission", top), True, top)
        for l in data.get("pointlights", [])
    )

    materials: dict = {}
    objects = []
    for i, o in enumerate(data["objects"]):
        kind = o.get("kind")
        p = o.get("params", {})
        pos = _vec(o, "position", top)
        rot = _vec(o, "rotation", top)
        key = (_vec(o, "color", top), _num(o, "reflection", top), _num(o, "shininess", top))
        if key not in materials:
            materials[key] = Material(f"m{len(materials)}", *key, span=top)
        mat = materials[key]
        if kind == "plane":
            params = _vec(p, "normal", top)
            if params == (0.0, 0.0, 0.0):
                raise SdfcError(f"object {i}: plane normal has zero length", top, text)
            tr = Transform(offset=pos)
        elif kind == "sphere":
            params = (_num(p, "radius", top),)
            tr = Transform(offset=pos)
        elif kind == "box":
            params = _vec(p, "extents", top)
            tr = Transform(offset=pos, matrix=object_matrix(rot))
        elif kind == "boxframe":
            params = _vec(p, "extents", top) + (_num(p, "thickness", top),)
            tr = Transform(offset=pos, matrix=object_matrix(rot))
        elif kind == "torus":
            params = (_num(p, "r1", top), _num(p, "r2", top))
            tr = Transform(offset=pos, matrix=object_matrix(rot))
        else:
            raise SdfcError(f"object {i}: unknown kind '{kind}'", top, text)
        objects.append(SceneObject(Primitive(kind, params, tr, top), mat, None, top))

    return Scene(camera, Settings(span=top), tuple(materials.values()), lights, tuple(objects), source=path)
