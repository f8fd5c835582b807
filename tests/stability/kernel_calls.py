"""Calls into one compiled scene's kernels on numpy arrays, through the ABI mirrors.

The stability tests use these to look at what a render does not show: the normal the
kernel writes at a box corner, the t and object a march returns for one chosen ray.
Inputs are world space and made camera-relative on the way in, as the runtime does.
Rays and points are handed over in the kernels' precision (sdfc_rays or sdfc_rays_f64).
"""
from __future__ import annotations

import ctypes as C

import numpy as np

from sdfc.compiler import pipeline
from sdfc.runtime import abi
from sdfc.runtime.library import stats_dict


def _padded(n: int) -> int:
    return (n + abi.MAX_WIDTH - 1) // abi.MAX_WIDTH * abi.MAX_WIDTH + abi.MAX_WIDTH


def _ptr(a, ty):
    return a.ctypes.data_as(C.POINTER(ty))


class Kernels:
    """sdfc_march, sdfc_shadow and sdfc_normal of ``scene`` compiled with ``plan``."""

    def __init__(self, scene, plan):
        self.cs = pipeline.compile_scene(scene, plan)
        self.cam = np.asarray(scene.camera.position, np.float64)
        self.rays_cls, self.points_cls, self.real = abi.BATCHES[plan.precision]
        self.dtype = np.float64 if plan.precision == "f64" else np.float32

    def normals(self, points, objects):
        """Unit normals (N, 3) the kernel writes (in its precision) at world points of the
        given object indices."""
        p = np.asarray(points, np.float64) - self.cam
        n = len(p)
        cols = {k: np.zeros(_padded(n), self.dtype) for k in ("px", "py", "pz", "nx", "ny", "nz")}
        for i, k in enumerate(("px", "py", "pz")):
            cols[k][:n] = p[:, i]
        obj = np.zeros(_padded(n), np.int32)
        obj[:n] = objects
        pts = self.points_cls()
        pts.n = n
        for k, a in cols.items():
            setattr(pts, k, _ptr(a, self.real))
        pts.obj = _ptr(obj, C.c_int32)
        C.CFUNCTYPE(None, C.c_void_p)(self.cs.address("sdfc_normal"))(C.addressof(pts))
        return np.stack([cols[k][:n] for k in ("nx", "ny", "nz")], axis=1)

    def march(self, origins, dirs, t0, tmax, shadow: bool = False):
        """{'t', 'obj', 'steps', 'stats'} of a batch of rays (world origins)."""
        o = np.asarray(origins, np.float64) - self.cam
        d = np.asarray(dirs, np.float64)
        n = len(o)
        size = _padded(n)
        f = {k: np.zeros(size, self.dtype) for k in abi.RAYS_GEOMETRY}
        for i, k in enumerate(("ox", "oy", "oz")):
            f[k][:n] = o[:, i]
        for i, k in enumerate(("dx", "dy", "dz")):
            f[k][:n] = d[:, i]
        f["t"][:n] = t0
        f["tmax"][:n] = tmax
        obj = np.full(size, -1, np.int32)
        steps = np.zeros(size, np.int32)
        low = np.zeros(size, np.uint8)
        rays = self.rays_cls()
        rays.n = n
        for k, a in f.items():
            setattr(rays, k, _ptr(a, self.real))
        rays.obj = _ptr(obj, C.c_int32)
        rays.steps = _ptr(steps, C.c_int32)
        rays.lowlane = _ptr(low, C.c_uint8)
        stats = abi.Stats()
        C.CFUNCTYPE(None, C.c_void_p, C.c_void_p)(self.cs.address("sdfc_shadow" if shadow else "sdfc_march"))(
            C.addressof(rays), C.addressof(stats))
        return {"t": f["t"][:n].copy(), "obj": obj[:n].copy(), "steps": steps[:n].copy(),
                "stats": stats_dict(stats)}
