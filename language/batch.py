"""Rows: runs of top-level shape lines read as columns, before any token is made.

A generated scene is mostly lines like ``box { extents (0.3, 0.2, 0.3) position (1, 2, 3)
rotation (10, 20, 30) material m }``, one shape each. The parser's fast path
(parser.py ``line_shape``) reads such a line in ~10 us and the evaluator makes four model
objects of it; at 10^5 lines that is most of the load. Here the lines are read in bulk:

- ``scan`` matches each line against a few *templates*, one strict regular expression
  per line structure (the shape's kind and its properties in order), built from the
  first line of that structure by the fast path's own patterns and rules. A template
  captures the line's numbers and names; numpy converts all numbers of a structure at
  once.
- A line becomes a row only when the ordinary path would take it without a word: a
  top-level statement (no brace or parenthesis open before it, the line before it not
  ending in an operator), every number a literal in range, a material named, not a
  plane, no rotation on a sphere, and the kind's checks (``checks.check_shape``) clean.
  Any other line is lexed, parsed and evaluated as ever, so its diagnostics are the
  ordinary ones.
- The lexer skips the rows' lines and stands one ``rows`` token in for each run of
  them; the parser makes it a ``Rows`` statement, and the evaluator writes the run into
  the scene's columns (language/objects.py ``ObjectsBuilder.add_rows``): the materials
  looked up once per name, each transform computed as arrays (transforms.py
  ``object_matrices``, the scalar code's numbers to the bit).

Where a run cannot be taken as it stands (an unknown material, a run inside a group by
way of an include, the object limit reached, a parse error near one), the evaluator
starts over without rows (``NoRows``), and every message is the ordinary path's.
tests/language/test_batch.py checks that scenes read with and without rows are equal,
spans included.
"""
from __future__ import annotations

import re
from typing import Dict, List, Optional

from . import checks
from .blocks import MATERIAL, NUM, PROPS, REQUIRED, VEC
from .model import KINDS
from .objects import PARAM_WIDTH, distinct_rows
from .shapes import SHAPES

#: Below this many candidate lines a file is read the ordinary way (numpy not loaded).
MIN_LINES = 256
#: Templates made per file (each a compiled expression); beyond, lines of new structures
#: are read the ordinary way.
MAX_TEMPLATES = 64

_KIND_CODE = {k: i for i, k in enumerate(KINDS)}
_CONTINUING = tuple("+-*/.=,(")
_BLANK = " \t\r\f\v"


class NoRows(Exception):
    """A run of rows cannot be taken as read: evaluate the script again without rows."""


class Template:
    """One line structure: kind, then (property, type) in order; ``match`` is its
    expression's fullmatch, capturing the name, each number and the material's name."""

    def __init__(self, kind: str, props: tuple):
        from .parser import _NUMBER

        self.kind, self.props = kind, props
        num = f"({_NUMBER})"
        vec = rf"\([ \t]*{num}[ \t]*,[ \t]*{num}[ \t]*,[ \t]*{num}[ \t]*\)"
        # a whole name: never shortened so that the next property's name would match
        # (``material mposition (..)`` is one word to the lexer, as to the fast path)
        word = r"([A-Za-z_][A-Za-z0-9_]*)(?![A-Za-z0-9_])"
        parts = [rf"[ \t]*(){kind}(?:[ \t]+{word})?[ \t]*\{{"]  # group 1: empty, where the kind starts
        self.slots: Dict[str, slice] = {}  # property -> its numbers' columns
        n = 0
        for prop, typ in props:
            value = {NUM: num, VEC: vec, MATERIAL: word}[typ]
            parts.append(rf"[ \t]*{prop}[ \t]+{value}")
            if typ != MATERIAL:
                size = 3 if typ == VEC else 1
                self.slots[prop] = slice(n, n + size)
                n += size
        parts.append(r"[ \t]*\}[ \t]*")
        self.match = re.compile("".join(parts)).fullmatch
        # groups: 1 empty (the indentation's end), 2 the name, then each property's
        # (numbers or the material's name)
        groups, g = [], 3
        material = None
        for prop, typ in props:
            if typ == MATERIAL:
                material = g
                g += 1
            else:
                size = 3 if typ == VEC else 1
                groups += range(g, g + size)
                g += size
        self.numbers = tuple(groups)
        self.words = (2, material)
        self.width = n
        self.lines: List[int] = []  # the lines it matched (0-based), and their matches
        self.matches: list = []


def template_of(line: str) -> Optional[Template]:
    """The template of a line the parser's fast path takes (parser.py ``line_shape``),
    when its rows can be read in bulk (a material named, no plane, numbers and vectors
    only); else None."""
    from .parser import _fast_patterns

    whole_line, match = _fast_patterns()
    m = whole_line(line)
    if m is None:
        return None
    kind, _, body = m.groups()
    if kind == "plane":
        return None
    types = PROPS[kind]
    props, at = [], 0
    while True:
        pm = match(body, at)
        if pm is None:
            break
        at = pm.end()
        prop, num, x, _, _, word = pm.groups()
        typ = types.get(prop)
        if typ is None or prop in dict(props):
            return None
        if (num and typ != NUM) or (x and typ != VEC) or (word and typ != MATERIAL):
            return None
        props.append((prop, typ))
    if body[at:].strip(" \t"):
        return None
    names = dict(props)
    if "material" not in names or any(p not in names for p in REQUIRED[kind]):
        return None
    return Template(kind, tuple(props))


class Run:
    """Consecutive rows: lines ``first .. first + n - 1`` (1-based), as arrays."""

    __slots__ = ("first", "n", "kind", "params", "position", "rotation", "material", "name", "line", "col",
                 "end_col")

    def __init__(self, **fields):
        for k, v in fields.items():
            setattr(self, k, v)


class Scan:
    """What ``scan`` found: the runs, and per line (0-based) the run that starts there."""

    def __init__(self, runs: List[Run], skipped: bytearray):
        self.runs = runs
        self.starts = {r.first - 1: k for k, r in enumerate(runs)}  # 0-based line -> run
        self.skipped = skipped  # per 0-based line: 1 when a row (the lexer skips it)


def scan(lines: List[str]) -> Optional[Scan]:
    """The runs of rows among ``lines`` (a file's lines), or None when there are too few."""
    if len(lines) < MIN_LINES:
        return None
    by_head: Dict[str, List[Template]] = {}  # a line's first word -> the templates tried for it
    made: List[Template] = []
    for number, raw in enumerate(lines):
        if raw[-1:] == "\r":  # a CRLF file: the lexer takes the \r as a blank
            raw = raw[:-1]
        if raw[-1:] != "}" and not raw.rstrip(_BLANK).endswith("}") or not raw.isascii():
            continue  # (``\d`` and ``float`` take other scripts' digits; the lexer refuses them)
        head = raw.split(None, 1)[0]
        tried = by_head.get(head)
        if tried is None:
            tried = by_head[head] = []
        for t in tried:
            m = t.match(raw)
            if m is not None:
                break
        else:
            if len(made) >= MAX_TEMPLATES:
                continue
            t = template_of(raw)
            m = t.match(raw) if t is not None else None
            if m is None:  # not a row's line (or, never, a template that misses its own line)
                continue
            tried.append(t)
            made.append(t)
        t.lines.append(number)
        t.matches.append(m)
    if sum(len(t.lines) for t in made) < MIN_LINES:
        return None
    import numpy as np

    n_lines = len(lines)
    clean = np.zeros(n_lines, dtype=bool)
    kind = np.zeros(n_lines, dtype=np.int8)
    params = np.zeros((n_lines, PARAM_WIDTH))
    position = np.zeros((n_lines, 3))
    rotation = np.zeros((n_lines, 3))
    indent = np.zeros(n_lines, dtype=np.int32)
    material: List[Optional[str]] = [None] * n_lines
    name: List[Optional[str]] = [None] * n_lines
    for t in made:
        at = np.array(t.lines, dtype=np.int64)
        group = t.numbers
        numbers = [m.group(*group) for m in t.matches]
        words = [m.group(*t.words) for m in t.matches]
        indent[at] = [m.start(1) for m in t.matches]
        values = _floats(numbers, t).reshape(len(at), t.width)
        ok = (np.abs(values) <= checks.MAX_MAGNITUDE).all(axis=1)  # as parser._literal: no inf, no nan
        shape = SHAPES[t.kind]
        own = np.zeros((len(at), shape.arity))
        k = 0
        for p in shape.params:
            own[:, k:k + p.size] = values[:, t.slots[p.name]]
            k += p.size
        ok &= _checks_clean(t.kind, own)
        if "rotation" in t.slots:
            rot = values[:, t.slots["rotation"]]
            if t.kind == "sphere":
                ok &= (rot == 0.0).all(axis=1)  # else the ordinary path's warning
            rotation[at] = rot
        if "position" in t.slots:
            position[at] = values[:, t.slots["position"]]
        clean[at] = ok
        kind[at] = _KIND_CODE[t.kind]
        params[at, :shape.arity] = own
        for line, (nm, mat) in zip(at.tolist(), words):
            name[line], material[line] = nm, mat
    # Top level only: no brace or parenthesis open before the line, and the line before
    # it not ending in an operator that continues onto it.
    skipped = bytearray(n_lines)
    runs: List[Run] = []
    depth, continues = 0, False
    start = -1
    rows_at = clean.tolist()
    for number in range(n_lines + 1):
        row = number < n_lines and rows_at[number] and depth == 0 and not continues
        if row:
            skipped[number] = 1
            if start < 0:
                start = number
            continue
        if start >= 0:
            runs.append(_run(start, number, kind, params, position, rotation, material, name, indent))
            start = -1
        if number == n_lines:
            break
        raw = lines[number]
        stripped = raw.strip(_BLANK)
        if not stripped:
            continue
        if "#" in raw or '"' in raw:
            from .lexer import _precise

            pieces = [text for _, text in _precise(raw)]
            if not pieces:
                continue
            opened = sum(1 for p in pieces if p in "{(") - sum(1 for p in pieces if p in "})")
            end = pieces[-1]
        else:
            opened = raw.count("{") + raw.count("(") - raw.count("}") - raw.count(")")
            end = stripped
        depth += opened
        continues = end.endswith(_CONTINUING)
    return Scan(runs, skipped) if runs else None


def _floats(numbers, t: Template):
    """The captured numbers of a template's lines as float64, each as ``float`` reads it."""
    import itertools

    import numpy as np

    flat = numbers if len(t.numbers) == 1 else itertools.chain.from_iterable(numbers)
    return np.array(list(map(float, flat)), dtype=np.float64)


def _checks_clean(kind: str, params):
    """Per row, whether ``checks.check_shape`` finds nothing (no error, no warning), for
    rows whose numbers are within MAX_MAGNITUDE (so within f32 range, its other test):
    the kind's own check, once per distinct row of numbers."""
    import numpy as np

    assert checks.MAX_MAGNITUDE < checks.F32_MAX
    uniq, inverse = distinct_rows(params)
    check = SHAPES[kind].check
    good = [not any(check(row)) for row in map(tuple, uniq.tolist())]
    return np.array(good, dtype=bool)[inverse.reshape(-1)]


def _run(start: int, stop: int, kind, params, position, rotation, material, name, indent) -> Run:
    import numpy as np

    kinds = kind[start:stop]
    size = np.array([len(k) for k in KINDS], dtype=np.int32)[kinds.astype(np.int64)]
    col = indent[start:stop] + 1
    return Run(first=start + 1, n=stop - start, kind=kinds, params=params[start:stop],
               position=position[start:stop], rotation=rotation[start:stop], material=material[start:stop],
               name=name[start:stop], line=np.arange(start + 1, stop + 1, dtype=np.int32), col=col,
               end_col=col + size)
