"""Scene objects as camera-relative constants, and the emission of their distances.

``prepare_objects`` turns the scene model into ``KernelObject``s: every offset has the
camera position subtracted in f64 (so a scene far from the origin keeps its precision
in f32 kernels) and every transform is folded into the fewest constants (a sphere never
pays for a rotation, a plane is one dot product and an offset, an unrotated box
subtracts its centre only). Objects are ordered by the paper's kind order, then by file
order, which is the tie-break order at a hit.

``emit_object_distance`` emits one object's distance at a point for any layout.

The generic build (``Plan.specialize=False``, ``keep_objects_as_data``) folds nothing:
each primitive's constants live in a writable, externally visible global that LLVM
must load, so every box, frame and torus pays the full matrix multiply even when it
is unrotated. It keeps every term the folding drops (x * 1, + 0 * y, * scale 1), all
exact for finite points up to the sign of a zero that |q| and q^2 discard, so both
builds render the same image.
"""
from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import Tuple

from llvmlite import ir

from sdfc.language.model import KINDS, Csg, Node, Primitive, Scene, Vec3, mat_vec

from . import shapes
from .vexpr import Lanes, poison

_KIND_RANK = {k: i for i, k in enumerate(KINDS)}


@dataclass(frozen=True)
class LocalFrame:
    """p_local = linear @ p - shift (camera-relative p); distance *= scale."""

    linear: Tuple[float, ...]  # 9 floats, row-major; None-like identity when `plain`
    shift: Vec3
    scale: float
    plain: bool  # linear is the identity: p_local = p - shift


@dataclass(frozen=True)
class KernelObject:
    index: int  # index into scene.objects (material table, hit id)
    kind: str  # primitive kind or "csg"
    node: Node
    label: str  # e.g. "sphere@easy.sdf:12", used for IR value names


def local_frame(prim: Primitive, camera: Vec3) -> LocalFrame:
    tr = prim.transform
    rel = tuple(o - c for o, c in zip(tr.offset, camera))
    if not tr.rotated and tr.scale == 1.0:
        return LocalFrame((1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0), rel, 1.0, True)
    m = tr.matrix
    return LocalFrame(tuple(m), mat_vec(m, rel), tr.scale, False)


def label_of(obj, index: int) -> str:
    span = obj.span
    where = f"{span.file.rsplit('/', 1)[-1]}:{span.line}" if span.line > 0 else f"#{index}"
    return f"{obj.name or obj.kind}{index}@{where}"


def prepare_objects(scene: Scene):
    """Scene objects in kind order (the paper's tie-break order), then file order."""
    objs = [
        KernelObject(i, o.kind, o.node, label_of(o, i)) for i, o in enumerate(scene.objects)
    ]
    return sorted(objs, key=lambda k: (_KIND_RANK.get(k.kind, len(KINDS)), k.index))


def _local_point(e: Lanes, p, frame: LocalFrame):
    if frame.plain:
        return tuple(e.sub(p[i], frame.shift[i]) for i in range(3))
    m = frame.linear
    return tuple(
        e.sub(e.fma(m[3 * i + 2], p[2], e.fma(m[3 * i + 1], p[1], e.mul(m[3 * i], p[0]))), frame.shift[i])
        for i in range(3)
    )


class ObjectData:
    """The generic build's object constants: one writable global per primitive.

    External linkage (and no ``constant``) keeps LLVM from proving the values, so no
    identity entry, zero or unit scale folds away. Loads sit where the constant would
    have been used; they are L1 hits, as the specialized build's constant-pool operands
    are.
    """

    def __init__(self, module: ir.Module):
        self.module = module
        self._globals = {}  # (id(prim), scalar type) -> GlobalVariable

    def operands(self, e: Lanes, prim: Primitive, values: Tuple[float, ...]):
        """``values`` as loaded operands of e's width, from prim's global."""
        key = (id(prim), str(e.scalar))
        g = self._globals.get(key)
        if g is None:
            ty = ir.ArrayType(e.scalar, len(values))
            g = ir.GlobalVariable(self.module, ty, name=f"sdfc.data.{prim.kind}{len(self._globals)}")
            g.initializer = ir.Constant(ty, [ir.Constant(e.scalar, float(v)) for v in values])
            g.align = 16
            self._globals[key] = g
        out = []
        for k in range(len(values)):
            ptr = e.b.gep(g, [ir.IntType(32)(0), ir.IntType(32)(k)], inbounds=True, source_etype=g.value_type)
            v = e.b.load(ptr, typ=e.scalar)
            if e.width > 1:
                undef = poison(e.ty)
                zeros = ir.Constant(ir.VectorType(ir.IntType(32), e.width), [ir.IntType(32)(0)] * e.width)
                v = e.b.shuffle_vector(e.b.insert_element(undef, v, ir.IntType(32)(0)), undef, zeros)
            out.append(v)
        return tuple(out)


_OBJECT_DATA: "weakref.WeakKeyDictionary[ir.Module, ObjectData]" = weakref.WeakKeyDictionary()


def keep_objects_as_data(module: ir.Module) -> None:
    """Every primitive emitted into ``module`` from now on reads its constants from data
    (the generic build)."""
    _OBJECT_DATA[module] = ObjectData(module)


def _sphere_constants(prim: Primitive, camera: Vec3):
    """(centre, radius): rotation never changes a sphere; uniform scale scales the radius."""
    tr = prim.transform
    return tuple(o - k for o, k in zip(tr.offset, camera)), prim.params[0] * tr.scale


def _plane_constants(prim: Primitive, camera: Vec3):
    """(n', offset): d = s * n . (M (p - c)) = n' . p - n' . c with n' = s M^T n."""
    tr = prim.transform
    n = prim.params
    m = tr.matrix
    nw = tuple(tr.scale * sum(m[3 * k + j] * n[k] for k in range(3)) for j in range(3))
    c = tuple(o - k for o, k in zip(tr.offset, camera))
    return nw, sum(a * b for a, b in zip(nw, c))


def _frame_as_data(e: Lanes, data: ObjectData, prim: Primitive, frame: LocalFrame) -> LocalFrame:
    vals = data.operands(e, prim, tuple(frame.linear) + tuple(frame.shift) + (frame.scale,))
    return LocalFrame(vals[:9], vals[9:12], vals[12], False)


def emit_primitive(e: Lanes, p, prim: Primitive, camera: Vec3, name: str = ""):
    """Distance of one primitive at camera-relative point p (3 operands)."""
    data = _OBJECT_DATA.get(e.module)
    if prim.kind == "sphere":
        c, r = _sphere_constants(prim, camera)
        if data is not None:
            *c, r = data.operands(e, prim, c + (r,))
        d = tuple(e.sub(p[i], c[i]) for i in range(3))
        return e.sub(e.length3(d), r, name=name)
    if prim.kind == "plane":
        nw, off = _plane_constants(prim, camera)
        if data is not None:
            *nw, off = data.operands(e, prim, nw + (off,))
        return shapes.sd_plane(e, p, nw, off)
    frame = local_frame(prim, camera)
    if data is not None:
        frame = _frame_as_data(e, data, prim, frame)
    d = local_shape(e, _local_point(e, p, frame), prim.kind, prim.params)
    return e.mul(d, frame.scale, name=name)


def local_shape(e: Lanes, q, kind: str, params):
    """A box, frame or torus at q, already in its local frame (compiler/tables.py's
    loops take the same path with loaded parameters)."""
    if kind == "box":
        return shapes.sd_box(e, q, params[:3])
    if kind == "boxframe":
        return shapes.sd_boxframe(e, q, params[:3], params[3])
    if kind == "torus":
        return shapes.sd_torus(e, q, params[0], params[1])
    raise ValueError(kind)  # pragma: no cover - the front end admits only KINDS


def emit_node(e: Lanes, p, node: Node, camera: Vec3, name: str = ""):
    """One node's distance; a given ``name`` labels the result in the IR (and, through
    compiler/source_map.py, the assembly), whatever instruction the formula ended on."""
    d = _emit_node(e, p, node, camera, name)
    if name and isinstance(d, ir.Instruction) and (not d.name or d.name.startswith(".")):
        d.name = name
    return d


def _emit_node(e: Lanes, p, node: Node, camera: Vec3, name: str = ""):
    if isinstance(node, Primitive):
        return emit_primitive(e, p, node, camera, name)
    assert isinstance(node, Csg)
    ds = [emit_node(e, p, c, camera) for c in node.children]
    acc = ds[0]
    for d in ds[1:]:
        if node.op == "union":
            acc = shapes.op_union(e, acc, d)
        elif node.op == "intersect":
            acc = shapes.op_intersect(e, acc, d)
        elif node.op == "subtract":
            acc = shapes.op_subtract(e, acc, d)
        else:
            acc = shapes.op_smooth_union(e, acc, d, node.radius)
    return acc


def ir_name(label: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "._@:" else "_" for ch in label)
