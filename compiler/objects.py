"""Scene objects as camera-relative constants, and the emission of one object's distance.

``prepare_objects`` (compiler/kernel_objects.py, which needs no llvmlite) turns the scene
model into ``KernelObject``s; their constants here: every offset has the
camera position subtracted in f64 (so a scene far from the origin keeps its precision
in f32 kernels) and every transform is folded into the fewest constants (a sphere never
pays for a rotation, a plane is one dot product and an offset, an unrotated box
subtracts its centre only). Objects are ordered by the paper's kind order, then by file
order, which is the tie-break order at a hit (compiler/identify.py).

``Constants`` is the one policy for where an object's numbers come from: folded into
the code (the specialized build), or, in the generic build (``Plan.specialize=False``),
loaded from a writable, externally visible global per object that LLVM cannot see
through, so every box, frame and torus pays the full matrix multiply even when it is
unrotated. The generic build keeps every term the folding drops (x * 1, + 0 * y,
* scale 1), all exact for finite points up to the sign of a zero that |q| and q^2
discard, so both builds render the same image. Every emitter gets its ``Constants``
from the object source (compiler/sources.py); nothing is attached to the module.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Tuple

from llvmlite import ir

from sdfc.language.bounds import Repeat, Twist, child_balls, node_ball
from sdfc.language.model import Csg, Node, Primitive, Vec3, mat_vec

from . import shapes
from .kernel_objects import KernelObject, ir_name, label_of, prepare_objects  # noqa: F401 - re-exported
from .lanes import I32, Lanes, splat


@dataclass(frozen=True)
class LocalFrame:
    """p_local = linear @ p - shift (camera-relative p); distance *= scale."""

    linear: Tuple[float, ...]  # 9 floats, row-major; the identity when `plain`
    shift: Vec3
    scale: float
    plain: bool  # linear is the identity: p_local = p - shift


def local_frame(prim: Primitive, camera: Vec3) -> LocalFrame:
    tr = prim.transform
    rel = tuple(o - c for o, c in zip(tr.offset, camera))
    if not tr.rotated and tr.scale == 1.0:
        return LocalFrame((1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0), rel, 1.0, True)
    m = tr.matrix
    return LocalFrame(tuple(m), mat_vec(m, rel), tr.scale, False)


def sphere_constants(prim: Primitive, camera: Vec3):
    """(centre, radius): rotation never changes a sphere; uniform scale scales the radius."""
    tr = prim.transform
    return tuple(o - k for o, k in zip(tr.offset, camera)), prim.params[0] * tr.scale


def plane_constants(prim: Primitive, camera: Vec3):
    """(n', offset): d = s * n . (M (p - c)) = n' . p - n' . c with n' = s M^T n."""
    tr = prim.transform
    n = prim.params
    m = tr.matrix
    nw = tuple(tr.scale * sum(m[3 * k + j] * n[k] for k in range(3)) for j in range(3))
    c = tuple(o - k for o, k in zip(tr.offset, camera))
    return nw, sum(a * b for a, b in zip(nw, c))


def local_point(e: Lanes, p, frame: LocalFrame):
    """The camera-relative point p in a primitive's local frame."""
    if frame.plain:
        return tuple(e.sub(p[i], frame.shift[i]) for i in range(3))
    m = frame.linear
    return tuple(
        e.sub(e.fma(m[3 * i + 2], p[2], e.fma(m[3 * i + 1], p[1], e.mul(m[3 * i], p[0]))), frame.shift[i])
        for i in range(3)
    )


class Constants:
    """Where objects' numbers come from: folded (``generic=False``) or loaded from one
    writable global per object (the generic build); see the module docstring."""

    def __init__(self, camera: Vec3, generic: bool = False):
        self.camera = camera
        self.generic = generic
        self._globals = {}  # (module, id(prim) or name, scalar) -> GlobalVariable

    # -- one object's operands --------------------------------------------------------
    def _loaded(self, e: Lanes, key, name: str, values):
        """``values`` as loaded scalars splat to e's width, from one global per key."""
        module = e.module
        full = (id(module), key, str(e.scalar))
        g = self._globals.get(full)
        if g is None:
            ty = ir.ArrayType(e.scalar, len(values))
            g = ir.GlobalVariable(module, ty, name=module.get_unique_name(name))
            g.initializer = ir.Constant(ty, [ir.Constant(e.scalar, float(v)) for v in values])
            g.align = 16
            self._globals[full] = g
        out = []
        for k in range(len(values)):
            ptr = e.b.gep(g, [I32(0), I32(k)], inbounds=True, source_etype=g.value_type)
            out.append(splat(e.b, e.b.load(ptr, typ=e.scalar), e.width))
        return tuple(out)

    def sphere(self, e: Lanes, prim: Primitive):
        c, r = sphere_constants(prim, self.camera)
        if self.generic:
            *c, r = self._loaded(e, id(prim), f"sdfc.data.{prim.kind}", c + (r,))
        return tuple(c), r

    def plane(self, e: Lanes, prim: Primitive):
        nw, off = plane_constants(prim, self.camera)
        if self.generic:
            *nw, off = self._loaded(e, id(prim), f"sdfc.data.{prim.kind}", nw + (off,))
        return tuple(nw), off

    def frame(self, e: Lanes, prim: Primitive) -> LocalFrame:
        frame = local_frame(prim, self.camera)
        if not self.generic:
            return frame
        vals = self._loaded(e, id(prim), f"sdfc.data.{prim.kind}",
                            tuple(frame.linear) + tuple(frame.shift) + (frame.scale,))
        return LocalFrame(vals[:9], vals[9:12], vals[12], False)

    # -- a pack's per-lane operands (object layout) -----------------------------------
    def pack_rows(self, e: Lanes, name: str, rows):
        """Per-lane constant rows (tuples of e.width floats) as operands: folded, or in
        the generic build one global of len(rows) vectors, each row loaded whole."""
        if not self.generic:
            return list(rows)
        module = e.module
        vty = ir.VectorType(e.scalar, e.width)
        ty = ir.ArrayType(vty, len(rows))
        g = ir.GlobalVariable(module, ty, name=module.get_unique_name(name))
        g.initializer = ir.Constant(ty, [ir.Constant(vty, [ir.Constant(e.scalar, float(v)) for v in row])
                                         for row in rows])
        g.align = 64
        return [e.b.load(e.b.gep(g, [I32(0), I32(k)], inbounds=True, source_etype=ty), typ=vty, align=4)
                for k in range(len(rows))]


def emit_primitive(e: Lanes, p, prim: Primitive, consts: Constants, name: str = ""):
    """Distance of one primitive at camera-relative point p (3 operands)."""
    if prim.kind == "sphere":
        c, r = consts.sphere(e, prim)
        return shapes.sd_sphere(e, tuple(e.sub(p[i], c[i]) for i in range(3)), r)
    if prim.kind == "plane":
        nw, off = consts.plane(e, prim)
        return shapes.sd_plane(e, p, nw, off)
    frame = consts.frame(e, prim)
    d = shapes.local_distance(e, local_point(e, p, frame), prim.kind, shapes.constants(prim.kind, prim.params))
    return e.mul(d, frame.scale, name=name)


def emit_node(e: Lanes, p, node: Node, consts: Constants, name: str = ""):
    """One node's distance; a given ``name`` labels the result in the IR (and, through
    compiler/source_map.py, the assembly), whatever instruction the formula ended on."""
    d = _emit_node(e, p, node, consts, name)
    if name and isinstance(d, ir.Instruction) and (not d.name or d.name.startswith(".")):
        d.name = name
    return d


def _emit_node(e: Lanes, p, node: Node, consts: Constants, name: str = ""):
    if isinstance(node, Primitive):
        return emit_primitive(e, p, node, consts, name)
    assert isinstance(node, Csg)
    if node.op == "repeat":
        return _emit_repeat(e, p, node, consts)
    if node.op == "twist":
        return _emit_twist(e, p, node, consts)
    return shapes.emit_combined(e, node.op, [emit_node(e, p, c, consts) for c in node.children], node.radius)


def _emit_repeat(e: Lanes, p, node: Csg, consts: Constants):
    """A repeat: its children's union evaluated in the cell of p (compiler/shapes.py
    op_repeat), the origin relative to the camera (in f64) like every constant."""
    rep = Repeat.of(node)
    origin = tuple(o - k for o, k in zip(rep.origin, consts.camera))

    def child(q):
        return shapes.emit_combined(e, "union", [emit_node(e, q, c, consts) for c in node.children])

    balls = child_balls(node)  # world centres: the camera cancels in the reaches
    return shapes.op_repeat(e, p, origin, rep.rotation, rep.scale, rep.cell, rep.limit, rep.gaps(balls),
                            rep.extents(balls), node_ball(node, consts.camera), child)


def _emit_twist(e: Lanes, p, node: Csg, consts: Constants):
    """A twist: its children's union at the point turned back about the axis
    (compiler/shapes.py op_twist), scaled by the twist's step factor."""
    tw = Twist.of(node)
    balls = child_balls(node)
    origin = tuple(o - k for o, k in zip(tw.origin, consts.camera))

    def child(q):
        return shapes.emit_combined(e, "union", [emit_node(e, q, c, consts) for c in node.children])

    return shapes.op_twist(e, p, origin, tw.rotation, tw.scale, tw.rate, tw.reach(balls),
                           tw.ball(child_balls(node, consts.camera), consts.camera), child)
