"""Lane-generic arithmetic over llvmlite values, with scene constants folded as we go.

Every distance formula in sdfc is written once against ``Lanes``; the same code emits
a packet of W rays (ray layout: points vary per lane, parameters are splats), W objects
for one ray (object layout: the point is a splat, parameters are per-lane constant
vectors) or one scalar (W = 1). An operand is an ``ir.Value``, a Python float (a splat
constant) or a tuple of W floats (a per-lane constant); constants fold before any
instruction is emitted, so a zero rotation entry or a unit scale costs nothing.

Guarantees: ``min``/``max`` are ``select(fcmp)``, which x86 lowers to one vminps/vmaxps
and which keeps +inf (the empty union) intact. No fast-math flag at all, not even
``contract``: the only fused operations are the ``fma`` calls the formulas write, so
rounding is a function of the formula, never of what else the scene holds.

Below ``Lanes``: the lane helpers every emitter shares, each once (splats, masks and
their bit patterns, popcount, cttz, horizontal minima, counted loops and ifs, and the
stats counters), so no layout keeps a copy of its own.
"""
from __future__ import annotations

import math
from typing import Sequence, Tuple, Union

from llvmlite import ir

from . import abi_types as T

Operand = Union[ir.Value, float, Tuple[float, ...]]

_FLAGS = ()  # see the module docstring: fusion is explicit (Lanes.fma)


class Preformatted(ir.Constant):
    """A constant printed as given (``splat (float 1.0)``, ``poison``): one short token
    where llvmlite would spell out every lane. ``items``: the lane constants, for
    llvmlite's own checks (shufflevector masks)."""

    def __init__(self, typ, text: str, items=()):
        # not Constant.__init__, which would spell the value out lane by lane
        self.type = typ
        self.constant = list(items)
        self._text = text

    def _to_string(self):
        return self._text

    def _get_reference(self):
        return self._text


_REFS = {}


def _ref(scalar, x) -> str:
    """The IR spelling of a float constant (rounded to the scalar type, as llvmlite does)."""
    key = (str(scalar), float(x))
    r = _REFS.get(key)
    if r is None:
        r = _REFS[key] = ir.Constant(scalar, float(x)).get_reference()
    return r


def poison(ty) -> "Preformatted":
    return Preformatted(ty, "poison")


def type_suffix(ty) -> str:
    """LLVM's overload suffix: f32, f64, v8f32, v4f64, i32, v8i1 ..."""
    if isinstance(ty, ir.VectorType):
        return f"v{ty.count}{type_suffix(ty.element)}"
    if isinstance(ty, ir.FloatType):
        return "f32"
    if isinstance(ty, ir.DoubleType):
        return "f64"
    if isinstance(ty, ir.IntType):
        return f"i{ty.width}"
    raise TypeError(ty)


def intrinsic(module: ir.Module, name: str, ty, nargs: int = 1, ret=None):
    """Declare (once) the overloaded intrinsic llvm.<name>.<suffix of ty>."""
    full = f"llvm.{name}.{type_suffix(ty)}"
    if full in module.globals:
        return module.globals[full]
    return ir.Function(module, ir.FunctionType(ret or ty, [ty] * nargs), name=full)


class Lanes:
    def __init__(self, builder: ir.IRBuilder, width: int, precision: str = "f32"):
        self.b = builder
        self.width = width
        self.scalar = ir.FloatType() if precision == "f32" else ir.DoubleType()
        self.ty = self.scalar if width == 1 else ir.VectorType(self.scalar, width)
        self.mask_ty = ir.IntType(1) if width == 1 else ir.VectorType(ir.IntType(1), width)
        self.module = builder.module

    # -- constants -------------------------------------------------------------
    def const(self, x: Operand) -> ir.Value:
        if isinstance(x, ir.Value):
            return x
        if isinstance(x, tuple):
            if len(set(x)) == 1:
                x = x[0]
            else:
                assert len(x) == self.width, (len(x), self.width)
                lanes = ", ".join(f"{self.scalar} {_ref(self.scalar, v)}" for v in x)
                return Preformatted(self.ty, f"<{lanes}>")
        if self.width == 1:
            return ir.Constant(self.scalar, float(x))
        return Preformatted(self.ty, f"splat ({self.scalar} {_ref(self.scalar, x)})")

    @staticmethod
    def is_const(x: Operand) -> bool:
        return not isinstance(x, ir.Value)

    @staticmethod
    def _eq(x: Operand, c: float) -> bool:
        if isinstance(x, tuple):
            return all(v == c for v in x)
        return isinstance(x, float) and x == c

    @staticmethod
    def _fold(op, a, b):
        if isinstance(a, tuple) or isinstance(b, tuple):
            n = len(a) if isinstance(a, tuple) else len(b)
            aa = a if isinstance(a, tuple) else (a,) * n
            bb = b if isinstance(b, tuple) else (b,) * n
            return tuple(op(x, y) for x, y in zip(aa, bb))
        return op(a, b)

    # -- arithmetic ------------------------------------------------------------
    def add(self, a: Operand, b: Operand, name: str = "") -> Operand:
        if self.is_const(a) and self.is_const(b):
            return self._fold(lambda x, y: x + y, a, b)
        if self._eq(a, 0.0):
            return b
        if self._eq(b, 0.0):
            return a
        return self.b.fadd(self.const(a), self.const(b), name=name, flags=_FLAGS)

    def sub(self, a: Operand, b: Operand, name: str = "") -> Operand:
        if self.is_const(a) and self.is_const(b):
            return self._fold(lambda x, y: x - y, a, b)
        if self._eq(b, 0.0):
            return a
        return self.b.fsub(self.const(a), self.const(b), name=name, flags=_FLAGS)

    def mul(self, a: Operand, b: Operand, name: str = "") -> Operand:
        if self.is_const(a) and self.is_const(b):
            return self._fold(lambda x, y: x * y, a, b)
        if self._eq(a, 1.0):
            return b
        if self._eq(b, 1.0):
            return a
        if self._eq(a, 0.0) or self._eq(b, 0.0):
            return 0.0  # operands are finite coordinates, never a distance that may be inf
        return self.b.fmul(self.const(a), self.const(b), name=name, flags=_FLAGS)

    def fma(self, a: Operand, b: Operand, c: Operand, name: str = "") -> Operand:
        """a * b + c rounded once (``llvm.fma``; every target has FMA), after folding.

        Written out, not left to ``contract``: LLVM fuses a contractable pair by use
        counts, so which product of x*y + z*w it fuses depends on the common
        subexpressions of the whole scene, and two builds of one formula (specialized
        and generic, or two layouts) would round differently.
        """
        folds = (self.is_const(a) and self.is_const(b)) or any(
            self._eq(x, k) for x in (a, b) for k in (0.0, 1.0))
        if folds or self._eq(c, 0.0):
            return self.add(self.mul(a, b), c, name=name)
        return self._intrinsic("fma", [self.const(a), self.const(b), self.const(c)], name)

    def div(self, a: Operand, b: Operand, name: str = "") -> Operand:
        if self.is_const(a) and self.is_const(b):
            return self._fold(lambda x, y: x / y, a, b)
        return self.b.fdiv(self.const(a), self.const(b), name=name)

    def neg(self, a: Operand, name: str = "") -> Operand:
        if self.is_const(a):
            return self._fold(lambda x, y: -x, a, 0.0)
        return self.b.fneg(a, name=name)

    def _intrinsic(self, name: str, args: Sequence[ir.Value], result_name: str = "") -> ir.Value:
        fn = intrinsic(self.module, name, self.ty, len(args))
        return self.b.call(fn, list(args), name=result_name)

    def sqrt(self, a: Operand, name: str = "") -> Operand:
        if self.is_const(a):
            return self._fold(lambda x, y: math.sqrt(x), a, 0.0)
        return self._intrinsic("sqrt", [a], name)

    def rint(self, a: Operand, name: str = "") -> Operand:
        """Round to the nearest whole number, ties to even."""
        if self.is_const(a):
            return self._fold(lambda x, y: float(round(x)), a, 0.0)
        return self._intrinsic("rint", [a], name)

    def floor(self, a: Operand, name: str = "") -> Operand:
        if self.is_const(a):
            return self._fold(lambda x, y: float(math.floor(x)), a, 0.0)
        return self._intrinsic("floor", [a], name)

    def sincos(self, x: Operand):
        """(sin x, cos x): x = n pi/2 + r with |r| <= pi/4 (pi/2 in two parts), Taylor
        polynomials in r to degree 9 and 8 (error below 2e-9), and the quadrant n mod 4
        swapping and negating them. Written out so every layout and the AOT object need
        no libm call."""
        if self.is_const(x):
            return self._fold(lambda v, y: math.sin(v), x, 0.0), self._fold(lambda v, y: math.cos(v), x, 0.0)
        n = self.rint(self.mul(x, 2.0 / math.pi))
        r = self.fma(n, -1.5707963705062866, x)  # pi/2 rounded to f32 ...
        r = self.fma(n, 4.371139000186241e-08, r)  # ... and the rest
        r2 = self.mul(r, r)
        s = self.fma(r2, 1.0 / 362880.0, -1.0 / 5040.0)
        s = self.fma(r2, s, 1.0 / 120.0)
        s = self.fma(r2, s, -1.0 / 6.0)
        s = self.fma(self.mul(r, r2), s, r)
        c = self.fma(r2, 1.0 / 40320.0, -1.0 / 720.0)
        c = self.fma(r2, c, 1.0 / 24.0)
        c = self.fma(r2, c, -0.5)
        c = self.fma(r2, c, 1.0)
        q = self.sub(n, self.mul(4.0, self.floor(self.mul(n, 0.25))))  # 0, 1, 2 or 3
        odd = self.b.fcmp_ordered("==", self.const(self.sub(q, self.mul(2.0, self.floor(self.mul(q, 0.5))))),
                                  self.const(1.0))
        high = self.lt(1.5, q)  # quadrants 2 and 3 negate sin; 1 and 2 negate cos
        sin = self.select(odd, c, s)
        cos = self.select(odd, s, c)
        sin = self.select(high, self.neg(sin), sin)
        flip = self.b.xor(odd, high)
        cos = self.select(flip, self.neg(cos), cos)
        return sin, cos

    def abs(self, a: Operand, name: str = "") -> Operand:
        if self.is_const(a):
            return self._fold(lambda x, y: abs(x), a, 0.0)
        return self._intrinsic("fabs", [a], name)

    def min(self, a: Operand, b: Operand, name: str = "") -> Operand:
        if self.is_const(a) and self.is_const(b):
            return self._fold(min, a, b)
        a, b = self.const(a), self.const(b)
        return self.b.select(self.b.fcmp_ordered("<", a, b), a, b, name=name)

    def max(self, a: Operand, b: Operand, name: str = "") -> Operand:
        if self.is_const(a) and self.is_const(b):
            return self._fold(max, a, b)
        a, b = self.const(a), self.const(b)
        return self.b.select(self.b.fcmp_ordered(">", a, b), a, b, name=name)

    # -- comparisons and masks -------------------------------------------------
    def le(self, a: Operand, b: Operand, name: str = "") -> ir.Value:
        return self.b.fcmp_ordered("<=", self.const(a), self.const(b), name=name)

    def lt(self, a: Operand, b: Operand, name: str = "") -> ir.Value:
        return self.b.fcmp_ordered("<", self.const(a), self.const(b), name=name)

    def select(self, mask: ir.Value, a: Operand, b: Operand, name: str = "") -> ir.Value:
        return self.b.select(mask, self.const(a), self.const(b), name=name)

    # -- vec3 helpers (tuples of three operands) --------------------------------
    def dot3(self, a, b) -> Operand:
        return self.fma(a[2], b[2], self.fma(a[1], b[1], self.mul(a[0], b[0])))

    def length3(self, a, name: str = "") -> Operand:
        return self.sqrt(self.dot3(a, a), name=name)

    def length2(self, x: Operand, y: Operand, name: str = "") -> Operand:
        return self.sqrt(self.fma(y, y, self.mul(x, x)), name=name)


# -- lane helpers ------------------------------------------------------------------------

I1 = ir.IntType(1)
I8 = ir.IntType(8)
I32 = ir.IntType(32)
I64 = ir.IntType(64)


def int_lanes(width: int):
    """i32, or <width x i32>."""
    return I32 if width == 1 else ir.VectorType(I32, width)


def int_const(width: int, value: int):
    """An i32 constant in every lane (a scalar at width 1)."""
    if width == 1:
        return I32(value)
    return Preformatted(ir.VectorType(I32, width), f"splat (i32 {int(value)})", [I32(value)] * width)


def lane_iota(width: int):
    return ir.Constant(ir.VectorType(I32, width), [I32(i) for i in range(width)])


def mask_const(e: Lanes, value: bool):
    if e.width == 1:
        return I1(int(value))
    return ir.Constant(e.mask_ty, [I1(int(value))] * e.width)


def splat(b: ir.IRBuilder, value, width: int):
    """A scalar value broadcast to ``width`` lanes (the scalar itself at width 1)."""
    if width == 1:
        return value
    ty = ir.VectorType(value.type, width)
    return b.shuffle_vector(b.insert_element(poison(ty), value, I32(0)), poison(ty),
                            Preformatted(ir.VectorType(I32, width), "zeroinitializer", [I32(0)] * width))


def mask_bits(b: ir.IRBuilder, mask, width: int):
    """Bit pattern of a lane mask as an i32 (vmovmskps on x86)."""
    if width == 1:
        return b.zext(mask, I32)
    return b.zext(b.bitcast(mask, ir.IntType(width)), I32)


def popcount(b: ir.IRBuilder, mask, width: int):
    """Live lanes of a mask, as an i32."""
    return b.call(intrinsic(b.module, "ctpop", I32), [mask_bits(b, mask, width)])


def cttz(b: ir.IRBuilder, value):
    """Index of the lowest set bit of an integer (its width when zero)."""
    ty = value.type
    name = f"llvm.cttz.i{ty.width}"
    fn = b.module.globals.get(name) or ir.Function(b.module, ir.FunctionType(ty, [ty, I1]), name=name)
    return b.call(fn, [value, I1(0)])


def any_lane(b: ir.IRBuilder, mask, width: int):
    if width == 1:
        return mask
    return b.icmp_unsigned("!=", b.bitcast(mask, ir.IntType(width)), ir.Constant(ir.IntType(width), 0))


def _fold_lanes(b: ir.IRBuilder, v, width: int, pick):
    """Fold the lanes of v pairwise with pick(lo, hi) -> i1 'take lo'."""
    while width > 1:
        half = width // 2
        if half == 1:
            lo, hi = b.extract_element(v, I32(0)), b.extract_element(v, I32(1))
        else:
            undef = poison(v.type)
            lo = b.shuffle_vector(v, undef, ir.Constant(ir.VectorType(I32, half), [I32(i) for i in range(half)]))
            hi = b.shuffle_vector(v, undef, ir.Constant(ir.VectorType(I32, half), [I32(half + i) for i in range(half)]))
        v = b.select(pick(lo, hi), lo, hi)
        width = half
    return v


def hmin(b: ir.IRBuilder, v, width: int):
    """Smallest lane of a float vector (select(fcmp olt): no NaN-swallowing minnum)."""
    return _fold_lanes(b, v, width, lambda lo, hi: b.fcmp_ordered("<", lo, hi))



# -- control flow ------------------------------------------------------------------------

def emit_loop(b: ir.IRBuilder, start, end, carried, body, name: str):
    """for i in [start, end) (at least one trip): carried = body(i, carried); returns the
    carried values after the last trip."""
    fn = b.function
    pre = b.block
    loop_bb = fn.append_basic_block(name)
    exit_bb = fn.append_basic_block(f"{name}.done")
    b.branch(loop_bb)
    b.position_at_end(loop_bb)
    i = b.phi(I32, name=f"{name}.i")
    phis = [b.phi(v.type, name=f"{name}.acc") for v in carried]
    out = body(i, list(phis))
    i_n = b.add(i, I32(1))
    latch = b.block
    b.cbranch(b.icmp_signed("<", i_n, end), loop_bb, exit_bb)
    i.add_incoming(start, pre)
    i.add_incoming(i_n, latch)
    for ph, v0, v1 in zip(phis, carried, out):
        ph.add_incoming(v0, pre)
        ph.add_incoming(v1, latch)
    b.position_at_end(exit_bb)
    return out


def emit_if(b: ir.IRBuilder, cond, values, then, name: str):
    """values if not cond, else then(values)."""
    fn = b.function
    then_bb = fn.append_basic_block(name)
    merge_bb = fn.append_basic_block(f"{name}.done")
    before = b.block
    b.cbranch(cond, then_bb, merge_bb)
    b.position_at_end(then_bb)
    out = then(list(values))
    after = b.block
    b.branch(merge_bb)
    b.position_at_end(merge_bb)
    res = []
    for v0, v1 in zip(values, out):
        ph = b.phi(v0.type)
        ph.add_incoming(v0, before)
        ph.add_incoming(v1, after)
        res.append(ph)
    return res


def skip_own(e: "Lanes", d, origin, index, tag: str):
    """Plan.skip_origin's one rule: ``d`` (an object's distance lanes) is +inf where the
    lane's ray is cast from that object (``origin == index``, i32 lanes of e's width)
    and the point is outside it (d > 0). The caller applies it to convex objects only:
    a ray leaving a convex solid outwards never meets it again (docs/numerics.md)."""
    b = e.b
    d = e.const(d)
    own = b.icmp_signed("==", origin, index, name=f"own.{tag}")
    away = b.and_(own, e.lt(e.const(0.0), d), name=f"away.{tag}")
    return b.select(away, e.const(float("inf")), d, name=f"skip.{tag}")


# -- counters (sdfc_stats of runtime/sdfc_abi.h) --------------------------------------------

def stats_add(b: ir.IRBuilder, stats, name: str, value_i64, lane_index=None):
    """stats.name += value (stats.lanes[lane_index] += value for the histogram)."""
    if lane_index is None:
        ptr = T.field_ptr(b, T.STATS, T.STATS_FIELDS, stats, name)
    else:
        ptr = b.gep(stats, [I32(0), I32(T.STATS_FIELDS.index("lanes")), lane_index],
                    inbounds=True, source_etype=T.STATS)
    old = b.load(ptr, typ=I64)
    b.store(b.add(old, value_i64), ptr)


def count_evals(b: ir.IRBuilder, stats, active, width: int, n_objects: int) -> None:
    """evals += live lanes x objects whose distance this step actually computed."""
    if stats is None or n_objects == 0:
        return
    live = b.zext(popcount(b, active, width), I64)
    stats_add(b, stats, "evals", b.mul(live, I64(n_objects)))
