"""Every shape's compiled distance against the numpy oracle, on ordinary and hard points.

One test body for every layout and width the code generator offers (STYLE: one test
body, every back end): each layout module provides an ``sdfc_eval`` kernel that writes
the scene distance at each point.
"""
import ctypes

import numpy as np
import pytest
from llvmlite import ir

import reference_sdf
from sdfc.compiler import jit, layouts
from sdfc.compiler.march import KernelConfig
from sdfc.compiler.plan import Plan
from sdfc.compiler.sources import object_source
from sdfc.compiler.objects import prepare_objects
from sdfc.language import parse_string
from sdfc.runtime import abi

SHAPES = {
    "sphere": "sphere { radius 1.5 position (0.5, -1, 2) material m }",
    "box": "box { extents (1, 0.5, 2) position (1, 2, 3) rotation (10, 20, 30) material m }",
    "plane": "plane { normal (0, 1, 0) position (0, -1, 0) material m }",
    "tilted_plane": "plane { normal (0.6, 0.8, 0) position (1, -1, 0) material m }",
    "torus": "torus { major 2 minor 0.4 position (0, 1, -1) rotation (90, 0, 45) material m }",
    "spindle": "torus { major 0.5 minor 0.8 material m }",
    "boxframe": "boxframe { extents (1, 1.5, 2) thickness 0.1 position (-1, 0, 2) rotation (0, 45, 0) material m }",
    "capsule": "capsule { a (-1, 0.5, 0) b (1, -0.5, 0.3) radius 0.4 position (0.5, 0, 1) rotation (20, 0, 40) material m }",
    "thin_capsule": "capsule { a (0, -2, 0) b (0, 2, 0) radius 0.001 material m }",
    "cylinder": "cylinder { radius 0.7 height 1.2 position (0, 0.5, 1) rotation (30, 0, 10) material m }",
    "cone": "cone { height 1 bottom 1.2 top 0.3 position (0.5, 0, 0) rotation (0, 0, 25) material m }",
    "cone_point": "cone { height 1.5 bottom 0 top 1 material m }",
    "roundbox": "roundbox { extents (1, 0.6, 1.4) radius 0.25 position (0, 1, 0) rotation (10, 30, 0) material m }",
    "ellipsoid": "ellipsoid { radii (1.5, 0.5, 1) position (0, 0, 1) rotation (0, 20, 0) material m }",
    "octahedron": "octahedron { size 1.3 position (1, 0, 0) rotation (0, 45, 10) material m }",
    "hexprism": "hexprism { radius 0.8 height 1.1 position (-0.5, 0, 0.5) rotation (15, 0, 0) material m }",
    "link": "link { length 0.6 major 0.7 minor 0.2 position (0, 0, 1) rotation (0, 30, 0) material m }",
    "scaled_cylinder": """group { translate (1, 0, 0) scale 0.5
        cylinder { radius 1 height 2 rotation (90, 0, 0) material m }
    }""",
    "smooth_subtract": """smooth_subtract { radius 0.3 material m
        cylinder { radius 1 height 0.5 }
        capsule { a (-2, 0, 0) b (2, 0, 0) radius 0.4 }
        sphere { radius 0.6 position (0, 0.5, 0) }
    }""",
    "smooth_intersect": """group { scale 1.5 rotate (10, 20, 0)
        smooth_intersect { radius 0.25 material m
            box { extents (1, 1, 1) }
            sphere { radius 1.3 }
        }
    }""",
    "round": """round { radius 0.2 material m
        box { extents (1, 0.5, 0.8) rotation (0, 30, 0) }
        octahedron { size 1 position (1.5, 0, 0) }
    }""",
    "onion": """onion { thickness 0.1 material m
        onion { thickness 0.05
            ellipsoid { radii (1.5, 1, 0.8) }
        }
    }""",
    "repeat_infinite": """repeat { cell (3, 0, 2.5) material m
        cylinder { radius 0.4 height 1 }
        sphere { radius 0.4 position (0.3, 1.2, 0) }
    }""",
    "repeat_finite": """repeat { cell (2, 2, 2) limit (2, 1, 0) translate (1, -1, 0.5) rotate (10, 30, 0) scale 0.8
        material m
        roundbox { extents (0.5, 0.5, 0.5) radius 0.1 rotation (0, 20, 0) }
    }""",
    "twist": """twist { rate 40 material m
        box { extents (0.6, 2, 0.3) }
        capsule { a (0.5, -1.5, 0) b (0.5, 1.5, 0) radius 0.15 }
    }""",
    "twist_placed": """twist { rate -25 translate (1, 0.5, -1) rotate (20, 0, 10) scale 1.5 material m
        hexprism { radius 0.4 height 1.5 position (0.2, 0, 0) }
    }""",
    "bend": """bend { rate 30 material m
        box { extents (1.5, 0.2, 0.3) }
    }""",
    "bend_placed": """bend { rate -20 translate (0.5, 0.5, -1) rotate (10, 40, 0) scale 1.2 material m
        capsule { a (-1, 0, 0) b (1, 0.2, 0) radius 0.2 }
        sphere { radius 0.3 position (0, 0.5, 0) }
    }""",
    "csg": """subtract { material m
        box { extents (1, 1, 1) }
        sphere { radius 1.3 }
    }""",
    "smooth": """smooth_union { radius 0.5 material m
        sphere { radius 1 position (-0.8, 0, 0) }
        sphere { radius 1 position (0.8, 0, 0) }
    }""",
    "group": """group { translate (1, 2, 3) rotate (0, 30, 0) scale 2
        torus { major 1 minor 0.25 material m }
    }""",
}

HEADER = """material m { color (1, 1, 1) }
camera { position (0.25, 0.5, 7) fov 60 }
"""


def _scene(shape: str):
    return parse_string(HEADER + SHAPES[shape] + "\n", f"{shape}.sdf")


def _points(scene, rng):
    """Random points near the shape, plus hard ones: 0, -0, huge, tiny, on the axes,
    on the surface (found by one Newton step from random points), inside."""
    pts = [rng.normal(size=(200, 3)) * 3.0,
           np.array([[0.0, 0.0, 0.0], [-0.0, -0.0, -0.0], [1e-30, -1e-30, 1e-30],
                     [1e4, 0, 0], [0, -1e4, 0], [0, 0, 1e4], [3e3, 3e3, -3e3],
                     [1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, 0, 0]])]
    near = rng.normal(size=(100, 3)) * 2.0
    d = reference_sdf.scene_distance(scene, near)
    h = 1e-6
    g = np.stack([(reference_sdf.scene_distance(scene, near + h * np.eye(3)[i]) - d) / h for i in range(3)], 1)
    surface = near - d[:, None] * g / np.maximum(np.linalg.norm(g, axis=1, keepdims=True) ** 2, 1e-12)
    pts += [surface, surface * 0.5]
    return np.concatenate(pts)


def _eval_kernel(scene, layout: str, width: int, precision: str = "f32"):
    module = ir.Module(name="eval")
    source = object_source(prepare_objects(scene), scene.camera.position)
    cfg = KernelConfig(1e-5, 100, precision)
    # object_min 1: every kind is packed, even a lone object, so the packed code is tested
    layouts.get(layout).emitter().emit_eval_kernel(module, source, cfg, Plan(layout=layout, width=width, object_min=1))
    jitted = jit.jit_compile(str(module), "avx2", ["sdfc_eval"])
    return jitted, ctypes.CFUNCTYPE(None, ctypes.c_void_p)(jitted.address("sdfc_eval"))


def _run(fn, pts_rel, precision: str = "f32"):
    """The eval kernel at camera-relative points, handed over (and read back) in the
    kernel's precision (sdfc_points, or sdfc_points_f64)."""
    n = len(pts_rel)
    cap = (n + 15) // 16 * 16
    points_cls, real = abi.BATCHES[precision][1:]
    dtype = np.float64 if precision == "f64" else np.float32
    arrs = [np.zeros(cap, dtype) for _ in range(3)]
    for i in range(3):
        arrs[i][:n] = pts_rel[:, i]
    out = np.zeros(cap, dtype)
    obj = np.zeros(cap, np.int32)
    zeros = [np.zeros(cap, dtype) for _ in range(2)]
    f32 = ctypes.POINTER(real)
    pts = points_cls(n, 0, *(a.ctypes.data_as(f32) for a in arrs),
                     obj.ctypes.data_as(ctypes.POINTER(ctypes.c_int32)), out.ctypes.data_as(f32),
                     *(z.ctypes.data_as(f32) for z in zeros))
    fn(ctypes.addressof(pts))
    return out[:n]


CASES = [(name, width) for name, layout in layouts.LAYOUTS.items() for width in layout.eval_widths]


@pytest.mark.parametrize("layout,width", CASES)
@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_distance_matches_reference(shape, layout, width):
    scene = _scene(shape)
    rng = np.random.default_rng(hash(shape) % 2**32)
    pts = _points(scene, rng)
    cam = np.array(scene.camera.position)
    want = reference_sdf.scene_distance(scene, pts)
    jitted, fn = _eval_kernel(scene, layout, width)
    got = _run(fn, (pts - cam).astype(np.float32))
    assert np.all(np.isfinite(got))
    # f32 kernels on camera-relative f32 points: error relative to the coordinates' size.
    scale = 1.0 + np.abs(pts).max(axis=1) + np.abs(want)
    err = np.abs(got.astype(np.float64) - want) / scale
    assert err.max() < 2e-6, (shape, float(err.max()), pts[err.argmax()])
    del jitted


#: The kinds and operators added after the paper's, checked in f64 kernels too.
F64_SHAPES = sorted(set(SHAPES) - {"sphere", "box", "plane", "tilted_plane", "torus", "spindle",
                                   "boxframe", "csg", "smooth", "group"})


@pytest.mark.parametrize("layout,width", CASES)
@pytest.mark.parametrize("shape", F64_SHAPES)
def test_f64_distance_matches_reference(shape, layout, width):
    """f64 kernels (f64 points in, f64 arithmetic, an f64 result): against the oracle at
    the very points the kernel saw, the error is the arithmetic's own rounding."""
    scene = _scene(shape)
    rng = np.random.default_rng(hash(shape) % 2**32)
    cam = np.array(scene.camera.position)
    rel = (_points(scene, rng) - cam).astype(np.float32)
    pts = rel.astype(np.float64) + cam
    want = reference_sdf.scene_distance(scene, pts)
    jitted, fn = _eval_kernel(scene, layout, width, "f64")
    got = _run(fn, rel.astype(np.float64), "f64")
    assert np.all(np.isfinite(got))
    err = np.abs(got - want) / (1.0 + np.abs(want))
    assert err.max() < 1.5e-7, (shape, float(err.max()), pts[err.argmax()])
    del jitted
