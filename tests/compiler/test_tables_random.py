"""Randomized scenes: object tables (compiler/tables.py) give the inlined code's
distances, marches, hits and images bit for bit (up to the sign of a zero).

Hypothesis writes scenes in the ``.sdf`` language: 8-60 objects, spheres, boxes, frames
and tori (unrotated, turned by exact 0/90/180/270 degree angles or by any angle, some
in scaled and turned groups), planes, CSG objects (some a copy of a table row, so a
surface is both a row and code), clusters at the origin or 1e3-1e5 away, outliers
that far from the cluster, tiny (1e-3) shapes, shapes sharing a centre or copied, a
camera near or 1e3-1e5 away. Each scene is compiled inlined and from tables, with
every kind tabled (minimum kind size 1) or only the kinds of at least TABLE_MIN.

The drawn value is the scene's text, so a failure prints a reproducer.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, note, settings
from hypothesis import strategies as st

import reference_sdf
from kernels import Marcher, eval_kernel
from sdfc.compiler import decider, jit, tables
from sdfc.compiler.bounds import node_ball
from sdfc.compiler.tables import SceneTables as scene_tables
from sdfc.compiler.layouts import NAMES as LAYOUTS
from sdfc.compiler.objects import prepare_objects
from sdfc.language import parse_string
from sdfc.language.model import Primitive
from test_layouts import hard_points

AVX512 = jit.host_has("avx512")
KINDS = ("sphere", "box", "boxframe", "torus")
EVAL_CASES = [("scalar", 1), ("object", 4), ("object", 8), ("object", 16), ("ray", 4), ("ray", 8), ("ray", 16)]
EXACT_ANGLES = (0.0, 90.0, 180.0, -90.0, 270.0, -180.0)
SLOW = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def target_for(width: int) -> str:
    return "avx512" if width == 16 and AVX512 else "avx2"


# -- scenes ------------------------------------------------------------------------------

def _num(x: float) -> str:
    """A float as the language reads it back exactly (1e+16 -> 1e16)."""
    x = float(x)
    return "0" if x == 0 else repr(x).replace("e+", "e")


def _vec(v) -> str:
    return "(" + ", ".join(_num(c) for c in v) + ")"


def _unit(rng, up: float = 0.0):
    v = rng.normal(size=3)
    v[1] = abs(v[1]) + up
    return v / np.linalg.norm(v)


@st.composite
def scene_texts(draw, min_objects: int = 8, max_objects: int = 60):
    """A random scene as ``.sdf`` text. Structure (counts, which edge cases) is drawn by
    hypothesis, the numbers from a drawn seed."""
    counts = {k: draw(st.integers(0, 12), label=f"n_{k}") for k in KINDS}
    big = draw(st.sampled_from(KINDS), label="big kind")
    # exactly TABLE_MIN and one short of it are the boundary of the default tables
    counts[big] = draw(st.sampled_from([tables.TABLE_MIN - 1, tables.TABLE_MIN, tables.TABLE_MIN,
                                        tables.TABLE_MIN + 1, 16, 30]), label="n_big")
    n_planes = draw(st.integers(0, 3), label="planes")
    n_csg = draw(st.integers(0, 4), label="csg")
    far_cluster = draw(st.booleans(), label="cluster far from the origin")
    far_camera = draw(st.booleans(), label="camera far away")
    rotations = draw(st.sampled_from(["none", "exact", "any", "mixed"]), label="rotations")
    groups = draw(st.sampled_from(["none", "some", "many"]), label="scaled groups")
    tiny = draw(st.booleans(), label="tiny shapes")
    outliers = draw(st.booleans(), label="outliers")
    shared = draw(st.booleans(), label="shared centres and copies")
    spread = draw(st.sampled_from([2.0, 6.0, 25.0]), label="spread")
    seed = draw(st.integers(0, 2 ** 32 - 1), label="seed")
    rng = np.random.default_rng(seed)

    total = sum(counts.values()) + n_planes + n_csg
    while total > max_objects:  # trim the largest kinds but keep the drawn boundary kind
        k = max((k for k in KINDS if k != big), key=lambda k: counts[k])
        cut = min(counts[k], total - max_objects)
        if cut == 0:
            counts[big] -= total - max_objects
            break
        counts[k] -= cut
        total -= cut
    total = sum(counts.values()) + n_planes + n_csg
    if total < min_objects:
        counts["sphere"] += min_objects - total

    centre = np.zeros(3) if not far_cluster else _unit(rng) * 10 ** rng.uniform(3, 5)
    cam_dir = _unit(rng, up=0.3)
    dist = spread * 3 + 5 if not far_camera else 10 ** rng.uniform(3, 5)
    camera = centre + cam_dir * dist
    fov = min(90.0, max(1e-3, 2 * math.degrees(math.atan(spread * 1.5 / dist))))
    light = centre + _unit(rng, up=0.5) * (spread * 3 + 10)
    out = [
        "material m { color (0.8, 0.7, 0.6)  reflection 0.2  shininess 20 }",
        "material n { color (0.2, 0.5, 0.9) }",
        f"camera {{ position {_vec(camera)}  look_at {_vec(centre)}  fov {_num(fov)} }}",
        f"light {{ position {_vec(light)}  emission (50000, 50000, 50000) }}",
        f"render {{ max_distance {_num(4 * dist + 4 * spread + 1e3)} }}",
    ]
    placed = []  # world centres so far (shared centres reuse them)

    def rotation():
        style = rotations if rotations != "mixed" else rng.choice(["none", "exact", "any"])
        if style == "none":
            return None
        if style == "exact":
            return tuple(float(rng.choice(EXACT_ANGLES)) for _ in range(3))
        r = rng.uniform(-180, 180, 3)
        r[rng.random(3) < 0.3] = 0.0  # some axes unturned
        return tuple(r)

    def position():
        if shared and placed and rng.random() < 0.25:
            return placed[rng.integers(len(placed))]
        if outliers and rng.random() < 0.1:
            return _unit(rng) * 10 ** rng.uniform(3, 5) * rng.choice([-1, 1])
        return centre + rng.uniform(-spread, spread, 3)

    def body(kind, size):
        if kind == "sphere":
            return f"radius {_num(size)}"
        if kind == "torus":
            minor = size * (rng.uniform(0.1, 0.6) if rng.random() < 0.9 else rng.uniform(1.0, 1.5))
            return f"major {_num(size)}  minor {_num(minor)}"
        ext = size * rng.uniform(0.3, 1.0, 3)
        if kind == "box":
            return f"extents {_vec(ext)}"
        return f"extents {_vec(ext)}  thickness {_num(ext.min() * rng.uniform(0.05, 0.6))}"

    def shape(kind, size, pos, rot, mat="m"):
        r = f"  rotation {_vec(rot)}" if rot is not None and kind != "sphere" else ""
        return f"{kind} {{ {body(kind, size)}  position {_vec(pos)}{r}  material {mat} }}"

    copies = []  # shapes a later CSG object or copy repeats
    group_p = {"none": 0.0, "some": 0.15, "many": 0.5}[groups]
    for kind in KINDS:
        for _ in range(counts[kind]):
            size = rng.uniform(0.2, 1.5)
            if tiny and rng.random() < 0.25:
                size *= 1e-3
            pos = position()
            placed.append(pos)
            if shared and copies and rng.random() < 0.1:
                line = copies[rng.integers(len(copies))]
                if line.startswith(kind):
                    out.append(line)  # an exact copy: coincident rows of one table
                    continue
            if rng.random() < group_p:
                scale = float(rng.choice([0.25, 0.5, 1.0, 1.5, 2.0, 3.0] + ([1e-3] if tiny else [])))
                grot = rotation()
                turn = f"  rotate {_vec(grot)}" if grot is not None else ""
                inner = shape(kind, size, rng.uniform(-1, 1, 3) if rng.random() < 0.5 else (0.0, 0.0, 0.0),
                              rotation())
                line = f"group {{ translate {_vec(pos)}  scale {_num(scale)}{turn}  {inner} }}"
            else:
                line = shape(kind, size, pos, rotation(), rng.choice(["m", "n"]))
            copies.append(line)
            out.append(line)

    for i in range(n_planes):
        nrm = np.array([0.0, 1.0, 0.0]) if i == 0 else cam_dir + rng.normal(size=3) * 0.4
        nrm /= np.linalg.norm(nrm)
        at = centre - nrm * (spread * 1.5 + 2)
        out.append(f"plane {{ normal {_vec(nrm)}  position {_vec(at)}  material m }}")

    for _ in range(n_csg):
        c = centre + rng.uniform(-spread, spread, 3)
        s = rng.uniform(0.4, 1.5)
        op = rng.choice(["union", "subtract", "smooth_union", "intersect", "twin"])
        if op == "twin" and copies:  # a table row's surface, again as code (a later key)
            out.append(f"union {{ material m  {copies[rng.integers(len(copies))]} }}")
            continue
        if op == "twin":
            op = "union"
        a = shape("box", s, c, rotation()).replace("  material m", "")
        b = shape("sphere", s * 1.2, c + rng.uniform(-0.3, 0.3, 3) * s, None).replace("  material m", "")
        t = shape("torus", s, c + (0, s, 0), rotation()).replace("  material m", "")
        extra = f"  radius {_num(s * 0.4)}" if op == "smooth_union" else ""
        kids = f"{a}  {b}" if op != "union" else f"{a}  group {{ translate (0, 0, 0)  {t} {b} }}"
        out.append(f"{op} {{ material m{extra}  {kids} }}")
    return "\n".join(out) + "\n"


def parse(text: str):
    note(text)
    return parse_string(text, "random.sdf")


def kind_counts(scene):
    counts = {}
    for o in prepare_objects(scene):
        if o.kind in KINDS and isinstance(o.node, Primitive):
            counts[o.kind] = counts.get(o.kind, 0) + 1
    return counts


def has_default_tables(scene) -> bool:
    return any(n >= tables.TABLE_MIN for n in kind_counts(scene).values())


# -- points and rays ---------------------------------------------------------------------

def _balls(scene):
    cam = (0.0, 0.0, 0.0)
    out = [node_ball(o.node, cam) for o in scene.objects]
    return [(np.array(b[0]), b[1]) for b in out if b is not None]


def scene_points(scene, rng):
    """hard_points (the origin's neighbourhood, 0, -0, far points, the camera) and the
    scene's own: every ball's centre, its axis points, points around it, on the surface
    (two Newton steps on the numpy oracle) and halfway inside."""
    balls = _balls(scene)
    cs = np.array([c for c, _ in balls])
    rs = np.array([r for _, r in balls])
    pick = rng.integers(0, len(balls), 400)
    around = cs[pick] + rng.normal(size=(400, 3)) * rs[pick, None] * rng.uniform(0.3, 2.0, (400, 1))
    axes = (cs[:, None, :] + rs[:, None, None] * np.concatenate([np.eye(3), -np.eye(3)])[None]).reshape(-1, 3)
    near = around[:250].copy()
    for _ in range(2):
        d = reference_sdf.scene_distance(scene, near)
        h = 1e-7 * (1.0 + np.abs(near).max(axis=1, keepdims=True))
        g = np.stack([(reference_sdf.scene_distance(scene, near + h * np.eye(3)[i]) - d) / h[:, 0]
                      for i in range(3)], 1)
        step = d[:, None] * g / np.maximum(np.linalg.norm(g, axis=1, keepdims=True) ** 2, 1e-12)
        near = np.where(np.isfinite(step), near - step, near)
    inside = (near + cs[pick[:250]]) * 0.5
    # lines between centres and out of them: where two objects are about as near, so a
    # cull that skipped a ball a little too eagerly would keep the wrong minimum
    s = np.linspace(0.0, 1.0, 41)[None, :, None]
    a, b = cs[rng.integers(0, len(cs), 50)], cs[rng.integers(0, len(cs), 50)]
    out = cs[rng.integers(0, len(cs), 50)]
    ray = rng.normal(size=(50, 3)) * 3 * rs[rng.integers(0, len(cs), 50), None]
    lines = np.concatenate([(a[:, None] + (b - a)[:, None] * s).reshape(-1, 3),
                            (out[:, None] + ray[:, None] * s).reshape(-1, 3)])
    pts = np.concatenate([hard_points(scene, rng), cs, axes, around, near, inside, lines])
    return pts[np.all(np.isfinite(pts), axis=1)]


def march_rays(scene, rng, n: int = 301):
    """From the camera (and points near it) towards the objects: mostly at a ball's
    centre, some jittered over it, some anywhere; one NaN direction (a miss)."""
    balls = _balls(scene)
    cam = np.array(scene.camera.position)
    cs = np.array([c for c, _ in balls])
    rs = np.array([r for _, r in balls])
    pick = rng.integers(0, len(balls), n)
    goal = cs[pick] + rng.normal(size=(n, 3)) * rs[pick, None] * rng.choice([0.0, 0.5, 1.0], (n, 1))
    o = np.repeat(cam[None, :], n, axis=0)
    moved = slice(n // 3, 2 * n // 3)
    o[moved] += rng.normal(size=o[moved].shape) * 0.05 * (1 + np.linalg.norm(goal[0] - cam))
    o[-10:] = cs[pick[-10:]]  # rays from inside a shape
    d = goal - o
    d[-10:] = rng.normal(size=(10, 3))
    aim = (cs.mean(0) - cam) / np.linalg.norm(cs.mean(0) - cam)
    d[::7] = rng.normal(size=d[::7].shape) * 0.3 + aim
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d[5] = np.nan
    tmax = 4 * np.linalg.norm(cs - cam, axis=1).max() + 10
    return o, d, tmax


def shadow_rays(scene, o, d, t, obj):
    """From the march's hits towards the light, and from the light towards the scene."""
    light = np.array(scene.lights[0].position)
    hit = (obj >= 0) & np.isfinite(t)
    p = o[hit] + t[hit, None] * d[hit]
    to = light - p
    dist = np.linalg.norm(to, axis=1)
    back = np.repeat(light[None, :], len(p), axis=0)
    so = np.concatenate([p, back])
    sd = np.concatenate([to / dist[:, None], -to / dist[:, None]])
    tmax = np.concatenate([dist, dist * 0.999])
    return so, sd, tmax


# -- 1, 3: distances ---------------------------------------------------------------------

def _assert_same(inline, tabled, pts, what):
    same = inline == tabled  # -0 == 0: up to the sign of a zero
    if not same.all():
        i = int(np.argmin(same))
        raise AssertionError(f"{what}: {int((~same).sum())} of {len(pts)} distances differ; first at "
                             f"{pts[i].tolist()}: inlined {inline[i]!r}, tables {tabled[i]!r}")
    assert np.isfinite(inline).all(), what


def check_distances(scene, case, cull, object_min, seed):
    layout, width = case
    target = target_for(width)
    pts = scene_points(scene, np.random.default_rng(seed))
    inline = eval_kernel(scene, layout, width, object_min=object_min, target=target)(pts)
    assert scene_tables(prepare_objects(scene), scene.camera.position, 1)
    for table_min in (1, tables.TABLE_MIN):
        if table_min == tables.TABLE_MIN and not has_default_tables(scene):
            continue
        tabled = eval_kernel(scene, layout, width, object_min=object_min, cull=cull, target=target,
                             tables=table_min)(pts)
        _assert_same(inline, tabled, pts, f"{layout} w{width} table_min {table_min} cull {cull}")


@settings(max_examples=14, **SLOW)
@given(text=scene_texts(), case=st.sampled_from(EVAL_CASES), cull=st.booleans(),
       object_min=st.sampled_from([3, 5, 8]), seed=st.integers(0, 2 ** 16))
def test_random_scene_distances_from_tables_are_the_inlined_ones(text, case, cull, object_min, seed):
    check_distances(parse(text), case, cull, object_min, seed)


@settings(max_examples=5, **SLOW)
@given(text=scene_texts(max_objects=40), case=st.sampled_from(EVAL_CASES), cull=st.booleans(),
       seed=st.integers(0, 2 ** 16))
def test_random_scene_distances_from_tables_in_f64(text, case, cull, seed):
    scene = parse(text).with_settings(precision="f64")
    check_distances(scene, case, cull, 5, seed)


# -- 2: marches, shadows, images ---------------------------------------------------------

def _same_march(a, b, finite, what):
    """Hit and steps of every ray (a NaN ray misses before its first step, see
    test_nan_rays_miss_with_and_without_tables), t of the rays with a finite direction."""
    for k in ("obj", "steps", "t"):
        diff = np.flatnonzero((a[k] != b[k]) & (finite if k == "t" else True))
        assert diff.size == 0, f"{what}: {k} differs on {diff.size} rays, first ray {diff[0]}: " \
                               f"inlined {a[k][diff[0]]!r}, tables {b[k][diff[0]]!r}"


@settings(max_examples=9, **SLOW)
@given(text=scene_texts(), layout=st.sampled_from(LAYOUTS), lanes=st.sampled_from([4, 8, 16]),
       all_kinds=st.booleans(), f64=st.sampled_from([False, False, False, True]),
       object_min=st.sampled_from([3, 5, 8]), handover=st.sampled_from([0, 2, 8]), seed=st.integers(0, 2 ** 16))
def test_random_scene_marches_from_tables_are_the_inlined_ones(text, layout, lanes, all_kinds, f64, object_min,
                                                                handover, seed):
    from sdfc import api

    scene = parse(text)
    if f64:
        scene = scene.with_settings(precision="f64")
    width = 1 if layout == "scalar" else lanes
    table_min = 1 if all_kinds or not has_default_tables(scene) else tables.TABLE_MIN
    plan = decider.plan_layout(scene, layout=layout, tables=False, segments=False, target=target_for(width)).with_(
        width=width, stats=True, object_min=object_min, mixed_threshold=handover)
    rng = np.random.default_rng(seed)
    o, d, tmax = march_rays(scene, rng)
    finite = np.isfinite(d[:, 0])
    small = scene.with_settings(width=20, height=15)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(tables, "TABLE_MIN", table_min)
        inline, tabled = Marcher(scene, plan), Marcher(scene, plan.with_(tables=True))
        assert tabled.cs.plan.tables and not inline.cs.plan.tables
        what = f"{layout} w{width} table_min {table_min} {scene.settings.precision}"
        a = inline(o, d, 1e-5, tmax)
        b = tabled(o, d, 1e-5, tmax)
        assert (a["obj"][finite] >= 0).mean() > 0.2, what  # the rays meet things
        _same_march(a, b, finite, what + " march")
        so, sd, stmax = shadow_rays(scene, o, d, a["t"], a["obj"])
        sa = inline(so, sd, 1e-4, stmax, shadow=True)
        sb = tabled(so, sd, 1e-4, stmax, shadow=True)
        _same_march(sa, sb, np.isfinite(sd[:, 0]), what + " shadow")
        # the image: normals, shading, shadows and reflections (the plans' kernels, from the cache)
        ra = api.render_scene(small, plan=plan, stats=True)
        rb = api.render_scene(small, plan=plan.with_(tables=True, segments=False), stats=True)
        assert np.array_equal(ra.steps, rb.steps), what + " render steps"
        assert np.array_equal(ra.rgb, rb.rgb), what + " image"


# -- an edge case: ties between rows out of key order, code objects and exhausted rays -----

def _tie_scene() -> str:
    """Exactly TABLE_MIN boxes, all unrotated but one that is scaled (a rotated.scaled
    table of identity rows); the top of one box is a plane (code, key first); spheres
    whose rows are not in key order (the median split sorts them by x, later objects
    at smaller x), two of them equal at x = 0, and a CSG copy of the first (code, a
    later key, the same distance bit for bit); nine frames all on one point (one table,
    balls all alike); one torus short of a table."""
    out = ["material m { color (1, 1, 1) }", "camera { position (0, 0, 10)  fov 40 }",
           "light { position (4, 8, 10)  emission (9000, 9000, 9000) }"]
    # spheres: 0 at x = +1, 1 at x = -1 (equal at x = 0), then further ones at decreasing x
    out.append("sphere { radius 1.25  position (1, 0, 0)  material m }")
    out.append("sphere { radius 1.25  position (-1, 0, 0)  material m }")
    for i in range(7):
        out.append(f"sphere {{ radius 0.4  position ({-3 - i * 1.1}, {1.5 + 0.1 * i}, -3)  material m }}")
    for i in range(tables.TABLE_MIN - 1):
        out.append(f"box {{ extents (0.5, 0.5, 0.5)  position ({4 + i * 1.5}, -5.5, 0)  material m }}")
    out.append("group { translate (2, 3, -2)  scale 2  box { extents (0.25, 0.25, 0.25)  material m } }")
    out.append("plane { normal (0, 1, 0)  position (0, -5, 0)  material m }")
    for i in range(9):
        rot = ["(0, 0, 0)", "(90, 0, 0)", "(0, 180, 0)", "(0, 0, 90)", "(90, 90, 0)"][i % 5]
        out.append(f"boxframe {{ extents ({0.6 + 0.1 * i}, 0.7, 0.8)  thickness 0.05  position (0, 4, -6)"
                   f"  rotation {rot}  material m }}")
    for i in range(tables.TABLE_MIN - 1):
        out.append(f"torus {{ major 0.5  minor 0.1  position ({-4 + i}, -3, -5)  rotation (90, {i * 30}, 0)"
                   "  material m }")
    out.append("union { material m  sphere { radius 1.25  position (1, 0, 0) }"
               "  sphere { radius 0.5  position (1, 0, 0) } }")
    return "\n".join(out) + "\n"


def test_ties_between_rows_code_and_exhausted_rays():
    scene = parse_string(_tie_scene(), "ties.sdf")
    tabs = scene_tables(prepare_objects(scene), scene.camera.position)  # the default TABLE_MIN
    groups = {g.variant.name: len(g.objects) for g in tabs.groups}
    assert groups == {"sphere": 9, "box.rotated.scaled": tables.TABLE_MIN, "boxframe.rotated": 9}, groups
    rows = [o.index for o in tabs.groups[0].objects]
    # rows out of key order (the hierarchy's leaves order them), so ties must resolve by key, not row
    assert rows != sorted(rows)
    twin = len(scene.objects) - 1
    plane = next(i for i, o in enumerate(scene.objects) if o.kind == "plane")
    torus = [o.index for o in tabs.inline if o.kind == "torus"]
    assert len(torus) == tables.TABLE_MIN - 1

    pts = scene_points(scene, np.random.default_rng(1))
    pts = np.concatenate([pts, [[0.0, y, z] for y in (-0.5, 0.0, 0.3) for z in (-2.0, 0.0, 0.5, 1.0, 3.0)]])
    for layout, width in [("scalar", 1), ("object", 8), ("ray", 8), ("ray", 16)]:
        inline = eval_kernel(scene, layout, width, target=target_for(width))(pts)
        tabled = eval_kernel(scene, layout, width, target=target_for(width), tables=tables.TABLE_MIN)(pts)
        _assert_same(inline, tabled, pts, f"{layout} w{width}")

    # rays along x = 0 (p.x stays exactly 0, so spheres 0 and 1 and the twin are equal),
    # down onto the box under the plane, and the random rays
    o = np.array([[0.0, y, 3.0] for y in (-0.6, -0.2, 0.0, 0.25, 0.5)] + [[4.0, 6.0, 0.2], [5.5, 6.0, -0.1]])
    d = np.array([[0.0, 0.0, -1.0]] * 5 + [[0.0, -1.0, 0.0]] * 2)
    ro, rd, tmax = march_rays(scene, np.random.default_rng(2), 64)
    o, d = np.concatenate([o, ro]), np.concatenate([d, rd])
    finite = np.isfinite(d[:, 0])
    for steps in (10000, 2):  # hits (first within the threshold), then exhausted rays (first nearest)
        sc = scene.with_settings(max_steps=steps)
        for layout in LAYOUTS:
            width = 1 if layout == "scalar" else 8
            plan = decider.plan_layout(sc, layout=layout, tables=False, segments=False).with_(width=width, stats=True)
            a = Marcher(sc, plan)(o, d, 1e-5, tmax)
            b = Marcher(sc, plan.with_(tables=True))(o, d, 1e-5, tmax)
            _same_march(a, b, finite, f"{layout} max_steps {steps}")
            if steps == 2:
                assert b["stats"]["exhausted"] >= 7, layout  # identified on their nearest object
            assert list(b["obj"][:5]) == [0] * 5, (layout, steps, b["obj"][:5])  # not 1, not the twin
            assert twin not in b["obj"]  # always tied with sphere 0, a later key
            if steps > 2:
                assert list(b["obj"][5:7]) == [plane] * 2, (layout, b["obj"][5:7])  # the plane's key is first


@pytest.mark.parametrize("layout", LAYOUTS)
def test_nan_rays_miss_with_and_without_tables(layout):
    """Four spheres (a table) and a union of one box (code, alone, so not culled). At a
    NaN point the box formula gives 0 (max(NaN, 0) is 0 in Lanes.max), a sphere NaN, and
    the inlined hierarchy culls every object (a NaN ball distance is never closer): what
    a scene distance is at a NaN point depends on what is code and what is culled, so
    the march takes a non-finite ray out before its first step (compiler/march.py), and it
    misses from tables and inlined alike. (Distances at NaN points are no contract:
    before the guard, this ray hit the union from tables in the scalar and object
    layouts and missed inlined.)"""
    text = ("material m { color (1, 1, 1) }\ncamera { position (0, 0, 10) }\n"
            "light { position (0, 10, 10)  emission (5000, 5000, 5000) }\n"
            + "".join(f"sphere {{ radius 0.5  position ({i}, 0, 0)  material m }}\n" for i in range(4))
            + "union { material m  box { extents (1, 1, 1)  position (0, 3, 0) } }\n")
    scene = parse_string(text, "nan.sdf")
    width = 1 if layout == "scalar" else 8
    o = np.array([[0.0, 0.0, 10.0]] * 2)
    d = np.array([[np.nan, np.nan, np.nan], [0.0, 0.0, -1.0]])
    plan = decider.plan_layout(scene, layout=layout, tables=False, segments=False).with_(width=width, stats=True)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(tables, "TABLE_MIN", 1)
        a = Marcher(scene, plan)(o, d, 1e-5, 100.0)
        b = Marcher(scene, plan.with_(tables=True))(o, d, 1e-5, 100.0)
    assert list(a["obj"]) == [-1, 0] and a["steps"][0] == 0  # the NaN ray misses without a step
    assert np.array_equal(a["obj"], b["obj"]) and np.array_equal(a["steps"], b["steps"]), (a, b)


def test_tables_of_one_object_under_a_root_leaf():
    """Every kind tabled, three rows in all (two boxes, one torus, one of them in a
    scaled and turned group): the walked tree is one leaf, never tested, holding rows of
    two tables; a table of one object is one pack of two equal lanes."""
    text = ("material m { color (1, 1, 1) }\ncamera { position (0.5, 2, 9)  look_at (0, 0, 0)  fov 50 }\n"
            "light { position (3, 9, 6)  emission (9000, 9000, 9000) }\n"
            "box { extents (0.5, 0.7, 0.4)  position (-1.5, 0, 0)  rotation (0, 90, 0)  material m }\n"
            "group { translate (1.5, 0.2, -0.5)  scale 1.5  rotate (90, 0, 180)"
            "  box { extents (0.3, 0.3, 0.6)  material m } }\n"
            "torus { major 0.8  minor 0.2  position (0, 1.5, -1)  material m }\n"
            "plane { normal (0, 1, 0)  position (0, -1, 0)  material m }\n"
            "subtract { material m  sphere { radius 0.9  position (0, -0.2, 1.5) }"
            "  box { extents (0.5, 0.5, 0.5)  position (0, 0.4, 1.8) } }\n")
    scene = parse_string(text, "one.sdf")
    tabs = scene_tables(prepare_objects(scene), scene.camera.position, 1)
    assert [(g.variant.name, len(g.objects)) for g in tabs.groups] == [("box.rotated.scaled", 2), ("torus.plain", 1)]
    assert len(tabs.trees[0].nodes) == 1 and tabs.trees[0].nodes[0].right == -1
    pts = scene_points(scene, np.random.default_rng(3))
    for layout, width in EVAL_CASES:
        for object_min in ((1, 5) if layout == "object" else (5,)):  # 1: even lone objects are packed
            inline = eval_kernel(scene, layout, width, object_min=object_min, target=target_for(width))(pts)
            tabled = eval_kernel(scene, layout, width, object_min=object_min, target=target_for(width), tables=1)(pts)
            _assert_same(inline, tabled, pts, f"{layout} w{width} object_min {object_min}")
    o, d, tmax = march_rays(scene, np.random.default_rng(4), 131)
    finite = np.isfinite(d[:, 0])
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(tables, "TABLE_MIN", 1)
        for layout in LAYOUTS:
            plan = decider.plan_layout(scene, layout=layout, tables=False, segments=False).with_(stats=True)
            a = Marcher(scene, plan)(o, d, 1e-5, tmax)
            b = Marcher(scene, plan.with_(tables=True))(o, d, 1e-5, tmax)
            assert (a["obj"][finite] >= 0).mean() > 0.5
            _same_march(a, b, finite, layout)
