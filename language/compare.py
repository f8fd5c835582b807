"""Compare scene models the way round trips need: without spans, source or warnings.

``json -> sdf -> model`` must equal ``json -> model`` exactly; a hand-tidied example
must equal it up to float rounding (its loops compute ``-10 + i * 2.5`` where the JSON
has literals). ``scene_difference`` says where two scenes first differ, for test
messages; ``None`` means equal.
"""
from __future__ import annotations

import dataclasses
import math
from typing import List, Optional

from .model import NO_SPAN, Csg, Material, Primitive, Scene, Span
from .objects import Objects


def strip_spans(value):
    """A copy with every ``Span`` replaced by ``NO_SPAN`` and ``Scene.source`` cleared."""
    if isinstance(value, Span):
        return NO_SPAN
    if isinstance(value, (tuple, Objects)):
        return tuple(strip_spans(v) for v in value)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        changes = {f.name: strip_spans(getattr(value, f.name)) for f in dataclasses.fields(value)}
        if isinstance(value, Scene):
            changes["source"], changes["warnings"], changes["files"] = "", (), ()
        return dataclasses.replace(value, **changes)
    return value


#: The fields ``geometry_key`` reads, per class (spans are the fields it leaves out);
#: tests/language/test_compare.py fails when a model class gains a field not named here.
GEOMETRY_FIELDS = {"Primitive": ("kind", "params", "transform"), "Transform": ("offset", "matrix", "scale"),
                   "Csg": ("op", "children", "radius", "params")}


def geometry_key(node):
    """A node's geometry as nested tuples of its names and numbers, spans left out: two
    nodes have equal keys (and reprs) exactly when their ``strip_spans`` copies do (up
    to the sign of a zero, which a key keeps). For the kernel cache's key
    (compiler/codegen.py ``KernelInputs.key_text``): of 10^5 objects in ~0.1 s, where
    copying each without its spans and printing the dataclasses took seconds."""
    if type(node) is Primitive:
        tr = node.transform
        return node.kind, node.params, tr.offset, tr.matrix, tr.scale
    assert type(node) is Csg, node
    return node.op, tuple(geometry_key(c) for c in node.children), node.radius, node.params


def scene_difference(a: Scene, b: Scene, tol: float = 0.0, ignore_names: bool = False) -> Optional[str]:
    """Where ``a`` and ``b`` first differ (ignoring spans, source and warnings), or None.

    Floats compare within ``tol`` (absolute, and relative for large values);
    ``ignore_names`` also ignores material names.
    """
    return _diff(a, b, "scene", tol, ignore_names)


def _diff(a, b, path: str, tol: float, ignore_names: bool) -> Optional[str]:
    if isinstance(a, Objects) or isinstance(b, Objects):  # a scene's objects compare as a tuple
        a, b = tuple(a) if isinstance(a, Objects) else a, tuple(b) if isinstance(b, Objects) else b
    if isinstance(a, Span) and isinstance(b, Span):
        return None
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not (
            isinstance(a, bool) or isinstance(b, bool)):
        if a == b or (tol > 0.0 and math.isclose(a, b, rel_tol=tol, abs_tol=tol)):
            return None
        return f"{path}: {a!r} != {b!r}"
    if type(a) is not type(b):
        return f"{path}: {type(a).__name__} != {type(b).__name__}"
    if isinstance(a, tuple):
        if len(a) != len(b):
            return f"{path}: {len(a)} items != {len(b)} items"
        for i, (x, y) in enumerate(zip(a, b)):
            found = _diff(x, y, f"{path}[{i}]", tol, ignore_names)
            if found:
                return found
        return None
    if dataclasses.is_dataclass(a):
        for f in dataclasses.fields(a):
            if isinstance(a, Scene) and f.name in ("source", "warnings", "files"):
                continue
            if ignore_names and isinstance(a, Material) and f.name == "name":
                continue
            found = _diff(getattr(a, f.name), getattr(b, f.name), f"{path}.{f.name}", tol, ignore_names)
            if found:
                return found
        return None
    return None if a == b else f"{path}: {a!r} != {b!r}"


def scene_changes(a: Scene, b: Scene) -> List[str]:
    """What an edit changed from ``a`` to ``b``, as short phrases (``sdfc watch``'s line):
    ``camera``, ``settings (samples, background)``, ``lights``, ``materials``, ``objects
    (2 changed)`` or ``objects (12 -> 13)``; empty when the scenes are equal."""
    out = []
    if _diff(a.camera, b.camera, "", 0.0, False):
        out.append("camera")
    names = [f.name for f in dataclasses.fields(a.settings)
             if f.name != "span" and _diff(getattr(a.settings, f.name), getattr(b.settings, f.name), "", 0.0, False)]
    if names:
        out.append(f"settings ({', '.join(names)})")
    for part in ("lights", "materials", "objects"):
        x, y = getattr(a, part), getattr(b, part)
        if len(x) != len(y):
            out.append(f"{part} ({len(x)} -> {len(y)})")
        else:
            n = _changed_rows(x, y) if part == "objects" else None
            if n is None:
                n = sum(1 for p, q in zip(x, y) if _diff(p, q, "", 0.0, False))
            if n:
                out.append(f"{part} ({n} changed)")
    return out


def _changed_rows(x: Objects, y: Objects) -> Optional[int]:
    """How many objects differ, as ``_diff`` would count them, from the columns
    (language/objects.py) of two columnar scenes (no object made per row); None
    otherwise, or when the primitives are not at the same places (then object by object)."""
    if not (x.columnar and y.columnar):
        return None
    import numpy as np

    rx, ry = x.rows, y.rows
    if not np.array_equal(rx.index, ry.index):
        return None
    differ = (rx.kind != ry.kind) | (rx.scale != ry.scale)
    for col in ("params", "offset", "matrix"):
        differ |= (getattr(rx, col) != getattr(ry, col)).any(axis=1)
    pairs = {}  # (material x, material y) -> differ
    for r, (i, j) in enumerate(zip(rx.material.tolist(), ry.material.tolist())):
        d = pairs.get((i, j))
        if d is None:
            d = pairs[(i, j)] = _diff(x.materials[i], y.materials[j], "", 0.0, False) is not None
        if d:
            differ[r] = True
    at = rx.index.tolist()
    names_x = [x.names[i] if i in x.names else (x._items[i].name if x._items[i] is not None else None) for i in at]
    names_y = [y.names[i] if i in y.names else (y._items[i].name if y._items[i] is not None else None) for i in at]
    differ |= np.array([p != q for p, q in zip(names_x, names_y)], dtype=bool).reshape(-1)
    rows = set(at)
    others = sum(1 for i in range(len(x)) if i not in rows and _diff(x[i], y[i], "", 0.0, False))
    return int(differ.sum()) + others
