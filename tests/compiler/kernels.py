"""Direct access to generated kernels from tests, through the ABI's ctypes mirrors.

``eval_kernel(scene, layout, width)`` compiles a layout's scene-distance testing kernel
(sdfc_eval: distance per point), ``march_kernel(scene, plan)`` a plan's sdfc_march and
sdfc_shadow; both return callables over numpy arrays. Points and rays are world space
here and made camera-relative on the way in, as the runtime does, in the kernels'
precision (sdfc_rays / sdfc_points, or the _f64 structs of an f64 build).
"""
from __future__ import annotations

import ctypes as C

import numpy as np
from llvmlite import ir

from sdfc.compiler import jit, layouts, pipeline
from sdfc.compiler.march import KernelConfig
from sdfc.compiler.objects import prepare_objects
from sdfc.compiler.plan import Plan
from sdfc.compiler.sources import object_source
from sdfc.runtime import abi

EVAL_LAYOUTS = ("scalar", "object", "ray")


def _f32(a):
    return np.ascontiguousarray(a, dtype=np.float32)


def _ptr(a, ty):
    return a.ctypes.data_as(C.POINTER(ty))


def _batches(precision: str):
    """(rays struct, points struct, ctypes element, numpy element) of ``precision``."""
    rays, points, real = abi.BATCHES[precision]
    return rays, points, real, (np.float64 if precision == "f64" else np.float32)


def _call(address, *structs):
    """A kernel at ``address`` on ctypes structs of either precision's layout."""
    C.CFUNCTYPE(None, *(C.c_void_p for _ in structs))(address)(*(C.addressof(s) for s in structs))


def _pad(n):
    return (n + abi.MAX_WIDTH - 1) // abi.MAX_WIDTH * abi.MAX_WIDTH + abi.MAX_WIDTH


def eval_kernel(scene, layout: str, width: int = 8, object_min: int = 5, cull: bool = True,
                target: str = "avx2", tables=None):
    """f(points (N, 3) world) -> float32 distances, from the layout's own distance code.
    ``tables``: None (inlined), or the smallest kind that goes to an object table."""
    s = scene.settings
    cam = scene.camera.position
    source = object_source(prepare_objects(scene), cam, tables=tables is not None, min_group=tables)
    cfg = KernelConfig(s.hit_epsilon, s.max_steps, s.precision, False, cull)
    module = ir.Module(name="eval")
    if layout not in EVAL_LAYOUTS:
        raise ValueError(layout)
    plan = Plan(layout=layout, width=width, object_min=object_min, precision=s.precision)
    layouts.get(layout).emitter().emit_eval_kernel(module, source, cfg, plan)
    jitted = jit.jit_compile(str(module), target, ["sdfc_eval"])
    _, points_cls, real, dtype = _batches(s.precision)

    def run(points):
        p = np.asarray(points, dtype=np.float64) - np.asarray(cam)
        n = len(p)
        cols = [np.zeros(_pad(n), dtype) for _ in range(4)]
        for i in range(3):
            cols[i][:n] = p[:, i]
        pts = points_cls()
        pts.n = n
        pts.px, pts.py, pts.pz = (_ptr(c, real) for c in cols[:3])
        pts.nx = _ptr(cols[3], real)
        _call(jitted.address("sdfc_eval"), pts)
        run.engine = jitted  # keep the engine alive while results are used
        return cols[3][:n].copy()

    run.jitted = jitted
    return run


class Marcher:
    """sdfc_march / sdfc_shadow of a compiled plan, on numpy rays."""

    def __init__(self, scene, plan):
        self.scene = scene
        self.cs = pipeline.compile_scene(scene, plan)
        self.cam = np.asarray(scene.camera.position)
        self.batches = _batches(plan.precision)

    def __call__(self, origins, dirs, t0, tmax, shadow=False):
        n = len(origins)
        o = np.asarray(origins, np.float64) - self.cam
        d = np.asarray(dirs, np.float64)
        size = _pad(n)
        rays_cls, _, real, dtype = self.batches
        f = {k: np.zeros(size, dtype) for k in abi.RAYS_GEOMETRY}
        for i, k in enumerate(("ox", "oy", "oz")):
            f[k][:n] = o[:, i]
        for i, k in enumerate(("dx", "dy", "dz")):
            f[k][:n] = d[:, i]
        f["t"][:n] = t0
        f["tmax"][:n] = tmax
        obj = np.zeros(size, np.int32)
        steps = np.zeros(size, np.int32)
        low = np.zeros(size, np.uint8)
        rays = rays_cls()
        rays.n = n
        for k, a in f.items():
            setattr(rays, k, _ptr(a, real))
        rays.obj = _ptr(obj, C.c_int32)
        rays.steps = _ptr(steps, C.c_int32)
        rays.lowlane = _ptr(low, C.c_uint8)
        stats = abi.Stats()
        address = self.cs.address("sdfc_shadow" if shadow else "sdfc_march")
        assert address, "no such kernel in this build (a shadow kernel needs a shadow-casting light)"
        _call(address, rays, stats)
        from sdfc.runtime.library import stats_dict

        return {"t": f["t"][:n].copy(), "obj": obj[:n].copy(), "steps": steps[:n].copy(),
                "low": low[:n].copy(), "stats": stats_dict(stats)}
