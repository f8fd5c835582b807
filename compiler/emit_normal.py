"""sdfc_normal: the gradient of the hit object's own distance, one point at a time.

Shared by every layout. For one point the taps of the chosen difference scheme are the
lanes of one vector (8 wide for 6 taps, 4 wide for 4), so the hit object's distance is
evaluated once for all taps; a switch on the object index picks that object's inlined
code. Zero or non-finite gradients give (0, 1, 0) instead of NaN, and taps never come closer
than TAP_FLOOR[precision] |p|, where the kernel's precision could no longer tell them apart
(docs/numerics.md). Points and normals are of the kernel's precision (sdfc_points in
f32, sdfc_points_f64 in f64).

Schemes (Settings.normal_method, epsilon h = Settings.normal_epsilon):
  central  6 taps, p +- h e_i (the paper's)
  tetra    4 taps, p + h k for k in the tetrahedron (1,-1,-1), (-1,-1,1), (-1,1,-1), (1,1,1)
  forward  4 taps, p and p + h e_i
"""
from __future__ import annotations

from llvmlite import ir

from . import abi_types as T
from .abi_types import array_ptr, load_field
from .lanes import Lanes, intrinsic, splat as splat_lanes
from .objects import emit_node, ir_name

TAPS = {
    "central": ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)),
    "tetra": ((1, -1, -1), (-1, -1, 1), (-1, 1, -1), (1, 1, 1)),
    "forward": ((0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)),
}


def _gradient(e: Lanes, b, d, method: str):
    lane = [b.extract_element(d, T.I32(i)) for i in range(len(TAPS[method]))]
    if method == "central":
        return tuple(b.fsub(lane[2 * i], lane[2 * i + 1]) for i in range(3))
    if method == "forward":
        return tuple(b.fsub(lane[i + 1], lane[0]) for i in range(3))
    out = []
    for axis in range(3):
        acc = None
        for k, v in zip(TAPS["tetra"], lane):
            term = v if k[axis] > 0 else b.fneg(v)
            acc = term if acc is None else b.fadd(acc, term)
        out.append(acc)
    return tuple(out)


#: Taps are at least this many times |p| apart, by precision: a camera-relative f32
#: coordinate is rounded at about 2^-24 |p|, so a normal_epsilon below ~2^-20 |p| (a
#: scene scaled up without its normal_epsilon) would put every tap on the same float and
#: every normal on the +y fallback; at the defaults the f32 floor acts beyond |p| = 105.
#: An f64 point is rounded at 2^-53 |p|: its floor, 2^-40 |p| (8192 rounding units, so
#: the differences keep ~13 bits), acts only beyond |p| = 1.1e8 at the defaults, and a
#: feature 1e-5 of its distance gets taps of normal_epsilon, not of millimetres.
TAP_FLOOR = {"f32": 2.0 ** -20, "f64": 2.0 ** -40}


def _tap_step(b, module, coords, h: float, sty):
    """max(h, TAP_FLOOR |p|) for the camera-relative point p."""
    len2 = b.fadd(b.fadd(b.fmul(coords[0], coords[0]), b.fmul(coords[1], coords[1])), b.fmul(coords[2], coords[2]))
    precision = "f32" if sty == T.F32 else "f64"
    floor = b.fmul(b.call(intrinsic(module, "sqrt", sty), [len2]), ir.Constant(sty, TAP_FLOOR[precision]))
    step = ir.Constant(sty, h)
    return b.select(b.fcmp_ordered(">", floor, step), floor, step, name="tap.step")


def emit_normal_kernel(module: ir.Module, source, method: str, h: float, precision: str):
    """One case per code object of the source; the rest (table rows) through the
    source's fallback (compiler/sources.py)."""
    fn = ir.Function(module, T.NORMAL_FN, name="sdfc_normal")
    pts = fn.args[0]
    pts.name = "points"
    entry = fn.append_basic_block("entry")
    b = ir.IRBuilder(entry)
    arr = {f: load_field(b, T.POINTS, T.POINTS_FIELDS, pts, f, T.PTR)
           for f in ("px", "py", "pz", "obj", "nx", "ny", "nz")}
    n = load_field(b, T.POINTS, T.POINTS_FIELDS, pts, "n", T.I32)
    loop = fn.append_basic_block("point")
    store_bb = fn.append_basic_block("store")
    exit_bb = fn.append_basic_block("exit")
    b.cbranch(b.icmp_signed(">", n, T.I32(0)), loop, exit_bb)

    b.position_at_end(loop)
    i = b.phi(T.I32, name="i")
    i.add_incoming(T.I32(0), entry)
    taps = TAPS[method]
    # One register of taps: 4-tap schemes fit a ymm of doubles (or an xmm of floats).
    nlanes = 4 if len(taps) <= 4 else 8
    e = Lanes(b, nlanes, precision)
    sty = e.scalar
    coords = []
    for f in ("px", "py", "pz"):
        coords.append(b.load(array_ptr(b, arr[f], i, sty), typ=sty, name=f))
    oid = b.load(array_ptr(b, arr["obj"], i, T.I32), typ=T.I32, name="obj")
    pad = [(0, 0, 0)] * (nlanes - len(taps))
    lanes = []

    def splat(v):
        return splat_lanes(b, v, nlanes)

    step = splat(_tap_step(b, module, coords, h, sty))
    for axis in range(3):
        offs = tuple(float(k[axis]) for k in taps) + tuple(0.0 for _ in pad)
        lanes.append(b.fadd(splat(coords[axis]), b.fmul(step, e.const(offs))) if any(offs) else splat(coords[axis]))
    p = tuple(lanes)

    sw_default = fn.append_basic_block("obj.none")
    at_switch = b.block
    default_bb, incoming = source.normal_fallback(e, p, oid, store_bb, sw_default,
                                                  lambda d: _gradient(e, b, d, method))
    b.position_at_end(at_switch)
    sw = b.switch(oid, default_bb)
    for obj in source.code:
        bb = fn.append_basic_block(f"obj.{ir_name(obj.label)}")
        sw.add_case(T.I32(obj.index), bb)
        b.position_at_end(bb)
        d = e.const(emit_node(e, p, obj.node, source.consts, name=f"n.{ir_name(obj.label)}"))
        g = _gradient(e, b, d, method)
        incoming.append((g, b.block))
        b.branch(store_bb)
    b.position_at_end(sw_default)
    zero = ir.Constant(sty, 0.0)
    incoming.append(((zero, zero, zero), sw_default))
    b.branch(store_bb)

    b.position_at_end(store_bb)
    g = []
    for axis in range(3):
        ph = b.phi(sty, name="g" + "xyz"[axis])
        for vals, bb in incoming:
            ph.add_incoming(vals[axis], bb)
        g.append(ph)
    len2 = b.fadd(b.fadd(b.fmul(g[0], g[0]), b.fmul(g[1], g[1])), b.fmul(g[2], g[2]))
    length = b.call(intrinsic(module, "sqrt", sty), [len2])
    # Guard: a zero or non-finite gradient (flat spot, degenerate input) gives +y.
    ok = b.and_(b.fcmp_ordered(">", length, ir.Constant(sty, 0.0)),
                b.fcmp_ordered("<", length, ir.Constant(sty, float("inf"))))
    inv = b.fdiv(ir.Constant(sty, 1.0), length)
    out = []
    for axis in range(3):
        out.append(b.select(ok, b.fmul(g[axis], inv), ir.Constant(sty, 1.0 if axis == 1 else 0.0)))
    for axis, f in enumerate(("nx", "ny", "nz")):
        b.store(out[axis], array_ptr(b, arr[f], i, sty))
    i_n = b.add(i, T.I32(1))
    i.add_incoming(i_n, b.block)
    b.cbranch(b.icmp_signed("<", i_n, n), loop, exit_bb)

    b.position_at_end(exit_bb)
    b.ret_void()
    return fn
