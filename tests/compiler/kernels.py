"""Direct access to generated kernels from tests, through the ABI's ctypes mirrors.

``eval_kernel(scene, layout, width)`` compiles a layout's scene-distance testing kernel
(sdfc_eval: distance per point), ``march_kernel(scene, plan)`` a plan's sdfc_march and
sdfc_shadow; both return callables over numpy arrays. Points and rays are world space
here and made camera-relative on the way in, as the runtime does.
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
    fn = abi.NORMAL_FN(jitted.address("sdfc_eval"))

    def run(points):
        p = np.asarray(points, dtype=np.float64) - np.asarray(cam)
        n = len(p)
        cols = [np.zeros(_pad(n), np.float32) for _ in range(4)]
        for i in range(3):
            cols[i][:n] = p[:, i]
        pts = abi.Points()
        pts.n = n
        pts.px, pts.py, pts.pz = (_ptr(c, C.c_float) for c in cols[:3])
        pts.nx = _ptr(cols[3], C.c_float)
        fn(C.byref(pts))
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

    def __call__(self, origins, dirs, t0, tmax, shadow=False):
        n = len(origins)
        o = np.asarray(origins, np.float64) - self.cam
        d = np.asarray(dirs, np.float64)
        size = _pad(n)
        f = {k: np.zeros(size, np.float32) for k in ("ox", "oy", "oz", "dx", "dy", "dz", "t", "tmax")}
        for i, k in enumerate(("ox", "oy", "oz")):
            f[k][:n] = o[:, i]
        for i, k in enumerate(("dx", "dy", "dz")):
            f[k][:n] = d[:, i]
        f["t"][:n] = t0
        f["tmax"][:n] = tmax
        obj = np.zeros(size, np.int32)
        steps = np.zeros(size, np.int32)
        low = np.zeros(size, np.uint8)
        rays = abi.Rays()
        rays.n = n
        for k, a in f.items():
            setattr(rays, k, _ptr(a, C.c_float))
        rays.obj = _ptr(obj, C.c_int32)
        rays.steps = _ptr(steps, C.c_int32)
        rays.lowlane = _ptr(low, C.c_uint8)
        stats = abi.Stats()
        address = self.cs.address("sdfc_shadow" if shadow else "sdfc_march")
        assert address, "no such kernel in this build (a shadow kernel needs a shadow-casting light)"
        fn = abi.MARCH_FN(address)
        fn(C.byref(rays), C.byref(stats))
        from sdfc.runtime.library import stats_dict

        return {"t": f["t"][:n].copy(), "obj": obj[:n].copy(), "steps": steps[:n].copy(),
                "low": low[:n].copy(), "stats": stats_dict(stats)}
