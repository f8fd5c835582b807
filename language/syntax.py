"""The syntax tree of one ``.sdf`` file, as the parser builds it and the evaluator walks it.

Nodes keep token indices (``start`` inclusive, ``end`` exclusive) into their file's
tokens rather than spans; ``Source.span`` turns them into a ``Span`` only for the
model's elements and for diagnostics. Constant subexpressions (literal numbers, negated literals, vectors of
literals) are folded into ``Const`` by the parser, so plain scripts evaluate fast.
"""
from __future__ import annotations

from typing import List, Optional, Tuple, Union

Value = Union[float, Tuple[float, float, float], bool]


class Node:
    __slots__ = ("start", "end")


# -- expressions ---------------------------------------------------------------------


class Const(Node):
    __slots__ = ("value",)

    def __init__(self, value: Value, start: int, end: int):
        self.value, self.start, self.end = value, start, end


class Var(Node):
    __slots__ = ("name",)

    def __init__(self, name: str, start: int, end: int):
        self.name, self.start, self.end = name, start, end


class Unary(Node):
    __slots__ = ("op", "operand")

    def __init__(self, op: str, operand: Node, start: int):
        self.op, self.operand, self.start, self.end = op, operand, start, operand.end


class Binary(Node):
    __slots__ = ("op", "left", "right")

    def __init__(self, op: str, left: Node, right: Node):
        self.op, self.left, self.right = op, left, right
        self.start, self.end = left.start, right.end


class Call(Node):
    __slots__ = ("name", "args", "name_end")

    def __init__(self, name: str, args: List[Node], start: int, name_end: int, end: int):
        self.name, self.args, self.start, self.name_end, self.end = name, args, start, name_end, end


class Vector(Node):
    __slots__ = ("items",)

    def __init__(self, items: List[Node], start: int, end: int):
        self.items, self.start, self.end = items, start, end


class Member(Node):
    """``v.x``: one component of a vector."""

    __slots__ = ("base", "field", "field_start")

    def __init__(self, base: Node, field: str, field_start: int, end: int):
        self.base, self.field, self.field_start = base, field, field_start
        self.start, self.end = base.start, end


# -- property values that are not expressions -----------------------------------------


class Word(Node):
    """A bare name as a value: ``precision f64``, ``material red``."""

    __slots__ = ("name",)

    def __init__(self, name: str, start: int, end: int):
        self.name, self.start, self.end = name, start, end


# -- statements ----------------------------------------------------------------------


class Block(Node):
    """``kind [name] { props and statements }``; start/end span the ``kind`` keyword."""

    __slots__ = ("kind", "name", "props", "body", "name_start", "name_end")

    def __init__(self, kind: str, name: Optional[str], start: int, end: int,
                 name_start: int = 0, name_end: int = 0):
        self.kind, self.name, self.start, self.end = kind, name, start, end
        self.name_start, self.name_end = name_start, name_end
        self.props: dict = {}  # property name -> value node (expression, Word or Block), in order
        self.body: List[Node] = []


class LineShape(Node):
    """A shape statement alone on its line with literal values only, from the parser's
    fast path (parser.py ``_Parser.line_shape``): its values converted and type-checked
    there (numbers, vectors, a material's name), so evaluation needs no expression.
    ``props``, the syntax nodes with their token positions for a diagnostic, is the
    ordinary parse of the same tokens, made only when asked for."""

    __slots__ = ("kind", "name", "values", "_parser", "_props")
    body = ()

    def __init__(self, kind: str, name: Optional[str], values: dict, start: int, parser):
        self.kind, self.name, self.values, self.start, self.end = kind, name, values, start, start + 1
        self._parser, self._props = parser, None

    @property
    def props(self) -> dict:
        if self._props is None:
            self._props = self._parser.reparse(self.start).props
        return self._props


class Rows(Node):
    """A run of top-level shape lines read as columns (language/batch.py ``Run``); its
    one token is the ``rows`` token standing in for them."""

    __slots__ = ("run",)
    body = ()

    def __init__(self, run, start: int):
        self.run, self.start, self.end = run, start, start + 1


class Statements(list):
    """A file's top-level statements; ``rows_extra``: the statements its Rows stand for
    beyond one each (the evaluator's work budget counts every line)."""

    rows_extra = 0


class Let(Node):
    __slots__ = ("name", "value")

    def __init__(self, name: str, value: Node, start: int, end: int):
        self.name, self.value, self.start, self.end = name, value, start, end  # span: the name


class For(Node):
    __slots__ = ("var", "low", "high", "body", "var_start", "var_end")

    def __init__(self, var: str, low: Node, high: Node, start: int, end: int, var_start: int, var_end: int):
        self.var, self.low, self.high = var, low, high
        self.start, self.end, self.var_start, self.var_end = start, end, var_start, var_end
        self.body: List[Node] = []


class Include(Node):
    __slots__ = ("path",)

    def __init__(self, path: str, start: int, end: int):
        self.path, self.start, self.end = path, start, end  # span: the quoted path
