"""The LLVM face of runtime/sdfc_abi.h, derived from its one Python description.

``runtime/abi.py`` describes every struct of the header field for field (ctypes, checked
against the C compiler by tests/runtime/test_runtime_abi.py); the LLVM struct types here
are computed from those ctypes classes, never written a second time, and
tests/runtime/test_runtime_abi.py checks the offsets LLVM's data layout gives them
against the header's ``offsetof`` too. Below the types: the field access every kernel
uses (field pointers, loads of a field, W consecutive array elements).
"""
from __future__ import annotations

import ctypes as C

from llvmlite import ir

from sdfc.runtime import abi

I1 = ir.IntType(1)
I8 = ir.IntType(8)
I16 = ir.IntType(16)
I32 = ir.IntType(32)
I64 = ir.IntType(64)
F32 = ir.FloatType()
F64 = ir.DoubleType()
PTR = ir.PointerType()
VOID = ir.VoidType()

MAX_WIDTH = abi.MAX_WIDTH

_SCALARS = {C.c_int32: I32, C.c_uint32: I32, C.c_uint64: I64, C.c_int64: I64, C.c_float: F32,
            C.c_double: F64,
            C.c_uint8: I8, C.c_void_p: PTR}


def llvm_type(ctype) -> ir.Type:
    """The LLVM type of a ctypes field type: pointers of any kind are ``ptr``."""
    if ctype in _SCALARS:
        return _SCALARS[ctype]
    if issubclass(ctype, C.Array):
        return ir.ArrayType(llvm_type(ctype._type_), ctype._length_)
    if issubclass(ctype, (C._Pointer, C._CFuncPtr)):
        return PTR
    if issubclass(ctype, C.Structure):
        return struct_type(ctype)
    raise TypeError(f"no LLVM type for {ctype!r}")


def struct_type(cls) -> ir.LiteralStructType:
    return ir.LiteralStructType([llvm_type(t) for _, t in cls._fields_])


def field_names(cls) -> tuple:
    return tuple(name for name, _ in cls._fields_)


#: Every struct of the header, by its C name, as LLVM types.
STRUCTS = {name: struct_type(cls) for name, cls in abi.STRUCTS.items()}

RAYS, RAYS_FIELDS = STRUCTS["sdfc_rays"], field_names(abi.Rays)
POINTS, POINTS_FIELDS = STRUCTS["sdfc_points"], field_names(abi.Points)
STATS, STATS_FIELDS = STRUCTS["sdfc_stats"], field_names(abi.Stats)
FRAME, FRAME_FIELDS = STRUCTS["sdfc_frame"], field_names(abi.Frame)
LIGHT = STRUCTS["sdfc_light"]
MATERIAL = STRUCTS["sdfc_material"]

MARCH_FN = ir.FunctionType(VOID, [PTR, PTR])  # sdfc_march_fn
#: The body one march and shadow kernel share (compiler/march.py): sdfc_march_fn's
#: arguments and the kind (i1: shadow).
MARCH_BODY_FN = ir.FunctionType(VOID, [PTR, PTR, I1])
NORMAL_FN = ir.FunctionType(VOID, [PTR])  # sdfc_normal_fn
RENDER_FN = ir.FunctionType(I32, [PTR, I32, PTR, PTR, PTR, PTR])  # sdfc_render


def field_ptr(b: ir.IRBuilder, struct_ty, fields, base, name: str):
    idx = fields.index(name)
    return b.gep(base, [I32(0), I32(idx)], inbounds=True, source_etype=struct_ty, name=f"{name}.pp")


def load_field(b, struct_ty, fields, base, name: str, ty):
    return b.load(field_ptr(b, struct_ty, fields, base, name), name=name, typ=ty)


def array_ptr(b, arr, index, elem_ty, name=""):
    return b.gep(arr, [index], inbounds=True, source_etype=elem_ty, name=name)


def geometry_type(precision: str):
    """The element type of the ray and point geometry arrays (abi.RAYS_GEOMETRY,
    abi.POINTS_GEOMETRY) in a frame of ``precision``: sdfc_rays or sdfc_rays_f64."""
    return F32 if precision == "f32" else F64


def _align(elem_ty) -> int:
    return 8 if isinstance(elem_ty, ir.DoubleType) else 4


def load_lanes(b, arr, index, elem_ty, width: int, name=""):
    """``width`` consecutive elements at arr[index] (a vector, or a scalar for width 1)."""
    ptr = array_ptr(b, arr, index, elem_ty)
    ty = elem_ty if width == 1 else ir.VectorType(elem_ty, width)
    return b.load(ptr, name=name, typ=ty, align=_align(elem_ty))


def store_lanes(b, value, arr, index, elem_ty):
    b.store(value, array_ptr(b, arr, index, elem_ty), align=_align(elem_ty))
