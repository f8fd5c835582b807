"""What the tests of changes that may move hits within the threshold share (segment
culling of code and of table rows, over-relaxed steps): random scenes of spheres and
boxes over a floor, shadow rays towards their light, and the check that the changed
build hits what the plain one hits, but for rays that graze a surface."""
from __future__ import annotations

import numpy as np

from reference_sdf import primitive_distance

LIGHT = (3.0, 9.0, 6.0)


def scatter_text(rng, n: int, *, head=(), camera_z: float = 14, material: str = "color (0.8, 0.7, 0.6)",
                 x=(-5, 5), y=(0.2, 3), z=(-5, 3), radius=(0.2, 0.9), extent=(0.2, 0.8), extent_z=None,
                 turn_y=None) -> str:
    """A floor and n objects at random in the box x, y, z: every third a box (extents
    from ``extent``, its z ``extent_z`` if given; turned about x at random and about y by
    ``turn_y``, at random if None), the others spheres. The draws are made in one order,
    so a seed gives one scene."""
    out = list(head) + [f"material m {{ {material} }}", f"camera {{ position (0, 2, {camera_z}) fov 50 }}",
                        "light { position (%g, %g, %g) emission (900, 900, 900) }" % LIGHT,
                        "plane { normal (0, 1, 0) material m }"]
    for i in range(n):
        px, py, pz = rng.uniform(*x), rng.uniform(*y), rng.uniform(*z)
        at = f"position ({px:.3f}, {py:.3f}, {pz:.3f})"
        if i % 3 == 2:
            ex, ey = rng.uniform(*extent), rng.uniform(*extent)
            ez = rng.uniform(*extent) if extent_z is None else extent_z
            rx = rng.uniform(0, 90)
            ry = rng.uniform(0, 90) if turn_y is None else turn_y
            out.append(f"box {{ extents ({ex:.3f}, {ey:.3f}, {ez:.3f}) {at} rotation ({rx:.1f}, {ry:.1f}, 0) material m }}")
        else:
            out.append(f"sphere {{ radius {rng.uniform(*radius):.3f} {at} material m }}")
    return "\n".join(out) + "\n"


def shadow_rays(rng, n: int = 200, floor=((-6, 0.001, -6), (6, 0.001, 4)), air=((-6, 0, -6), (6, 4, 4))):
    """n rays from points just above the floor and n from points in the air, towards
    LIGHT: (origins, unit directions, distances to the light)."""
    o = np.concatenate([rng.uniform(*floor, (n, 3)), rng.uniform(*air, (n, 3))])
    d = np.array(LIGHT) - o
    tmax = np.linalg.norm(d, axis=1)
    return o, d / tmax[:, None], tmax


def aimed_rays(scene, rng, per_object: int, noise: float, n_random: int, tmax: float = 100.0):
    """Rays from the camera towards each object's centre (``per_object`` times, moved by a
    normal of scale ``noise``) and towards ``n_random`` points at random: (origins, unit
    directions, tmax per ray)."""
    cam = np.asarray(scene.camera.position)
    centres = np.array([ob.node.transform.offset for ob in scene.objects if ob.node.kind != "plane"])
    targets = np.concatenate([np.repeat(centres, per_object, 0)
                              + rng.normal(scale=noise, size=(per_object * len(centres), 3)),
                              rng.uniform([-8, -1, -8], [8, 5, 4], (n_random, 3))])
    d = targets - cam
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return np.repeat(cam[None], len(d), 0), d, np.full(len(d), tmax)


def kernel_body(text: str, name: str) -> str:
    """One kernel's code in an IR module's text: its function and the internal functions
    it calls (``sdfc ir --kernel``'s text), to check which kernels carry a change's code."""
    from sdfc.cli.cmd_ir import function_text

    body = function_text(text, name)
    assert body, f"{name} not in the module"
    return body


def nearest_surface(scene, o, d, tmax: float, samples: int = 4000) -> float:
    """The least numpy distance of any object over one ray's segment (dense samples)."""
    pts = o + np.linspace(0.0, tmax, samples)[:, None] * d
    return min(primitive_distance(obj.node, pts).min() for obj in scene.objects)


def assert_only_grazes_move(scene, plain, changed, o, d, tmax, shadow: bool, share: float,
                            along: bool = False) -> None:
    """Every ray whose hit object changed passes within 4 thresholds of a surface, at
    most ``share`` of the rays do, and where the object is the same t moved within the
    threshold (primary rays). ``along``: the change moves hits along the ray onto the
    surface (plane steps): a point the threshold above a plane seen at a grazing angle
    is far more than the threshold from the plane's hit along the ray, so then both hit
    points must lie within the threshold of their object instead."""
    moved = np.flatnonzero(changed["obj"] != plain["obj"])
    eps = scene.settings.shadow_epsilon if shadow else scene.settings.hit_epsilon
    for i in moved:
        assert nearest_surface(scene, o[i], d[i], tmax[i]) <= 4 * eps * tmax[i], i
    assert len(moved) <= share * len(o)
    both = (changed["obj"] >= 0) & (changed["obj"] == plain["obj"])
    if shadow:
        return
    if not along:
        assert np.all(np.abs(changed["t"][both] - plain["t"][both]) <= 2 * eps * plain["t"][both] + 1e-6)
        return
    for run in (plain, changed):
        for i in np.flatnonzero(both):
            p = o[i] + run["t"][i] * d[i]
            dist = primitive_distance(scene.objects[run["obj"][i]].node, p[None])[0]
            assert abs(dist) <= 2 * eps * run["t"][i] + 1e-6, (i, dist)
