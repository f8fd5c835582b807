"""Load the paper's JSON scene format (../shared/seed-scenes/scenes) into the scene model.

The paper ignores rotation on spheres and planes; so does this loader. Materials are
deduplicated by value and named ``m0, m1, ...`` in first-use order, so the ``.sdf``
exporter can name each shared material once. Values get the same range checks and
warnings as a script's (``checks``); each object's span is the line of its ``"kind"``.

Untrusted files are safe to load: the text must be UTF-8 of at most ``MAX_BYTES``,
nesting is bounded (``MAX_NESTING``), integers of any length are read as floats (a
non-finite one is an error), at most ``checks.MAX_OBJECTS`` objects and lights, and
loading is linear in the file's size. A semantic error is placed at the value it is
about (found by ``_locate``, a second pass over the text that runs only for errors).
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

MAX_BYTES = 256 << 20
MAX_NESTING = 64  # reported when json gives up (RecursionError); the format needs 4 levels


class _Bad(Exception):
    """A semantic error at a JSON path (keys and indices from the top)."""

    def __init__(self, path: tuple, message: str):
        super().__init__(message)
        self.path, self.message = path, message


def _number(v, path):
    if type(v) not in (int, float):  # bool is not a number here; strings neither
        raise _Bad(path, f"expected a number for '{path[-1]}', got {_json_type(v)}")
    out = float(v)
    if not math.isfinite(out):
        raise _Bad(path, f"'{path[-1]}' must be a finite number")
    return out


def _json_type(v) -> str:
    if v is None:
        return "null"
    if type(v) is bool:
        return "a boolean"
    if isinstance(v, str):
        return "a string"
    if isinstance(v, list):
        return "a list"
    if isinstance(v, dict):
        return "an object"
    return "a number"


def _field(d: dict, key, path):
    if key not in d:
        raise _Bad(path, f"missing '{key}'")
    return d[key]


def _vec(d: dict, key, path):
    v = _field(d, key, path)
    here = path + (key,)
    if not isinstance(v, dict):
        raise _Bad(here, f"expected an object {{x, y, z}} for '{key}', got {_json_type(v)}")
    return tuple(_number(_field(v, c, here), here + (c,)) for c in "xyz")


def _num(d: dict, key, path):
    return _number(_field(d, key, path), path + (key,))


def _obj(v, path, what):
    if not isinstance(v, dict):
        raise _Bad(path, f"{what} must be an object, got {_json_type(v)}")
    return v


def _kind_spans(path: str, text: str):
    """The span of each ``"kind"`` key, in order (one linear pass over the text)."""
    spans, line, pos, line_start = [], 1, 0, 0
    for m in re.finditer(r'"kind"\s*:', text):
        start = m.start()
        n = text.count("\n", pos, start)
        if n:
            line += n
            line_start = text.rfind("\n", pos, start) + 1
        pos = start
        col = start - line_start + 1
        spans.append(Span(path, line, col, col + 6))
    return spans


_TOKEN = re.compile(r'\s*(?:("(?:[^"\\\n]|\\.)*")|([{}\[\],:])|([^\s{}\[\],:"]+))')


def _locate(text: str, target: tuple):
    """(line, col) of the value at ``target`` (or of its key), else of its deepest
    existing container; None when the text cannot be followed."""
    stack = []  # per container: [kind, key or index, start offset]
    best = None
    pos, n = 0, len(text)
    expect_key = False
    key_pos = None
    while pos < n:
        m = _TOKEN.match(text, pos)
        if m is None or m.end() == pos:
            break
        pos = m.end()
        tok_start = m.start(m.lastindex)
        s, punct = m.group(1), m.group(2)
        if stack:
            here = tuple(c[1] for c in stack)
        else:
            here = ()
        if punct in ("{", "["):
            if here == target[:len(here)] and (best is None or len(here) >= best[0]):
                best = (len(here), key_pos if key_pos is not None and here else tok_start)
            if here == target:
                return _line_col(text, key_pos if key_pos is not None else tok_start)
            stack.append(["o" if punct == "{" else "a", None if punct == "{" else 0, tok_start])
            expect_key = punct == "{"
            key_pos = None
            continue
        if punct in ("}", "]"):
            if not stack:
                break
            stack.pop()
            key_pos = None
            continue
        if punct == ",":
            if stack and stack[-1][0] == "a":
                stack[-1][1] += 1
            elif stack:
                expect_key = True
            key_pos = None
            continue
        if punct == ":":
            expect_key = False
            continue
        if expect_key and s is not None and stack and stack[-1][0] == "o":
            try:
                stack[-1][1] = json.loads(s)
            except ValueError:
                return None
            key_pos = tok_start
            here = tuple(c[1] for c in stack)
            if here == target:
                return _line_col(text, tok_start)
            continue
        if here == target:  # a scalar value
            return _line_col(text, key_pos if key_pos is not None else tok_start)
        key_pos = None
    if best is None:
        return None
    return _line_col(text, best[1])


def _line_col(text: str, offset: int):
    line = text.count("\n", 0, offset) + 1
    return line, offset - (text.rfind("\n", 0, offset) + 1) + 1


def _read(path: str) -> str:
    from .files import FileProblem, read_bytes

    try:
        data = read_bytes(path, MAX_BYTES)
    except FileProblem as exc:
        raise SdfcError(f"cannot read '{path}': {exc}") from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise SdfcError("invalid JSON: the file is not UTF-8 text", Span(path, line, col, col + 1)) from None


def _nesting_problem(text: str):
    """The offset where brackets first nest deeper than MAX_NESTING (strings skipped)."""
    depth = 0
    for m in re.finditer(r'"(?:[^"\\]|\\.)*"|[\[{]|[\]}]', text):
        c = m.group()
        if c in "[{":
            depth += 1
            if depth > MAX_NESTING:
                return m.start()
        elif c in "]}":
            depth -= 1
    return None


_JSON_KEY = {"major": "r1", "minor": "r2"}  # checks' names of torus radii -> the format's


def _reject_constant(name):
    raise ValueError(f"{name} is not allowed")


def load_paper_json(path: str) -> Scene:
    return parse_paper_json(_read(path), path)


def parse_paper_json(text: str, path: str) -> Scene:
    """The paper's JSON scene from its text (``path`` names it in messages)."""
    try:
        # Integers of any length become floats (never a 4,300-digit limit or an
        # OverflowError); NaN and Infinity are not JSON.
        data = json.loads(text, parse_int=float, parse_constant=_reject_constant)
    except json.JSONDecodeError as exc:
        raise SdfcError(f"invalid JSON: {exc.msg}", Span(path, exc.lineno, exc.colno, exc.colno + 1), text) from None
    except RecursionError:
        deep = _nesting_problem(text)
        line, col = _line_col(text, deep) if deep is not None else (1, 1)
        raise SdfcError(f"invalid JSON: nested more than {MAX_NESTING} levels deep",
                        Span(path, line, col, col + 1), text) from None
    except ValueError as exc:
        raise SdfcError(f"invalid JSON: {exc}") from None
    try:
        return _scene(path, text, data)
    except _Bad as bad:
        found = _locate(text, bad.path)
        span = Span(path, *found, found[1] + 1) if found else Span(path, 1, 1, 2)
        raise SdfcError(bad.message, span, text) from None


def _scene(path: str, text: str, data) -> Scene:
    from .checks import MAX_OBJECTS

    top = Span(path, 1, 1, 2)
    if not isinstance(data, dict) or "camera" not in data or "objects" not in data:
        raise _Bad((), "not a paper scene: expected 'camera' and 'objects'")
    if not isinstance(data["objects"], list):
        raise _Bad(("objects",), f"'objects' must be a list, got {_json_type(data['objects'])}")
    lights_data = data.get("pointlights")
    if lights_data is None:
        lights_data = []
    if not isinstance(lights_data, list):
        raise _Bad(("pointlights",), f"'pointlights' must be a list, got {_json_type(lights_data)}")
    if len(data["objects"]) + len(lights_data) > MAX_OBJECTS:
        raise _Bad(("objects",), f"the scene has {len(data['objects']) + len(lights_data):,} objects and "
                                 f"lights; the limit is {MAX_OBJECTS:,}")
    warnings = []

    def check(what: str, where: tuple, span: Span, check_fn, *values, keys=()):
        try:
            found = check_fn(*values)
        except checks.Problem as p:
            key = _JSON_KEY.get(p.prop, p.prop)
            raise _Bad(where + (key,) if key in keys else where, f"{what}: {p.message}") from None
        warnings.extend(format_diagnostic("warning", f"{what}: {m}", span, text) for _, m in found or ())

    cam = _obj(data["camera"], ("camera",), "'camera'")
    fov = _num(cam, "fov", ("camera",))
    check("camera", ("camera", "fov"), top, checks.check_fov, fov)
    camera = Camera(_vec(cam, "position", ("camera",)), _vec(cam, "rotation", ("camera",)), fov, top)

    lights = []
    for i, l in enumerate(lights_data):
        here = ("pointlights", i)
        _obj(l, here, f"light {i}")
        light = Light(_vec(l, "position", here), _vec(l, "emission", here), True, top)
        check(f"light {i}", here + ("emission",), top, checks.check_light, light.emission)
        lights.append(light)

    kind_spans = _kind_spans(path, text)
    if len(kind_spans) != len(data["objects"]):
        kind_spans = [top] * len(data["objects"])
    materials: dict = {}
    objects = []
    for i, o in enumerate(data["objects"]):
        here = ("objects", i)
        _obj(o, here, f"object {i}")
        span = kind_spans[i]
        kind = _field(o, "kind", here)
        p = o.get("params", {})
        pos = _vec(o, "position", here)
        rot = _vec(o, "rotation", here)
        key = (_vec(o, "color", here), _num(o, "reflection", here), _num(o, "shininess", here))
        check(f"object {i}", here, span, checks.check_material, *key, keys=o)
        if key not in materials:
            materials[key] = Material(f"m{len(materials)}", *key, span=span)
        mat = materials[key]
        pp = here + ("params",)
        if kind in ("plane", "sphere", "box", "boxframe", "torus"):
            _obj(p, pp, f"object {i}: 'params'")
        if kind == "plane":
            params = _vec(p, "normal", pp)
            tr = Transform(offset=pos)
        elif kind == "sphere":
            params = (_num(p, "radius", pp),)
            tr = Transform(offset=pos)
        elif kind == "box":
            params = _vec(p, "extents", pp)
            tr = Transform(offset=pos, matrix=object_matrix(rot))
        elif kind == "boxframe":
            params = _vec(p, "extents", pp) + (_num(p, "thickness", pp),)
            tr = Transform(offset=pos, matrix=object_matrix(rot))
        elif kind == "torus":
            params = (_num(p, "r1", pp), _num(p, "r2", pp))
            tr = Transform(offset=pos, matrix=object_matrix(rot))
        else:
            if not isinstance(kind, str):
                raise _Bad(here + ("kind",), f"object {i}: 'kind' must be a string, got {_json_type(kind)}")
            shown = kind[:40].encode("unicode_escape").decode("ascii")
            raise _Bad(here + ("kind",), f"object {i}: unknown kind '{shown}'")
        check(f"object {i}", pp, span, checks.check_shape, kind, params, keys=p)
        objects.append(SceneObject(Primitive(kind, params, tr, span), mat, None, span))

    top = Span(path, 1, 1, 2)
    scene = Scene(camera, Settings(display="linear", span=top), tuple(materials.values()), tuple(lights), tuple(objects),
                  source=path, warnings=tuple(warnings), files=(path,))
    try:
        checks.scene_problems(scene)  # numbers past checks.MAX_MAGNITUDE
    except checks.Problem as p:
        span = getattr(p, "span", None) or top
        raise SdfcError(p.message, span, text) from None
    return scene
