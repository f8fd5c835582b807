"""Every layout against the numpy oracle and against each other (STYLE: one test body,
every back end).

Distances: each layout's own distance code (ray packets, object packs, scalar) on a
scene with many objects of every kind, so packs, padding, culling and one-at-a-time
objects are all exercised, at every width the layout offers. Marches: the four layouts'
sdfc_march and sdfc_shadow on the same rays give the same hit, t and step count.
Images: the four layouts render every paper scene alike (within 1/255 on 99.9% of pixels).
"""
import numpy as np
import pytest

import reference_sdf
from paths import seed_scene
from kernels import Marcher, eval_kernel
from sdfc.compiler import decider
from sdfc.compiler.layouts import NAMES as LAYOUTS
from sdfc.language import load, parse_string

# Width per layout: object packs and ray packets at 4, 8 and 16 lanes; scalar at 1.
WIDTHS = [("scalar", 1), ("object", 4), ("object", 8), ("object", 16), ("ray", 4), ("ray", 8), ("ray", 16)]


def crowd_text(seed: int = 7) -> str:
    """A scene with packs of every kind: 13 spheres, 9 boxes (some rotated, one scaled),
    6 tori, 5 frames, 5 planes, and CSG objects that are never packed."""
    rng = np.random.default_rng(seed)
    out = ["material m { color (1, 1, 1) }", "camera { position (0.5, 3, 14) fov 60 }",
           "light { position (2, 12, 6) emission (5000, 5000, 5000) }"]

    def pos():
        x, y, z = rng.uniform(-6, 6), rng.uniform(0, 4), rng.uniform(-6, 3)
        return f"({x:.3f}, {y:.3f}, {z:.3f})"

    def rot():
        return "({:.1f}, {:.1f}, {:.1f})".format(*rng.uniform(-90, 90, 3))

    for _ in range(13):
        out.append(f"sphere {{ radius {rng.uniform(0.2, 1):.3f} position {pos()} material m }}")
    for i in range(9):
        r = f" rotation {rot()}" if i % 2 else ""
        out.append(f"box {{ extents ({rng.uniform(0.2, 1):.3f}, {rng.uniform(0.2, 1):.3f}, "
                   f"{rng.uniform(0.2, 1):.3f}) position {pos()}{r} material m }}")
    out.append(f"group {{ translate {pos()} scale 1.5 box {{ extents (0.3, 0.4, 0.5) material m }} }}")
    for i in range(6):
        r = f" rotation {rot()}" if i % 3 else ""
        out.append(f"torus {{ major {rng.uniform(0.5, 1):.3f} minor {rng.uniform(0.1, 0.3):.3f} "
                   f"position {pos()}{r} material m }}")
    for _ in range(5):
        out.append(f"boxframe {{ extents (0.6, 0.8, 0.5) thickness 0.08 position {pos()} rotation {rot()} material m }}")
    # five planes: a floor, walls and slopes with the camera and the objects outside them
    for n, at in [("(0, 1, 0)", "(0, -2, 0)"), ("(0.6, 0.8, 0)", "(0, -3, 0)"), ("(0, 0, 1)", "(0, 0, -9)"),
                  ("(-1, 0, 0)", "(9, 0, 0)"), ("(0, 0.8, 0.6)", "(0, -3, -8)")]:
        out.append(f"plane {{ normal {n} position {at} material m }}")
    out.append("subtract { material m box { extents (1, 1, 1) position (4, 5, 0) } sphere { radius 1.3 position (4, 5, 0) } }")
    out.append("smooth_union { radius 0.5 material m sphere { radius 1 position (-4, 5, 0) } "
               "sphere { radius 1 position (-3, 5, 0) } }")
    return "\n".join(out) + "\n"


@pytest.fixture(scope="module")
def crowd():
    return parse_string(crowd_text(), "crowd.sdf")


def hard_points(scene, rng):
    """Random points, 0, -0, tiny, large, axes, points on the surface (a Newton step from
    random points) and inside (halfway from those towards a centre)."""
    cam = np.array(scene.camera.position)
    pts = [rng.normal(size=(300, 3)) * 5.0 + [0, 2, -2],
           np.array([[0.0, 0.0, 0.0], [-0.0, -0.0, -0.0], [1e-30, -1e-30, 1e-30], [1e4, 0, 0],
                     [0, -1e4, 0], [0, 0, 1e4], [3e3, 3e3, -3e3], [1, 0, 0], [0, 1, 0], [0, 0, 1]]),
           cam[None, :]]
    near = rng.normal(size=(200, 3)) * 4.0 + [0, 2, -2]
    d = reference_sdf.scene_distance(scene, near)
    h = 1e-6
    g = np.stack([(reference_sdf.scene_distance(scene, near + h * np.eye(3)[i]) - d) / h for i in range(3)], 1)
    surface = near - d[:, None] * g / np.maximum(np.linalg.norm(g, axis=1, keepdims=True) ** 2, 1e-12)
    centres = np.array([o.node.transform.offset if hasattr(o.node, "transform") else (0, 0, 0)
                        for o in scene.objects])
    inside = (surface + centres[rng.integers(0, len(centres), len(surface))]) * 0.5
    return np.concatenate(pts + [surface, inside])


# object_min 6: frames and planes (5 each) stay one at a time beside the packed kinds
CASES = [(lay, w, 5) for lay, w in WIDTHS] + [("object", w, 6) for w in (4, 8, 16)]


@pytest.mark.parametrize("layout,width,object_min", CASES)
def test_layout_distance_matches_reference(crowd, layout, width, object_min):
    rng = np.random.default_rng(width * 31 + object_min)
    pts = hard_points(crowd, rng)
    want = reference_sdf.scene_distance(crowd, pts)
    got = eval_kernel(crowd, layout, width, object_min=object_min,
                      target="avx512" if width == 16 and _has_avx512() else "avx2")(pts)
    assert np.all(np.isfinite(got))
    scale = 1.0 + np.abs(pts - np.array(crowd.camera.position)).max(axis=1) + np.abs(want)
    err = np.abs(got.astype(np.float64) - want) / scale
    assert err.max() < 2e-6, (layout, width, float(err.max()), pts[err.argmax()])


def test_culling_keeps_distances_exact(crowd):
    """Culled and unculled kernels agree bit for bit in every layout."""
    pts = hard_points(crowd, np.random.default_rng(3))
    for layout, width in [("scalar", 1), ("object", 8), ("ray", 8)]:
        a = eval_kernel(crowd, layout, width, cull=True)(pts)
        b = eval_kernel(crowd, layout, width, cull=False)(pts)
        assert np.array_equal(a, b), layout


def _has_avx512() -> bool:
    from sdfc.compiler import jit

    return jit.host_has("avx512")


def _rays(scene, n, rng):
    cam = np.array(scene.camera.position)
    o = np.repeat(cam[None, :], n, axis=0)
    o[n // 2:] += rng.normal(size=(n - n // 2, 3))  # some rays start away from the camera
    d = rng.normal(size=(n, 3)) * [0.4, 0.3, 1.0] + [0, -0.15, -1]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d[5] = np.nan  # a NaN direction ends as a miss in every layout
    return o, d


@pytest.mark.parametrize("shadow", [False, True])
def test_layouts_march_alike(crowd, shadow):
    rng = np.random.default_rng(11)
    o, d = _rays(crowd, 1003, rng)  # not a multiple of any packet width
    t0, tmax = (1e-4, 30.0) if shadow else (1e-5, 100.0)
    got = {}
    for layout in LAYOUTS:
        plan = decider.plan_layout(crowd, layout=layout).with_(stats=True)
        got[layout] = Marcher(crowd, plan)(o, d, t0, tmax, shadow=shadow)
    ref = got["ray"]
    assert ref["obj"][5] == -1
    assert 0.3 < (ref["obj"] >= 0).mean() < 0.999  # the rays hit things, and miss some
    assert ref["steps"].mean() > 5
    for layout, r in got.items():
        same_obj = np.mean(r["obj"] == ref["obj"])
        same_steps = np.mean(r["steps"] == ref["steps"])
        assert same_obj >= 0.999 and same_steps >= 0.999, (layout, same_obj, same_steps)
        if not shadow:
            ok = r["obj"] >= 0
            assert np.allclose(r["t"][ok], ref["t"][ok], rtol=1e-5, atol=1e-6), layout
        assert r["stats"]["steps"] == r["steps"].sum(), layout
        assert r["stats"]["exhausted"] == 0, layout


def test_mixed_continues_where_the_packet_stopped(crowd):
    """Every hand-over threshold gives the same rays: same hit, same t, same steps."""
    o, d = _rays(crowd, 256, np.random.default_rng(5))
    runs = [Marcher(crowd, decider.plan_layout(crowd, layout="mixed").with_(mixed_threshold=k, stats=True))(
        o, d, 1e-5, 100.0) for k in (0, 2, 8)]
    finite = np.isfinite(d[:, 0])  # a NaN ray misses everywhere, its t is not defined
    for r in runs[1:]:
        assert np.array_equal(r["obj"], runs[0]["obj"])
        assert np.array_equal(r["steps"], runs[0]["steps"])
        assert np.array_equal(r["t"][finite], runs[0]["t"][finite])
    # threshold 8: every ray is handed over at once; it sat in a low packet
    assert runs[-1]["low"][finite].all()
    assert sum(runs[-1]["stats"]["lanes"]) == 0


def test_step_cap_exhausts_alike():
    small = parse_string(_few_objects(), "few.sdf")
    o, d = _rays(small, 64, np.random.default_rng(9))
    capped = small.with_settings(max_steps=3)
    got = {lay: Marcher(capped, decider.plan_layout(capped, layout=lay).with_(stats=True))(o, d, 1e-5, 100.0)
           for lay in LAYOUTS}
    for layout, r in got.items():
        assert r["steps"].max() == 3
        assert r["stats"]["exhausted"] == got["ray"]["stats"]["exhausted"] > 0, layout
        assert np.array_equal(r["obj"], got["ray"]["obj"]), layout


def _few_objects() -> str:
    """Six spheres (one pack), two boxes and a floor: small enough to compile quickly."""
    spheres = "".join(f"sphere {{ radius 0.6 position ({x}, 1, -2) material m }}\n" for x in range(-3, 3))
    return ("material m { color (1, 1, 1) }\ncamera { position (0.5, 3, 14) fov 60 }\n" + spheres
            + "box { extents (1, 0.5, 0.5) position (0, 3, -4) material m }\n"
            + "box { extents (0.5, 0.5, 0.5) position (3, 0.5, 1) rotation (0, 30, 0) material m }\n"
            + "plane { normal (0, 1, 0) material m }\n")


PAPER_SCENES = ["easy_scene", "example_scene0", "massive_scene_no_reflections", "room_scene",
                "sphere_scene", "vec_box_scene", "vec_spheres_scene", "massive_scene",
                "easy_scene_no_reflections", "example_scene0_no_reflections", "room_scene_no_reflections",
                "sphere_scene_no_reflections", "vec_box_scene_no_reflections", "vec_spheres_scene_no_reflections"]


@pytest.mark.parametrize("name", PAPER_SCENES)
def test_layouts_render_alike(name):
    from sdfc import api
    from sdfc.runtime.library import to_rgb8

    scene = load(str(seed_scene(name)), width=80, height=60)
    imgs = {lay: to_rgb8(api.render_scene(scene, mode=lay).rgb) for lay in LAYOUTS}
    for lay, img in imgs.items():
        off = np.abs(img.astype(int) - imgs["ray"]).max(axis=2) > 1
        assert off.mean() <= 0.001, (name, lay, int(off.sum()))
