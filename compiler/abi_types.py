"""LLVM mirrors of the structs in runtime/sdfc_abi.h that generated kernels touch.

Field order here must match the header; tests/test_abi.py compares the offsets LLVM's
data layout gives these types with the C compiler's offsetof.
"""
from __future__ import annotations

from llvmlite import ir

I1 = ir.IntType(1)
I8 = ir.IntType(8)
I32 = ir.IntType(32)
I64 = ir.IntType(64)
F32 = ir.FloatType()
PTR = ir.PointerType()
VOID = ir.VoidType()

MAX_WIDTH = 16

# sdfc_rays: n, reserved, ox, oy, oz, dx, dy, dz, t, tmax, obj, steps, lowlane
RAYS_FIELDS = ("n", "reserved", "ox", "oy", "oz", "dx", "dy", "dz", "t", "tmax", "obj", "steps", "lowlane")
RAYS = ir.LiteralStructType([I32, I32] + [PTR] * 11)

# sdfc_points: n, reserved, px, py, pz, obj, nx, ny, nz
POINTS_FIELDS = ("n", "reserved", "px", "py", "pz", "obj", "nx", "ny", "nz")
POINTS = ir.LiteralStructType([I32, I32] + [PTR] * 7)

# sdfc_stats
STATS_FIELDS = (
    "rays_primary", "rays_shadow", "rays_reflection", "steps", "evals", "exhausted",
    "packet_iters", "lanes",
)
STATS = ir.LiteralStructType([I64] * 7 + [ir.ArrayType(I64, MAX_WIDTH + 1)])

MARCH_FN = ir.FunctionType(VOID, [PTR, PTR])
NORMAL_FN = ir.FunctionType(VOID, [PTR])


def field_index(fields, name: str) -> int:
    return fields.index(name)
