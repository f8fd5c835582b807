"""IR scaffolding every layout shares: ABI struct access, masks, counters, the identify step.

A layout module (emit_ray, emit_object, emit_scalar, emit_mixed) decides how rays and
objects map to lanes; everything about reading the ABI structs, counting, and choosing
the hit object at the end of a march lives here, once.
"""
from __future__ import annotations

from dataclasses import dataclass

from llvmlite import ir

from . import abi_types as T
from .scene_sdf import emit_node, ir_name
from .vexpr import Lanes, intrinsic


@dataclass
class KernelConfig:
    """What a march or shadow kernel needs to know beyond the objects themselves."""

    camera: tuple  # camera position; kernels work camera-relative
    hit_epsilon: float
    max_steps: int
    precision: str = "f32"
    stats: bool = False
    cull: bool = True  # branch over bounding-hierarchy clusters (exact; compiler/bounds.py)


def field_ptr(b: ir.IRBuilder, struct_ty, fields, base, name: str):
    idx = fields.index(name)
    return b.gep(base, [T.I32(0), T.I32(idx)], inbounds=True, source_etype=struct_ty, name=f"{name}.pp")


def load_field(b, struct_ty, fields, base, name: str, ty):
    return b.load(field_ptr(b, struct_ty, fields, base, name), name=name, typ=ty)


def array_ptr(b, arr, index, elem_ty, name=""):
    return b.gep(arr, [index], inbounds=True, source_etype=elem_ty, name=name)


def load_lanes(b, arr, index, elem_ty, width: int, name=""):
    """Load `width` consecutive elements at arr[index] (a vector, or a scalar for width 1)."""
    ptr = array_ptr(b, arr, index, elem_ty)
    ty = elem_ty if width == 1 else ir.VectorType(elem_ty, width)
    return b.load(ptr, name=name, typ=ty, align=4)


def store_lanes(b, value, arr, index, elem_ty):
    b.store(value, array_ptr(b, arr, index, elem_ty), align=4)


def lane_iota(width: int):
    return ir.Constant(ir.VectorType(T.I32, width), [T.I32(i) for i in range(width)])


def splat_i32(b, value, width: int):
    """Broadcast an i32 value to a vector of `width`."""
    if width == 1:
        return value
    vty = ir.VectorType(T.I32, width)
    undef = ir.Constant(vty, ir.Undefined)
    v = b.insert_element(undef, value, T.I32(0))
    return b.shuffle_vector(v, undef, ir.Constant(ir.VectorType(T.I32, width), [T.I32(0)] * width))


def mask_bits(b, mask, width: int):
    """Bit pattern of a lane mask as an integer (vmovmskps on x86)."""
    if width == 1:
        return b.zext(mask, T.I32)
    return b.zext(b.bitcast(mask, ir.IntType(width)), T.I32)


def popcount(b, mask, width: int):
    bits = mask_bits(b, mask, width)
    fn = intrinsic(b.module, "ctpop", T.I32)
    return b.call(fn, [bits])


def any_lane(b, mask, width: int):
    if width == 1:
        return mask
    return b.icmp_unsigned("!=", b.bitcast(mask, ir.IntType(width)), ir.Constant(ir.IntType(width), 0))


def stats_add(b, stats, name: str, value_i64, lane_index=None):
    if lane_index is None:
        ptr = field_ptr(b, T.STATS, T.STATS_FIELDS, stats, name)
    else:
        ptr = b.gep(stats, [T.I32(0), T.I32(T.STATS_FIELDS.index("lanes")), lane_index],
                    inbounds=True, source_etype=T.STATS)
    old = b.load(ptr, typ=T.I64)
    b.store(b.add(old, value_i64), ptr)


def to_kernel_precision(e: Lanes, b, value):
    """f32 ABI values into the kernel's precision."""
    if e.scalar == T.F32:
        return value
    return b.fpext(value, e.ty)


def to_f32(e: Lanes, b, value, width: int):
    if e.scalar == T.F32:
        return value
    ty = T.F32 if width == 1 else ir.VectorType(T.F32, width)
    return b.fptrunc(value, ty)


def emit_identify(e: Lanes, objects, cfg: KernelConfig, p, t, width: int):
    """Hit object per lane at point p: the first object (kind order) within the hit
    threshold, as the paper picks it; where none is (an exhausted ray), the nearest."""
    b = e.b
    ity = T.I32 if width == 1 else ir.VectorType(T.I32, width)
    minus1 = ir.Constant(ity, -1) if width == 1 else ir.Constant(ity, [T.I32(-1)] * width)
    thr = e.mul(t, cfg.hit_epsilon)
    first = minus1
    near = minus1
    near_d = e.const(float("inf"))
    for obj in objects:
        d = emit_node(e, p, obj.node, cfg.camera, name=f"id.{ir_name(obj.label)}")
        d = e.const(d)
        oid = ir.Constant(ity, obj.index) if width == 1 else ir.Constant(ity, [T.I32(obj.index)] * width)
        take = b.and_(b.icmp_signed("==", first, minus1), e.le(d, thr))
        first = b.select(take, oid, first)
        closer = e.lt(d, near_d)
        near = b.select(closer, oid, near)
        near_d = b.select(closer, d, near_d)
    return b.select(b.icmp_signed("==", first, minus1), near, first)
