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

The third mode is an animated build's (``params``, a compiler/params.py ``ParamLayout``):
the numbers of what varies between frames are slots of the frame's parameter block
(f64, camera-relative, computed on the host per frame), loaded and rounded to the
kernel's precision once in each kernel's entry block; everything else is folded. A
varying object's frame keeps its whole matrix, like the generic build, so it renders
what a static build of the same frame renders.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Tuple

from llvmlite import ir

from sdfc.language.bounds import DEFORMS, Repeat, child_balls, node_ball
from sdfc.language.model import Csg, Node, Primitive, Vec3, mat_vec

from . import abi_types as T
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

    def __init__(self, camera: Vec3, generic: bool = False, params=None):
        self.camera = camera
        self.generic = generic
        self.params = params  # compiler.params.ParamLayout, or None
        self._globals = {}  # (module, id(prim) or name, scalar) -> GlobalVariable
        self._slots = {}  # (id(function), slot, scalar, width) -> the loaded, splat value
        self._blocks = {}  # id(function) -> the function's parameter block pointer

    # -- per-frame parameters -----------------------------------------------------------
    def _param(self, e: Lanes, slot: int):
        """Slot ``slot`` of the frame's parameter block in e's precision and width,
        loaded in the function's entry block (once per function)."""
        fn = e.b.function
        key = (id(fn), slot, str(e.scalar))
        x = self._slots.get(key)
        if x is None:
            x = self._slots[key] = self._load_param(fn, slot, e.scalar)
        return splat(e.b, x, e.width)

    def _load_param(self, fn, slot: int, scalar):
        entry = fn.entry_basic_block
        b = ir.IRBuilder(entry)
        if entry.is_terminated:
            b.position_before(entry.terminator)
        else:
            b.position_at_end(entry)
        block = self._blocks.get(id(fn))
        if block is None:
            arg = fn.args[0]
            rays = len(fn.args) == 2 or fn.function_type == T.MARCH_BODY_FN  # else an sdfc_points kernel
            sty, fields = (T.RAYS, T.RAYS_FIELDS) if rays else (T.POINTS, T.POINTS_FIELDS)
            block = self._blocks[id(fn)] = T.load_field(b, sty, fields, arg, "params", T.PTR)
        label = ir_name(self.params.slots[slot].label)
        ptr = b.gep(block, [ir.Constant(T.I64, slot)], inbounds=True, source_etype=ir.DoubleType())
        x = b.load(ptr, typ=ir.DoubleType(), name=f"param{slot}.{label}")
        if isinstance(scalar, ir.FloatType):
            x = b.fptrunc(x, scalar)
        return x

    def _prim_params(self, e: Lanes, prim: Primitive):
        """(mode, loaded slot values) when the primitive reads parameters, else None."""
        if self.params is None:
            return None
        found = self.params.prim_slots.get(id(prim))
        if found is None:
            return None
        mode, slots = found
        return mode, [self._param(e, k) for k in slots]

    def folded(self, prim: Primitive) -> bool:
        """The primitive's numbers are folded into the code (not data, not slots)."""
        return not self.generic and (self.params is None or id(prim) not in self.params.prim_slots)

    def ball(self, e: Lanes, objects, ball):
        """A bounding-hierarchy cluster's (centre, radius): folded, or when the cluster
        holds a parameterized object, refitted per frame (slots)."""
        if self.params is not None:
            slots = self.params.ball_slots.get(tuple(sorted(o.index for o in objects)))
            if slots is not None:
                vals = [self._param(e, k) for k in slots]
                return tuple(vals[:3]), vals[3]
        return ball

    def shape_params(self, e: Lanes, prim: Primitive):
        """A local-frame primitive's own parameters (size, radii): folded, or slots."""
        found = self._prim_params(e, prim)
        if found is not None and found[0] == "full":
            return tuple(found[1][13:])  # the kind's constants (compiler/params.py computes them per frame)
        return shapes.constants(prim.kind, prim.params)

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
        found = self._prim_params(e, prim)
        if found is not None:
            vals = found[1]
            return tuple(vals[:3]), (vals[3] if found[0] == "full" else r)
        if self.generic:
            *c, r = self._loaded(e, id(prim), f"sdfc.data.{prim.kind}", c + (r,))
        return tuple(c), r

    def plane(self, e: Lanes, prim: Primitive):
        nw, off = plane_constants(prim, self.camera)
        found = self._prim_params(e, prim)
        if found is not None:
            vals = found[1]
            return (tuple(vals[:3]), vals[3]) if found[0] == "full" else (nw, vals[0])
        if self.generic:
            *nw, off = self._loaded(e, id(prim), f"sdfc.data.{prim.kind}", nw + (off,))
        return tuple(nw), off

    def frame(self, e: Lanes, prim: Primitive) -> LocalFrame:
        frame = local_frame(prim, self.camera)
        found = self._prim_params(e, prim)
        if found is not None:
            vals = found[1]
            if found[0] == "full":
                return LocalFrame(tuple(vals[:9]), tuple(vals[9:12]), vals[12], False)
            return LocalFrame(frame.linear, tuple(vals[:3]), frame.scale, frame.plain)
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


#: A sphere, box, box frame or torus ring at least this many times larger than its
#: distance from the camera is evaluated in a form that does not cancel
#: (shapes.far_sphere, far_box_q, far_torus): in
#: f32 |p - c| - r rounds at 2^-24 r, which past ~170x the distance is above the hit
#: threshold (hit_epsilon * t) and the surface turns to speckle (docs/numerics.md).
GIANT_RATIO = 256.0


def giant_sphere(c, r: float) -> bool:
    """A folded sphere (camera-relative centre c) that dwarfs its distance to the camera."""
    import math

    return r > GIANT_RATIO * abs(math.hypot(*c) - r)


def giant_box(frame: "LocalFrame", extents) -> bool:
    """A folded box (or box frame's outer box) that dwarfs its distance to the camera
    (its exact distance at the camera, local units)."""
    import math

    q = [abs(-s) - h for s, h in zip(frame.shift, extents)]
    outside = math.sqrt(sum(max(x, 0.0) ** 2 for x in q))
    dist = outside + min(max(q), 0.0)
    return max(extents) > GIANT_RATIO * abs(dist)


def giant_torus(frame: "LocalFrame", r1: float, r2: float) -> bool:
    """A folded torus whose ring dwarfs its distance to the camera (local units)."""
    import math

    s = frame.shift
    dist = math.hypot(math.hypot(s[0], s[2]) - r1, s[1]) - r2
    return r1 > GIANT_RATIO * abs(dist)


def emit_primitive(e: Lanes, p, prim: Primitive, consts: Constants, name: str = ""):
    """Distance of one primitive at camera-relative point p (3 operands)."""
    if prim.kind == "sphere":
        c, r = consts.sphere(e, prim)
        if consts.folded(prim) and giant_sphere(c, r):
            return shapes.far_sphere(e, p, c, r)
        return shapes.sd_sphere(e, tuple(e.sub(p[i], c[i]) for i in range(3)), r)
    if prim.kind == "plane":
        nw, off = consts.plane(e, prim)
        return shapes.sd_plane(e, p, nw, off)
    frame = consts.frame(e, prim)
    params = consts.shape_params(e, prim)
    if prim.kind in ("box", "boxframe") and consts.folded(prim) and giant_box(frame, params[:3]):
        u = p if frame.plain else local_point(e, p, LocalFrame(frame.linear, (0.0, 0.0, 0.0), 1.0, False))
        q = shapes.far_box_q(e, u, frame.shift, params[:3])
        d = shapes.box_from_q(e, q) if prim.kind == "box" else shapes.boxframe_from_q(e, q, params[3])
        return e.mul(d, frame.scale, name=name)
    if prim.kind == "torus" and consts.folded(prim) and giant_torus(frame, params[0], params[1]):
        u = p if frame.plain else local_point(e, p, LocalFrame(frame.linear, (0.0, 0.0, 0.0), 1.0, False))
        return e.mul(shapes.far_torus(e, u, frame.shift, params[0], params[1]), frame.scale, name=name)
    d = shapes.local_distance(e, local_point(e, p, frame), prim.kind, params)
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
    if node.op in DEFORMS:
        return _emit_deform(e, p, node, consts)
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


def _emit_deform(e: Lanes, p, node: Csg, consts: Constants):
    """A twist or bend: its children's union at the point turned back about the axis
    (compiler/shapes.py op_twist, op_bend), scaled by the step factor."""
    tw = DEFORMS[node.op].of(node)
    balls = child_balls(node)
    origin = tuple(o - k for o, k in zip(tw.origin, consts.camera))

    def child(q):
        return shapes.emit_combined(e, "union", [emit_node(e, q, c, consts) for c in node.children])

    op = shapes.op_twist if node.op == "twist" else shapes.op_bend
    return op(e, p, origin, tw.rotation, tw.scale, tw.rate, tw.reach(balls),
              tw.ball(child_balls(node, consts.camera), consts.camera), child)
