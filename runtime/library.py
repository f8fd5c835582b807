"""Python face of the C runtime: load ``_libsdfc``, describe a frame, render it.

The library is a plain C shared object (no CPython API) loaded with ctypes; the call
releases the GIL, so the render's threads run freely. ``FrameSpec`` holds only plain
Python values and kernel addresses (integers, e.g. from llvmlite's
``get_function_address``); ``Runtime.render`` turns it into the ``sdfc_frame`` of
``sdfc_abi.h`` and keeps every buffer the C side points at alive for the whole call.

    rt = Runtime.load()
    result = rt.render(FrameSpec(width=640, height=480, ...), threads=0)
    to_rgb8(result.rgb)          # the paper's 8-bit quantization
"""
from __future__ import annotations

import ctypes as C
import importlib.util
from dataclasses import dataclass, field
from typing import ClassVar, Dict, Optional, Sequence, Tuple

from . import abi

Vec3 = Tuple[float, float, float]

#: Every effect of the paper's model: the generic build's variant (it switches them off by
#: data). The opt-in effects (soft shadows, ambient light and its occlusion) are asked
#: for by name: their variants need the kernels and frame data that go with them.
ALL_EFFECTS = abi.FX_SHADOWS | abi.FX_SPECULAR | abi.FX_REFLECT

_STATUS = {-1: "the C runtime could not allocate its buffers", -2: "the C runtime rejected the frame"}
CANCELLED = -3  # sdfc_render_cancellable: the cancel flag was set before the last tile


class RenderCancelled(Exception):
    """The render's cancel flag was set: it stopped handing out tiles; no image."""


def grid_offsets(samples: int) -> Tuple[list, list]:
    """The paper's supersampling grid: offsets a, b in 0..samples-1, no half-pixel shift."""
    u = [float(a) for b in range(samples) for a in range(samples)]
    v = [float(b) for b in range(samples) for a in range(samples)]
    return u, v


def _pack_materials(materials):
    """The per-object material array: each distinct material packed once (a scene of
    10^5 objects has a few), the array copied from their bytes in one go."""
    import struct

    one = struct.Struct("=7f")  # abi.Material: color[3], kd, ks, ns, ao
    assert one.size == C.sizeof(abi.Material)
    packed = {}

    def pack(m):
        color, kd, ks, ns, *ao = m
        return one.pack(*(float(c) for c in color), float(kd), float(ks), float(ns), float(ao[0]) if ao else 0.0)

    parts = []
    for m in materials:
        try:
            b = packed.get(m)
        except TypeError:  # an unhashable material (lists): packed each time
            parts.append(pack(m))
            continue
        if b is None:
            b = packed[m] = pack(m)
        parts.append(b)
    if not parts:
        return (abi.Material * 1)()
    return (abi.Material * len(parts)).from_buffer_copy(b"".join(parts))


@dataclass(kw_only=True, eq=False, repr=False)  # a record: never compared or printed
class FrameSpec:
    """One render as the runtime needs it; all positions camera-relative.

    ``lights`` holds ``(position, emission, shadows[, softness])`` tuples, ``materials``
    one ``(color, kd, ks, ns[, ao])`` tuple per object index (softness and ao default to
    0). ``sample_u``/``sample_v`` default to ``grid_offsets(samples)``.
    ``march``/``shadow``/``normal`` are function addresses (``shadow`` may be 0 when no
    light casts shadows or FX_SHADOWS is off); ``soft_shadow`` and ``occlusion`` those of
    the opt-in effects' kernels, needed under FX_SOFT and FX_AO. ``precision`` is the
    kernels' ('f32' or 'f64'): it picks the runtime's instantiation (sdfc_frame.precision),
    and an f64 frame's camera model is the f64 ``camera`` and ``tan_half_fov`` as given.
    """

    width: int
    height: int
    camera: Sequence[float]  # 9 floats, camera-to-world rotation, row-major
    tan_half_fov: float
    materials: Sequence[Tuple[Vec3, float, float, float]]
    march: int
    normal: int
    shadow: int = 0
    cone: int = 0  # the cone kernel (cone-marched primary starts), 0: off
    soft_shadow: int = 0  # FX_SOFT's shadow kernel
    occlusion: int = 0  # FX_AO's occlusion kernel
    ambient: Vec3 = (0.0, 0.0, 0.0)  # FX_AMBIENT's ambient radiance
    samples: int = 2
    sample_u: Optional[Sequence[float]] = None
    sample_v: Optional[Sequence[float]] = None
    max_distance: float = 100.0
    t_start: float = 1e-5
    shadow_t_start: float = 1e-4
    background: Vec3 = (0.0, 0.0, 0.0)
    reflection_depth: int = 3
    effects: int = ALL_EFFECTS
    lights: Sequence[Tuple[Vec3, Vec3, bool]] = field(default_factory=list)
    tile: int = abi.DEFAULT_TILE
    params: Optional[Sequence[float]] = None  # the kernels' per-frame parameter block (f64)
    precision: str = "f32"  # the kernels' precision: the element type of rays and points
    # Whatever owns the code at march/shadow/normal (a compiled scene and its JIT
    # engine): kept alive as long as the spec is, so its addresses stay valid.
    owner: object = field(default=None, repr=False, compare=False)
    # (materials, their packed array) of the last render: a tuple of tuples cannot have
    # changed since, so the next render of the spec reuses the array (10^5 objects: ~75 ms)
    _packed: object = field(default=None, init=False, repr=False, compare=False)


class Pixels:
    """The render's image as the C runtime wrote it: float32 H x W x 3 in a ctypes buffer.
    ``array()`` views it as numpy (no copy); until something asks, numpy is not loaded,
    and the CLI's 8-bit path encodes and writes it without (``Runtime.encode_linear8``)."""

    __slots__ = ("buffer", "shape", "_array")

    def __init__(self, buffer, shape: Tuple[int, int, int]):
        self.buffer, self.shape, self._array = buffer, tuple(shape), None

    def array(self):
        if self._array is None:
            import numpy as np

            self._array = np.frombuffer(self.buffer, dtype=np.float32).reshape(self.shape)
        return self._array


def as_array(pixels):
    """A numpy array of ``pixels`` (a ``Pixels`` or anything numpy takes)."""
    return pixels.array() if isinstance(pixels, Pixels) else pixels


@dataclass(eq=False)  # a record: never compared
class RenderResult:
    pixels: object  # Pixels: float32 H x W x 3, unclamped linear average of the samples
    stats: dict  # the sdfc_stats counters; 'lanes' is a list of MAX_WIDTH + 1 counts
    steps: Optional[object] = None  # numpy uint32 H x W summed primary steps (collect only)
    lowlane: Optional[object] = None  # numpy bool H x W (collect only)
    # AOVs asked for, by name: depth (float32 H x W, +inf where nothing was hit),
    # normal (float32 H x W x 3), object (int32 H x W, -1 where nothing was hit)
    aov: dict = field(default_factory=dict)

    @property
    def rgb(self):
        """The image as a numpy float32 H x W x 3 array (a view of ``pixels``)."""
        return as_array(self.pixels)


def to_rgb8(rgb):
    """The paper's output quantization: trunc(clip(v, 0, 1) * 255) per channel, NaN -> 0."""
    import numpy as np

    v = np.nan_to_num(np.asarray(rgb, dtype=np.float32), nan=0.0)
    return np.trunc(np.clip(v, np.float32(0.0), np.float32(1.0)) * np.float32(255.0)).astype(np.uint8)


def _check(spec: FrameSpec) -> Tuple[list, list]:
    if spec.width <= 0 or spec.height <= 0:
        raise ValueError(f"image size must be positive, got {spec.width}x{spec.height}")
    if spec.samples <= 0:
        raise ValueError(f"samples must be positive, got {spec.samples}")
    if (spec.sample_u is None) != (spec.sample_v is None):
        raise ValueError("give both sample_u and sample_v, or neither")
    if spec.sample_u is None:
        u, v = grid_offsets(spec.samples)
    else:
        u, v = list(spec.sample_u), list(spec.sample_v)
    if not u or len(u) != len(v):
        raise ValueError(f"sample_u and sample_v must be equally long and non-empty, got {len(u)} and {len(v)}")
    if len(spec.camera) != 9:
        raise ValueError(f"camera must be 9 floats (a row-major 3x3), got {len(spec.camera)}")
    if not spec.march or not spec.normal:
        raise ValueError("march and normal kernel addresses are required")
    if spec.precision not in abi.PRECISIONS:
        raise ValueError(f"precision must be one of {', '.join(abi.PRECISIONS)}, got {spec.precision!r}")
    fx = spec.effects
    if fx & abi.FX_SOFT and not fx & abi.FX_SHADOWS:
        raise ValueError("FX_SOFT (soft shadows) needs FX_SHADOWS")
    if fx & abi.FX_AO and not fx & abi.FX_AMBIENT:
        raise ValueError("FX_AO (ambient occlusion) needs FX_AMBIENT")
    shadowing = any(bool(light[2]) for light in spec.lights)
    if fx & abi.FX_SHADOWS and shadowing and not (spec.soft_shadow if fx & abi.FX_SOFT else spec.shadow):
        raise ValueError("FX_SHADOWS with a shadow-casting light needs a shadow kernel address "
                         "(the soft-shadow kernel's under FX_SOFT)")
    if fx & abi.FX_AO and not spec.occlusion:
        raise ValueError("FX_AO needs an occlusion kernel address")
    return u, v


#: The AOV arrays of sdfc_aov_out: name -> (trailing shape, numpy dtype name, ctypes type).
AOV_ARRAYS = {
    "depth": ((), "float32", C.c_float),
    "normal": ((3,), "float32", C.c_float),
    "object": ((), "int32", C.c_int32),
}


class LoadedObject:
    """Kernels of one object file in this process's memory (``Runtime.load_object``):
    ``addresses`` by symbol; the memory is released when this is collected."""

    def __init__(self, lib, handle, addresses: Dict[str, int]):
        self._lib, self._handle, self.addresses = lib, handle, addresses

    def __del__(self):
        handle, self._handle = getattr(self, "_handle", None), None
        if handle:
            self._lib.sdfc_object_free(handle)


class ObjectLoadError(Exception):
    """The object loader refused an object file (the reason is the message)."""


class Runtime:
    """The loaded C runtime. Use ``Runtime.load()``, which loads it once per process."""

    _loaded: ClassVar[Optional["Runtime"]] = None

    def __init__(self, path: str):
        self.path = path
        self.lib = C.CDLL(path)
        for name, (restype, argtypes) in {**abi.FUNCTIONS, **abi.HOST_FUNCTIONS}.items():
            fn = getattr(self.lib, name)
            fn.restype, fn.argtypes = restype, argtypes
        version = self.lib.sdfc_abi_version()
        if version != abi.ABI_VERSION:
            raise RuntimeError(
                f"{path} implements ABI version {version}, this package expects {abi.ABI_VERSION}: rebuild it"
            )

    @classmethod
    def load(cls) -> "Runtime":
        if cls._loaded is None:
            spec = importlib.util.find_spec("sdfc.runtime._libsdfc")
            if spec is None or not spec.origin:
                raise RuntimeError(
                    "the C runtime is not built: run 'python setup.py build_ext --inplace' "
                    "or reinstall sdfc"
                )
            cls._loaded = cls(spec.origin)
        return cls._loaded

    def host_cpu(self) -> frozenset:
        """The CPU features this host has and its OS supports (abi.CPU_BITS' names)."""
        bits = self.lib.sdfc_host_cpu()
        return frozenset(name for name, bit in abi.CPU_BITS.items() if bits & bit)

    def build_tree(self, centres, radii, leaf_size: int) -> dict:
        """The compiler's bounding hierarchy over n balls (runtime/tree.c ``sdfc_build_tree``):
        numpy arrays per node in preorder (``centre`` n x 3, ``radius``, ``lo``, ``hi``,
        ``right``, ``first``, ``count``), ``items`` and ``depth``."""
        import numpy as np

        centres = np.ascontiguousarray(centres, dtype=np.float64).reshape(-1, 3)
        radii = np.ascontiguousarray(radii, dtype=np.float64)
        n = len(radii)
        if n < 1 or len(centres) != n or leaf_size < 1:
            raise ValueError(f"a hierarchy needs balls and a leaf size, got {n} radii, {len(centres)} centres, "
                             f"leaves of {leaf_size}")
        cap = 2 * n - 1
        out = {"centre": np.empty((cap, 3)), "radius": np.empty(cap), "lo": np.empty((cap, 3)),
               "hi": np.empty((cap, 3)), "right": np.empty(cap, dtype=np.int64), "first": np.empty(cap, dtype=np.int64),
               "count": np.empty(cap, dtype=np.int64), "items": np.empty(n, dtype=np.int64)}
        depth = C.c_int64(0)
        ptr = lambda a, t: a.ctypes.data_as(C.POINTER(t))  # noqa: E731
        nodes = self.lib.sdfc_build_tree(
            n, ptr(centres, C.c_double), ptr(radii, C.c_double), leaf_size, cap,
            *(ptr(out[k], C.c_double) for k in ("centre", "radius", "lo", "hi")),
            *(ptr(out[k], C.c_int64) for k in ("right", "first", "count", "items")), C.byref(depth))
        if nodes < 0:
            raise MemoryError(f"the hierarchy build of {n} objects could not allocate its scratch")
        tree = {k: v[:nodes] for k, v in out.items() if k != "items"}
        tree["items"], tree["depth"] = out["items"][:n], depth.value
        return tree

    def load_object(self, code: bytes, names: Sequence[str]) -> LoadedObject:
        """An object file of the compiler's, loaded and relocated by runtime/host.c: the
        addresses of ``names`` (0 for a name it does not define)."""
        n = len(names)
        c_names = (C.c_char_p * max(1, n))(*[name.encode() for name in names])
        addresses = (C.c_uint64 * max(1, n))()
        handle = C.c_void_p()
        error = C.create_string_buffer(256)
        status = self.lib.sdfc_object_load(code, len(code), c_names, n, addresses, C.byref(handle),
                                           error, len(error))
        if status != 0:
            raise ObjectLoadError(error.value.decode(errors="replace") or "the object did not load")
        return LoadedObject(self.lib, handle.value, {name: int(addresses[i]) for i, name in enumerate(names)})

    def encode_linear8(self, pixels: Pixels, scale: float = 1.0) -> Tuple[bytearray, int, int]:
        """The paper's 8-bit codes of ``pixels`` (times ``scale``: 2^exposure), H x W x 3
        bytes, with the counts of black pixels and of pixels with a clipped channel."""
        h, w, _ = pixels.shape
        codes = bytearray(h * w * 3)
        counts = (C.c_uint64 * 2)()
        self.lib.sdfc_encode_linear8(C.cast(pixels.buffer, C.POINTER(C.c_float)), h * w, float(scale),
                                     (C.c_uint8 * len(codes)).from_buffer(codes), counts)
        return codes, int(counts[0]), int(counts[1])

    def render(self, spec: FrameSpec, threads: int = 0, collect: bool = False,
               progress=None, aov: Sequence[str] = (),
               region: Optional[Tuple[int, int, int, int]] = None, cancel=None) -> RenderResult:
        """Renders one frame; threads <= 0 uses every online core. ``progress`` is an
        optional ``(C.c_int32 * 2)`` the runtime fills with (tiles done, tile count)
        while it renders; read it from another thread (the call releases the GIL).
        ``aov`` names primary-hit outputs to fill (depth, normal, object).
        ``region`` ``(x0, y0, w, h)``: only those pixels of the frame; every output
        (image, counts, AOVs) is then h x w and equals that part of the whole frame's,
        bit for bit. ``cancel``: an optional ``(C.c_int32 * 1)``; set ``cancel[0] = 1``
        from another thread and the runtime hands out no more tiles and this raises
        RenderCancelled. Every render goes through ``sdfc_render_region_cancellable``."""
        u, v = _check(spec)
        x0, y0, rw, rh = region if region is not None else (0, 0, spec.width, spec.height)
        if not (0 <= x0 and 0 <= y0 and rw > 0 and rh > 0 and x0 + rw <= spec.width
                and y0 + rh <= spec.height):
            raise ValueError(f"region {tuple(region)} (x0, y0, w, h) is not inside the "
                             f"{spec.width}x{spec.height} frame")
        sample_u = (C.c_float * len(u))(*u)
        sample_v = (C.c_float * len(v))(*v)
        lights = (abi.Light * max(1, len(spec.lights)))()
        for slot, (pos, emission, shadows, *soft) in zip(lights, spec.lights):
            slot.position[:] = [float(c) for c in pos]
            slot.emission[:] = [float(c) for c in emission]
            slot.shadows = 1 if shadows else 0
            slot.softness = float(soft[0]) if soft else 0.0
        packed = spec._packed
        if packed is not None and packed[0] is spec.materials:
            materials = packed[1]
        else:
            materials = _pack_materials(spec.materials)
            if isinstance(spec.materials, tuple):
                spec._packed = (spec.materials, materials)

        frame = abi.Frame()
        frame.width, frame.height = spec.width, spec.height
        frame.samples, frame.n_samples = spec.samples, len(u)
        frame.sample_u = C.cast(sample_u, C.POINTER(C.c_float))
        frame.sample_v = C.cast(sample_v, C.POINTER(C.c_float))
        frame.camera[:] = [float(c) for c in spec.camera]
        frame.tan_half_fov = spec.tan_half_fov
        frame.precision = abi.PRECISIONS[spec.precision]
        frame.camera_f64[:] = [float(c) for c in spec.camera]
        frame.tan_half_fov_f64 = spec.tan_half_fov
        frame.max_distance = spec.max_distance
        frame.t_start = spec.t_start
        frame.shadow_t_start = spec.shadow_t_start
        frame.background[:] = [float(c) for c in spec.background]
        frame.reflection_depth = spec.reflection_depth
        frame.effects = spec.effects
        frame.n_lights, frame.n_objects = len(spec.lights), len(spec.materials)
        frame.lights = C.cast(lights, C.POINTER(abi.Light))
        frame.materials = C.cast(materials, C.POINTER(abi.Material))
        frame.march, frame.shadow, frame.normal = spec.march, spec.shadow or None, spec.normal
        frame.cone = spec.cone or None
        frame.soft_shadow = spec.soft_shadow or None
        frame.occlusion = spec.occlusion or None
        frame.ambient[:] = [float(c) for c in spec.ambient]
        frame.tile = spec.tile
        frame.collect = 1 if collect else 0
        frame.progress = C.cast(progress, C.POINTER(C.c_int32)) if progress is not None else None
        block = None
        if spec.params is not None:
            block = (C.c_double * max(1, len(spec.params)))(*[float(x) for x in spec.params])
            frame.params = C.cast(block, C.POINTER(C.c_double))

        rgb = (C.c_float * (rh * rw * 3))()
        stats = abi.Stats()
        steps = lowlane = None
        if collect or aov:
            import numpy as np
        if collect:
            steps = np.zeros((rh, rw), dtype=np.uint32)
            lowlane = np.zeros((rh, rw), dtype=np.uint8)
        args = (
            C.byref(frame), int(x0), int(y0), int(rw), int(rh), int(threads),
            C.cast(rgb, C.POINTER(C.c_float)), C.byref(stats),
            steps.ctypes.data_as(C.POINTER(C.c_uint32)) if collect else None,
            lowlane.ctypes.data_as(C.POINTER(C.c_uint8)) if collect else None,
        )
        aovs = {}
        unknown = set(aov) - set(AOV_ARRAYS)
        if unknown:
            raise ValueError(f"unknown AOV {sorted(unknown)}; the runtime fills {', '.join(AOV_ARRAYS)}")
        out = None
        if aov:
            out = abi.AovOut()
            for name in aov:
                shape, dtype, ctype = AOV_ARRAYS[name]
                aovs[name] = np.zeros((rh, rw) + shape, dtype=dtype)
                setattr(out, name, aovs[name].ctypes.data_as(C.POINTER(ctype)))
        status = self.lib.sdfc_render_region_cancellable(
            *args, C.byref(out) if out is not None else None,
            C.cast(cancel, C.POINTER(C.c_int32)) if cancel is not None else None)
        if status == CANCELLED:
            raise RenderCancelled("render cancelled")
        if status == -1:
            raise MemoryError(_STATUS[-1])
        if status != 0:
            raise ValueError(_STATUS.get(status, f"the C runtime failed with status {status}"))
        return RenderResult(
            pixels=Pixels(rgb, (rh, rw, 3)),
            stats=stats_dict(stats),
            steps=steps,
            lowlane=lowlane.astype(bool) if collect else None,
            aov=aovs,
        )


def stats_dict(stats: abi.Stats) -> dict:
    """The counters of an ``abi.Stats`` as plain ints; arrays (``lanes``, ``kind_*``) as lists."""
    out = {}
    for name, _ in abi.Stats._fields_:
        value = getattr(stats, name)
        out[name] = int(value) if isinstance(value, int) else [int(x) for x in value]
    return out
