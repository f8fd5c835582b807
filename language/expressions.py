"""Evaluate expressions: numbers, 3-vectors and booleans, with positioned errors.

Guarantees every value it returns is finite: division by zero, a function outside its
domain and any overflow are errors at the offending subexpression. Angles given to
``sin``/``cos``/``tan`` are radians (``pi`` is built in); rotations in blocks are
degrees. Vectors are tuples of three floats.
"""
from __future__ import annotations

import math
from typing import Callable, Dict, Optional

from .errors import SdfcError, did_you_mean
from .lexer import Source
from .syntax import Binary, Call, Const, Member, Node, Unary, Value, Var, Vector

CONSTANTS: Dict[str, float] = {"pi": math.pi}


def type_name(v: Value) -> str:
    if type(v) is bool:
        return "a boolean"
    return "a vector" if type(v) is tuple else "a number"


class Scope:
    """Lexical scope: values and materials by name, with the span each was defined at."""

    __slots__ = ("values", "materials", "parent")

    def __init__(self, parent: Optional["Scope"] = None):
        self.values: Dict[str, tuple] = {}  # name -> (value, Source, start, end)
        self.materials: Dict[str, tuple] = {}  # name -> (Material, Source, start, end)
        self.parent = parent

    def lookup(self, table: str, name: str):
        scope = self
        while scope is not None:
            entry = getattr(scope, table).get(name)
            if entry is not None:
                return entry
            scope = scope.parent
        return None

    def visible(self, table: str):
        names = set()
        scope = self
        while scope is not None:
            names.update(getattr(scope, table))
            scope = scope.parent
        return names


def _num1(name: str, fn: Callable[[float], float]):
    def call(args, fail):
        x = args[0]
        if type(x) is not float:
            fail(0, f"{name}() needs a number, got {type_name(x)}")
        return fn(x)
    return call, 1, 1


def _sqrt(args, fail):
    x = args[0]
    if type(x) is not float:
        fail(0, f"sqrt() needs a number, got {type_name(x)}")
    if x < 0.0:
        fail(0, f"sqrt() of a negative number ({x:.6g})")
    return math.sqrt(x)


def _abs(args, fail):
    x = args[0]
    if type(x) is tuple:
        return (abs(x[0]), abs(x[1]), abs(x[2]))
    if type(x) is not float:
        fail(0, f"abs() needs a number or a vector, got {type_name(x)}")
    return abs(x)


def _length(args, fail):
    v = args[0]
    if type(v) is not tuple:
        fail(0, f"length() needs a vector, got {type_name(v)}")
    return math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])


def _extreme(name: str, pick):
    def call(args, fail):
        kind = type(args[0])
        for k, a in enumerate(args):
            if type(a) not in (float, tuple):
                fail(k, f"{name}() needs numbers or vectors, got {type_name(a)}")
            if type(a) is not kind:
                fail(k, f"{name}() needs arguments of one type, got {type_name(args[0])} and {type_name(a)}")
        if kind is tuple:
            return tuple(pick(a[i] for a in args) for i in range(3))
        return pick(args)
    return call, 2, None


FUNCTIONS = {
    "sin": _num1("sin", math.sin),
    "cos": _num1("cos", math.cos),
    "tan": _num1("tan", math.tan),
    "floor": _num1("floor", lambda x: float(math.floor(x))),
    "sqrt": (_sqrt, 1, 1),
    "abs": (_abs, 1, 1),
    "length": (_length, 1, 1),
    "min": _extreme("min", min),
    "max": _extreme("max", max),
}

_COMPONENTS = {"x": 0, "y": 1, "z": 2}
_OP_WORDS = {"+": "add", "-": "subtract", "*": "multiply", "/": "divide"}


class ExprEvaluator:
    """Evaluates expression nodes of one source; ``context`` suffixes loop variables."""

    def __init__(self, context: Callable[[], str]):
        self.context = context
        self.ops = 0  # operators applied so far (the evaluator's work budget counts them)

    def fail(self, src: Source, node_or_range, message: str):
        if isinstance(node_or_range, Node):
            start, end = node_or_range.start, node_or_range.end
        else:
            start, end = node_or_range
        raise src.error(message + self.context(), start, end)

    def value(self, node: Node, scope: Scope, src: Source) -> Value:
        t = type(node)
        if t is Const:
            return node.value
        if t is Var:
            return self.var(node, scope, src)
        if t is Binary:
            # Iterative along the left spine: ``1 + 1 + ... + 1`` (left-nested) of any
            # length takes no stack; right operands nest only as deep as parentheses.
            spine = []
            while type(node) is Binary:
                spine.append(node)
                node = node.left
            self.ops += len(spine)
            acc = self.value(node, scope, src)
            for b in reversed(spine):
                acc = self.binary(b, acc, self.value(b.right, scope, src), src)
            return acc
        if t is Vector:
            out = []
            for item in node.items:
                v = self.value(item, scope, src)
                if type(v) is not float:
                    self.fail(src, item, f"vector components must be numbers, got {type_name(v)}")
                out.append(v)
            return (out[0], out[1], out[2])
        if t is Unary:
            v = self.value(node.operand, scope, src)
            if type(v) is float:
                return -v
            if type(v) is tuple:
                return (-v[0], -v[1], -v[2])
            self.fail(src, node, f"cannot negate {type_name(v)}")
        if t is Call:
            return self.call(node, scope, src)
        if t is Member:
            chain = []  # v.x.x.x...: iterative too
            while type(node) is Member:
                chain.append(node)
                node = node.base
            self.ops += len(chain)
            v = self.value(node, scope, src)
            for m in reversed(chain):
                index = _COMPONENTS.get(m.field)
                if index is None:
                    self.fail(src, (m.field_start, m.end), f"unknown component '.{m.field}'; use .x, .y or .z")
                if type(v) is not tuple:
                    self.fail(src, m.base, f"'.{m.field}' needs a vector, got {type_name(v)}")
                v = v[index]
            return v
        raise AssertionError(f"not an expression: {t.__name__}")

    def var(self, node: Var, scope: Scope, src: Source) -> Value:
        entry = scope.lookup("values", node.name)
        if entry is not None:
            return entry[0]
        if node.name in CONSTANTS:
            return CONSTANTS[node.name]
        if node.name in FUNCTIONS:
            self.fail(src, node, f"'{node.name}' is a function; call it as {node.name}(...)")
        if scope.lookup("materials", node.name) is not None:
            self.fail(src, node, f"'{node.name}' is a material, not a value")
        hint = did_you_mean(node.name, scope.visible("values") | set(CONSTANTS))
        self.fail(src, node, f"unknown name '{node.name}'{hint}")

    def binary(self, node: Binary, a: Value, b: Value, src: Source) -> Value:
        """``a op b`` for the values of ``node``'s operands."""
        op = node.op
        ta, tb = type(a), type(b)
        if ta is float and tb is float:
            if op == "+":
                r = a + b
            elif op == "-":
                r = a - b
            elif op == "*":
                r = a * b
            else:
                if b == 0.0:
                    self.fail(src, node.right, "division by zero")
                r = a / b
            if r - r != 0.0:  # inf or nan
                self.fail(src, node, "arithmetic overflow: the result is not a finite number")
            return r
        if ta is bool or tb is bool or (ta is float and op != "*"):
            self.fail(src, node, f"cannot {_OP_WORDS[op]} {type_name(a)} and {type_name(b)}")
        if tb is float:  # vector op number
            if op in ("+", "-"):
                self.fail(src, node, f"cannot {_OP_WORDS[op]} {type_name(a)} and {type_name(b)}")
            if op == "/":
                if b == 0.0:
                    self.fail(src, node.right, "division by zero")
                r = (a[0] / b, a[1] / b, a[2] / b)
            else:
                r = (a[0] * b, a[1] * b, a[2] * b)
        elif ta is float:  # number * vector
            r = (a * b[0], a * b[1], a * b[2])
        elif op == "+":
            r = (a[0] + b[0], a[1] + b[1], a[2] + b[2])
        elif op == "-":
            r = (a[0] - b[0], a[1] - b[1], a[2] - b[2])
        elif op == "*":
            r = (a[0] * b[0], a[1] * b[1], a[2] * b[2])
        else:
            if 0.0 in b:
                self.fail(src, node.right, f"division by zero (component {'xyz'[b.index(0.0)]} is 0)")
            r = (a[0] / b[0], a[1] / b[1], a[2] / b[2])
        if not all(math.isfinite(c) for c in r):
            self.fail(src, node, "arithmetic overflow: the result is not a finite vector")
        return r

    def call(self, node: Call, scope: Scope, src: Source) -> Value:
        entry = FUNCTIONS.get(node.name)
        if entry is None:
            if scope.lookup("values", node.name) is not None or node.name in CONSTANTS:
                self.fail(src, (node.start, node.name_end), f"'{node.name}' is a value, not a function")
            hint = did_you_mean(node.name, FUNCTIONS)
            self.fail(src, (node.start, node.name_end), f"unknown function '{node.name}'{hint}")
        fn, low, high = entry
        n = len(node.args)
        if n < low or (high is not None and n > high):
            if high is None:
                want = f"at least {low} arguments"
            else:
                want = f"{low} argument" + ("s" if low != 1 else "")
            self.fail(src, node, f"{node.name}() takes {want}, got {n}")
        args = [self.value(a, scope, src) for a in node.args]

        def fail(k, message):
            self.fail(src, node.args[k], message)

        r = fn(args, fail)
        if type(r) is float and not math.isfinite(r):
            self.fail(src, node, f"{node.name}() overflowed: the result is not a finite number")
        return r
