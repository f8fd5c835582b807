"""Evaluate expressions: numbers, 3-vectors and booleans, with positioned errors.

Guarantees every value it returns is finite: division by zero, a function outside its
domain and any overflow are errors at the offending subexpression. Angles given to
``sin``/``cos``/``tan`` are radians (``pi`` is built in); rotations in blocks are
degrees. Vectors are tuples of three floats.
"""
from __future__ import annotations

import math
from typing import Callable, Dict, Optional

from .errors import did_you_mean
from .lexer import Source
from .syntax import Binary, Call, Const, Member, Node, Unary, Value, Var, Vector

CONSTANTS: Dict[str, float] = {"pi": math.pi}

#: The animation built-ins: seconds since frame 0 and the frame index. A script may
#: shadow them (a loop variable named ``frame`` keeps working); an expression that reads
#: them, or a ``let`` that did, *varies*: ``ExprEvaluator.varying`` says so.
TIME_NAMES = ("time", "frame")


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


def _numbers_or_vectors(name, args, fail, first=0):
    kind = type(args[first])
    for k, a in enumerate(args):
        if type(a) not in (float, tuple):
            fail(k, f"{name}() needs numbers or vectors, got {type_name(a)}")
    return kind


def _lanewise(fn, *args):
    """fn over numbers, or component by component where an argument is a vector."""
    if any(type(a) is tuple for a in args):
        pick = [a if type(a) is tuple else (a, a, a) for a in args]
        return tuple(fn(*(p[i] for p in pick)) for i in range(3))
    return fn(*args)


def _mix(name):
    def call(args, fail):
        a, b, t = args
        _numbers_or_vectors(name, args, fail)
        if type(a) is not type(b):
            fail(1, f"{name}() needs two ends of one type, got {type_name(a)} and {type_name(b)}")
        if type(t) is not float:
            fail(2, f"{name}()'s third argument must be a number, got {type_name(t)}")
        return _lanewise(lambda x, y: x + (y - x) * t, a, b)
    return call, 3, 3


def _clamp(args, fail):
    _numbers_or_vectors("clamp", args, fail)
    x, lo, hi = args
    for k, bound in ((1, lo), (2, hi)):
        if type(bound) is tuple and type(x) is not tuple:
            fail(k, f"clamp() of a number needs number bounds, got {type_name(bound)}")
    if any(l > h for l, h in zip(*(b if type(b) is tuple else (b, b, b) for b in (lo, hi)))):
        fail(1, "clamp() needs low <= high")
    return _lanewise(lambda v, l, h: min(max(v, l), h), x, lo, hi)


def _smoothstep(args, fail):
    e0, e1, x = args
    for k, a in enumerate(args):
        if type(a) is not float:
            fail(k, f"smoothstep() needs numbers, got {type_name(a)}")
    if e0 == e1:
        fail(1, "smoothstep() needs two different edges")
    u = min(max((x - e0) / (e1 - e0), 0.0), 1.0)
    return u * u * (3.0 - 2.0 * u)


def _mod(args, fail):
    a, b = args
    for k, v in enumerate(args):
        if type(v) is not float:
            fail(k, f"mod() needs numbers, got {type_name(v)}")
    if b == 0.0:
        fail(1, "mod() by zero")
    return a - b * math.floor(a / b)


def _keyframes(args, fail):
    """keyframes(x, t0, v0, t1, v1, ...): piecewise-linear through (t_i, v_i), held
    constant before t0 and after the last key; times strictly increasing."""
    x, rest = args[0], args[1:]
    if type(x) is not float:
        fail(0, f"keyframes() interpolates at a number, got {type_name(x)}")
    if len(rest) % 2:
        fail(len(args) - 1, "keyframes() takes a position, then pairs of time and value")
    keys = [(rest[k], rest[k + 1]) for k in range(0, len(rest), 2)]
    kind = type(keys[0][1])
    for k, (t, v) in enumerate(keys):
        if type(t) is not float:
            fail(1 + 2 * k, f"a key's time must be a number, got {type_name(t)}")
        if type(v) not in (float, tuple) or type(v) is not kind:
            fail(2 + 2 * k, f"every key's value must be {type_name(keys[0][1])}, got {type_name(v)}")
        if k and t <= keys[k - 1][0]:
            fail(1 + 2 * k, "key times must increase")
    if x <= keys[0][0]:
        return keys[0][1]
    for (t0, v0), (t1, v1) in zip(keys, keys[1:]):
        if x <= t1:
            u = (x - t0) / (t1 - t0)
            return _lanewise(lambda a, b: a + (b - a) * u, v0, v1)
    return keys[-1][1]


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
    "mix": _mix("mix"),
    "lerp": _mix("lerp"),
    "clamp": (_clamp, 3, 3),
    "smoothstep": (_smoothstep, 3, 3),
    "mod": (_mod, 2, 2),
    "keyframes": (_keyframes, 3, None),
}

_COMPONENTS = {"x": 0, "y": 1, "z": 2}
_OP_WORDS = {"+": "add", "-": "subtract", "*": "multiply", "/": "divide"}


class ExprEvaluator:
    """Evaluates expression nodes of one source; ``context`` suffixes loop variables.

    ``time``/``frame``: the values of the animation built-ins. ``varying`` turns True
    when an evaluation reads one of them (or a ``let`` that did: its scope entry has a
    fifth element, True); the caller resets it before the evaluation it asks about."""

    def __init__(self, context: Callable[[], str], time: float = 0.0, frame: int = 0):
        self.context = context
        self.ops = 0  # operators applied so far (the evaluator's work budget counts them)
        self.time = float(time)
        self.frame = float(frame)
        self.varying = False
        self.read_time = False  # any expression of the script read time or frame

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
            if len(entry) > 4:
                self.varying = self.read_time = True
            return entry[0]
        if node.name in TIME_NAMES:
            self.varying = self.read_time = True
            return self.time if node.name == "time" else self.frame
        if node.name in CONSTANTS:
            return CONSTANTS[node.name]
        if node.name in FUNCTIONS:
            self.fail(src, node, f"'{node.name}' is a function; call it as {node.name}(...)")
        if scope.lookup("materials", node.name) is not None:
            self.fail(src, node, f"'{node.name}' is a material, not a value")
        hint = did_you_mean(node.name, scope.visible("values") | set(CONSTANTS) | set(TIME_NAMES))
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
