"""Load the paper's JSON scene format (../shared/seed-scenes/scenes) into the scene model.

The paper ignores rotation on spheres and planes; so does this loader. Materials are
deduplicated by value and named ``m0, m1, ...`` in first-use order, so the ``.sdf``
exporter can name each shared material once. Values get the same range checks and
warnings as a script's (``checks``); each object's span is the line of its ``"kind"``.
"""
from __future__ import annotations

import json
import math
import re

from . import checks
from .errors import SdfcError, format_diagnostic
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


def _kind_spans(path: str, text: str):
    """The span of each ``"kind"`` key, in order (one pass over the text)."""
    spans, line, pos = [], 1, 0
    for m in re.finditer(r'"kind"\s*:', text):
        line += text.count("\n", pos, m.start())
        pos = m.start()
        col = pos - text.rfind("\n", 0, pos)
        spans.append(Span(path, line, col, col + 6))
    return spans


def load_paper_json(path: str) -> Scene:
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except OSError as exc:
        raise SdfcError(f"cannot read '{path}': {exc.strerror}") from None
    return parse_paper_json(text, path)


def parse_paper_json(text: str, path: str) -> Scene:
    """The paper's JSON scene from its text (``path`` names it in messages)."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise SdfcError(f"invalid JSON: {exc.msg}", Span(path, exc.lineno, exc.colno, exc.colno + 1), text) from None
    top = Span(path, 1, 1, 2)
    if not isinstance(data, dict) or "camera" not in data or "objects" not in data:
        raise SdfcError("not a paper scene: expected 'camera' and 'objects'", top, text)

    if not isinstance(data["objects"], list) or not all(isinstance(o, dict) for o in data["objects"]):
        raise SdfcError("'objects' must be a list of objects", top, text)
    warnings = []

    def check(what: str, span: Span, check_fn, *values):
        try:
            found = check_fn(*values)
        except checks.Problem as p:
            raise SdfcError(f"{what}: {p.message}", span, text) from None
        warnings.extend(format_diagnostic("warning", f"{what}: {m}", span, text) for _, m in found or ())

    cam = data["camera"]
    fov = _num(cam, "fov", top)
    check("camera", top, checks.check_fov, fov)
    camera = Camera(_vec(cam, "position", top), _vec(cam, "rotation", top), fov, top)

    lights = []
    for i, l in enumerate(data.get("pointlights") or []):
        light = Light(_vec(l, "position", top), _vec(l, "emission", top), True, top)
        check(f"light {i}", top, checks.check_light, light.emission)
        lights.append(light)

    kind_spans = _kind_spans(path, text)
    if len(kind_spans) != len(data["objects"]):
        kind_spans = [top] * len(data["objects"])
    materials: dict = {}
    objects = []
    for i, o in enumerate(data["objects"]):
        top = kind_spans[i]
        kind = o.get("kind")
        p = o.get("params", {})
        pos = _vec(o, "position", top)
        rot = _vec(o, "rotation", top)
        key = (_vec(o, "color", top), _num(o, "reflection", top), _num(o, "shininess", top))
        check(f"object {i}", top, checks.check_material, *key)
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
        check(f"object {i}", top, checks.check_shape, kind, params)
        objects.append(SceneObject(Primitive(kind, params, tr, top), mat, None, top))

    top = Span(path, 1, 1, 2)
    return Scene(camera, Settings(display="linear", span=top), tuple(materials.values()), tuple(lights), tuple(objects),
                 source=path, warnings=tuple(warnings))
