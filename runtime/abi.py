"""ctypes mirrors of every struct and constant in sdfc_abi.h, field for field.

This is the one Python description of the ABI: the compiler's LLVM types are derived
from these classes (compiler/abi_types.py), and Python code that builds a frame for the
C runtime, or calls a generated kernel directly, goes through them.
tests/runtime/test_runtime_abi.py compiles a C program against the header and checks
every size and offset here, and LLVM's for the derived types, against it. Function
pointers in ``Frame`` are plain ``c_void_p`` so that a kernel's integer address can be
stored as is.
"""
from __future__ import annotations

import ctypes as C

ABI_VERSION = 4
MAX_WIDTH = 16
DEFAULT_TILE = 8

FX_SHADOWS = 1
FX_SPECULAR = 2
FX_REFLECT = 4
FX_SOFT = 8
FX_AMBIENT = 16
FX_AO = 32
FX_ALL = 63

PRECISION_F32 = 0
PRECISION_F64 = 1
#: sdfc_frame.precision by the Plan's precision name.
PRECISIONS = {"f32": PRECISION_F32, "f64": PRECISION_F64}

KIND_PRIMARY = 0
KIND_SHADOW = 1
KIND_REFLECTION = 2
KINDS = 3
#: The kind_* arrays' entries by name, in index order.
KIND_NAMES = ("primary", "shadow", "reflection")

SYM_MARCH = "sdfc_march"
SYM_SHADOW = "sdfc_shadow"
SYM_SOFT_SHADOW = "sdfc_soft_shadow"
SYM_CONE = "sdfc_cone"
SYM_NORMAL = "sdfc_normal"
SYM_OCCLUSION = "sdfc_occlusion"

_f32p = C.POINTER(C.c_float)
_i32p = C.POINTER(C.c_int32)
_u8p = C.POINTER(C.c_uint8)
_f64p = C.POINTER(C.c_double)


class Stats(C.Structure):
    _fields_ = [
        ("rays_primary", C.c_uint64),
        ("rays_shadow", C.c_uint64),
        ("rays_reflection", C.c_uint64),
        ("steps", C.c_uint64),
        ("evals", C.c_uint64),
        ("exhausted", C.c_uint64),
        ("packet_iters", C.c_uint64),
        ("lanes", C.c_uint64 * (MAX_WIDTH + 1)),
        ("kind_steps", C.c_uint64 * KINDS),
        ("kind_evals", C.c_uint64 * KINDS),
        ("kind_ns", C.c_uint64 * KINDS),
        ("trace_ns", C.c_uint64),
        ("nodes", C.c_uint64),
    ]


class Rays(C.Structure):
    _fields_ = [
        ("n", C.c_int32),
        ("reserved", C.c_int32),
        ("ox", _f32p), ("oy", _f32p), ("oz", _f32p),
        ("dx", _f32p), ("dy", _f32p), ("dz", _f32p),
        ("t", _f32p),
        ("tmax", _f32p),
        ("obj", _i32p),
        ("steps", _i32p),
        ("lowlane", _u8p),
        ("params", _f64p),
        ("cone_slope", C.c_float),
        ("softness", _f32p),
        ("vis", _f32p),
        ("origin", _i32p),
    ]


class Points(C.Structure):
    _fields_ = [
        ("n", C.c_int32),
        ("reserved", C.c_int32),
        ("px", _f32p), ("py", _f32p), ("pz", _f32p),
        ("obj", _i32p),
        ("nx", _f32p), ("ny", _f32p), ("nz", _f32p),
        ("params", _f64p),
        ("occ", _f32p),
    ]


#: The arrays whose element type is the frame's precision (float, or double in an f64
#: frame: sdfc_rays_f64 / sdfc_points_f64); every other field is the same in both.
RAYS_GEOMETRY = ("ox", "oy", "oz", "dx", "dy", "dz", "t", "tmax")
POINTS_GEOMETRY = ("px", "py", "pz", "nx", "ny", "nz")


def _in_f64(cls, geometry):
    """``cls``'s fields with the geometry arrays' element type double."""
    return [(name, _f64p if name in geometry else ty) for name, ty in cls._fields_]


class Rays64(C.Structure):
    _fields_ = _in_f64(Rays, RAYS_GEOMETRY)


class Points64(C.Structure):
    _fields_ = _in_f64(Points, POINTS_GEOMETRY)


#: The batch structs and geometry element types of each precision.
BATCHES = {"f32": (Rays, Points, C.c_float), "f64": (Rays64, Points64, C.c_double)}

MARCH_FN = C.CFUNCTYPE(None, C.POINTER(Rays), C.POINTER(Stats))
NORMAL_FN = C.CFUNCTYPE(None, C.POINTER(Points))


class Light(C.Structure):
    _fields_ = [
        ("position", C.c_float * 3),
        ("emission", C.c_float * 3),
        ("shadows", C.c_int32),
        ("softness", C.c_float),
    ]


class Material(C.Structure):
    _fields_ = [
        ("color", C.c_float * 3),
        ("kd", C.c_float),
        ("ks", C.c_float),
        ("ns", C.c_float),
        ("ao", C.c_float),
    ]


class Frame(C.Structure):
    _fields_ = [
        ("width", C.c_int32),
        ("height", C.c_int32),
        ("samples", C.c_int32),
        ("n_samples", C.c_int32),
        ("sample_u", _f32p),
        ("sample_v", _f32p),
        ("camera", C.c_float * 9),
        ("tan_half_fov", C.c_float),
        ("max_distance", C.c_float),
        ("t_start", C.c_float),
        ("shadow_t_start", C.c_float),
        ("background", C.c_float * 3),
        ("reflection_depth", C.c_int32),
        ("effects", C.c_int32),
        ("n_lights", C.c_int32),
        ("n_objects", C.c_int32),
        ("lights", C.POINTER(Light)),
        ("materials", C.POINTER(Material)),
        ("march", C.c_void_p),
        ("shadow", C.c_void_p),
        ("normal", C.c_void_p),
        ("tile", C.c_int32),
        ("collect", C.c_int32),
        ("progress", C.POINTER(C.c_int32)),
        ("params", _f64p),
        ("cone", C.c_void_p),
        ("soft_shadow", C.c_void_p),
        ("occlusion", C.c_void_p),
        ("ambient", C.c_float * 3),
        ("precision", C.c_int32),
        ("camera_f64", C.c_double * 9),
        ("tan_half_fov_f64", C.c_double),
    ]


class AovOut(C.Structure):
    """Optional per-pixel outputs of sdfc_render_aov (any pointer may be NULL)."""

    _fields_ = [
        ("depth", _f32p),
        ("normal", _f32p),
        ("object", _i32p),
    ]

_RENDER_OUTPUTS = [C.POINTER(C.c_float), C.POINTER(Stats), C.POINTER(C.c_uint32), C.POINTER(C.c_uint8)]

#: Every function the runtime exports in sdfc_abi.h: C name -> (restype, argtypes), as
#: ctypes wants them (runtime/library.py sets them from here; the ABI test checks each
#: prototype of the header against this table, so an added function is added here too).
FUNCTIONS = {
    "sdfc_render": (C.c_int, [C.POINTER(Frame), C.c_int, *_RENDER_OUTPUTS]),
    "sdfc_render_aov": (C.c_int, [C.POINTER(Frame), C.c_int, *_RENDER_OUTPUTS, C.POINTER(AovOut)]),
    "sdfc_render_region": (C.c_int, [C.POINTER(Frame), C.c_int, C.c_int, C.c_int, C.c_int, C.c_int,
                                     *_RENDER_OUTPUTS, C.POINTER(AovOut)]),
    "sdfc_render_cancellable": (C.c_int, [C.POINTER(Frame), C.c_int, *_RENDER_OUTPUTS, C.POINTER(AovOut),
                                          C.POINTER(C.c_int32)]),
    "sdfc_render_region_cancellable": (C.c_int, [C.POINTER(Frame), C.c_int, C.c_int, C.c_int, C.c_int, C.c_int,
                                                 *_RENDER_OUTPUTS, C.POINTER(AovOut), C.POINTER(C.c_int32)]),
    "sdfc_abi_version": (C.c_int, []),
}

#: runtime/host.h's functions (the object loader, CPU features, 8-bit encoding, the
#: hierarchy build), the same way.
HOST_FUNCTIONS = {
    "sdfc_host_cpu": (C.c_int, []),
    "sdfc_object_load": (C.c_int, [C.c_char_p, C.c_size_t, C.POINTER(C.c_char_p), C.c_int,
                                   C.POINTER(C.c_uint64), C.POINTER(C.c_void_p), C.c_char_p, C.c_size_t]),
    "sdfc_object_free": (None, [C.c_void_p]),
    "sdfc_encode_linear8": (None, [C.POINTER(C.c_float), C.c_size_t, C.c_float, C.POINTER(C.c_uint8),
                                   C.POINTER(C.c_uint64)]),
    "sdfc_build_tree": (C.c_int64, [C.c_int64, C.POINTER(C.c_double), C.POINTER(C.c_double), C.c_int64,
                                    C.c_int64] + [C.POINTER(C.c_double)] * 4 + [C.POINTER(C.c_int64)] * 5),
}
#: host.h's SDFC_CPU_* bits by the feature names LLVM (and plan.TARGET_FEATURES) use.
CPU_BITS = {"avx2": 1, "fma": 2, "avx512f": 4, "avx512vl": 8, "avx512bw": 16, "avx512dq": 32, "avx512cd": 64}

#: Every mirrored struct under its C name, for the ABI test.
STRUCTS = {
    "sdfc_stats": Stats,
    "sdfc_rays": Rays,
    "sdfc_points": Points,
    "sdfc_rays_f64": Rays64,
    "sdfc_points_f64": Points64,
    "sdfc_light": Light,
    "sdfc_material": Material,
    "sdfc_frame": Frame,
    "sdfc_aov_out": AovOut,
}

#: Every mirrored constant under its C macro name.
CONSTANTS = {
    "SDFC_ABI_VERSION": ABI_VERSION,
    "SDFC_MAX_WIDTH": MAX_WIDTH,
    "SDFC_DEFAULT_TILE": DEFAULT_TILE,
    "SDFC_FX_SHADOWS": FX_SHADOWS,
    "SDFC_FX_SPECULAR": FX_SPECULAR,
    "SDFC_FX_REFLECT": FX_REFLECT,
    "SDFC_FX_SOFT": FX_SOFT,
    "SDFC_FX_AMBIENT": FX_AMBIENT,
    "SDFC_FX_AO": FX_AO,
    "SDFC_FX_ALL": FX_ALL,
    "SDFC_PRECISION_F32": PRECISION_F32,
    "SDFC_PRECISION_F64": PRECISION_F64,
    "SDFC_KIND_PRIMARY": KIND_PRIMARY,
    "SDFC_KIND_SHADOW": KIND_SHADOW,
    "SDFC_KIND_REFLECTION": KIND_REFLECTION,
    "SDFC_KINDS": KINDS,
}
