"""The bounding hierarchy (compiler/bounds.py) and the walks over it (compiler/tables.py).

Invariants of the tree, on random scenes (hypothesis): every object sits in exactly one
leaf, and its ball inside the ball and the box of every node above it (so either bound
of a node is a lower bound of all its objects' distances, the whole exactness argument);
cuts are surface-area cuts, so a row of spheres is cut between spheres. The cut never
skips the nearest object: a nearest-first walk with the running minimum as the cut, in
Python over the tree's own balls and over its boxes (the table walk's bound), against
brute force; on a big grid the boxes cut far more than the balls do; and the generated
table walk against the numpy
oracle (tests/reference_sdf.py) and, bit for bit, against the inlined code, with fewer
evaluations than objects on a scene of many.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import reference_sdf
from kernels import eval_kernel
from sdfc.compiler.bounds import box_bound, build_hierarchy, depth, node_ball
from sdfc.compiler.objects import prepare_objects
from sdfc.compiler.tables import TABLE_LEAF, SceneTables
from sdfc.language import parse_string

KINDS = ("sphere", "box", "torus", "boxframe")


@st.composite
def scenes(draw, min_objects=1, max_objects=300):
    """Text of a scene of random shapes: a few tight clusters and loose ones, some
    coincident, sizes over two decades, rotated or not, maybe a floor."""
    n = draw(st.integers(min_objects, max_objects))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    spread = draw(st.sampled_from([0.5, 5.0, 50.0]))
    centres = rng.normal(size=(max(1, n // 10), 3)) * spread
    out = ["material m { color (1, 1, 1) }", "camera { position (0.3, 1.1, 30) fov 50 }"]
    if draw(st.booleans()):
        out.append("plane { normal (0, 1, 0) position (0, -3, 0) material m }")
    for i in range(n):
        pos = centres[rng.integers(len(centres))] + rng.normal(size=3) * rng.choice([0.0, 0.3, 3.0])
        size = float(rng.choice([0.05, 0.4, 2.0])) * rng.uniform(0.5, 1.5)
        rot = "rotation ({:.2f}, {:.2f}, {:.2f})".format(*rng.uniform(0, 180, 3)) if rng.random() < 0.5 else ""
        where = "position ({:.4f}, {:.4f}, {:.4f}) {} material m".format(*pos, rot)
        kind = KINDS[int(rng.integers(len(KINDS)))] if draw(st.booleans()) or i else "sphere"
        if kind == "sphere":
            out.append(f"sphere {{ radius {size:.4f} {where} }}")
        elif kind == "box":
            out.append(f"box {{ extents ({size:.4f}, {size / 2:.4f}, {size * 1.5:.4f}) {where} }}")
        elif kind == "torus":
            out.append(f"torus {{ major {size:.4f} minor {size / 4:.4f} {where} }}")
        else:
            out.append(f"boxframe {{ extents ({size:.4f}, {size:.4f}, {size / 2:.4f}) thickness {size / 8:.4f} {where} }}")
    return "\n".join(out) + "\n"


def _walk_leaves(root):
    out, todo = [], [(root, [])]
    while todo:
        node, above = todo.pop()
        if node.objects:
            out.append((node, above))
        mine = above + ([node] if node.ball is not None else [])
        todo += [(c, mine) for c in node.children]
    return out


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenes())
def test_every_object_once_inside_every_ball_above_it(text):
    scene = parse_string(text, "bounds.sdf")
    objs = prepare_objects(scene)
    cam = scene.camera.position
    root = build_hierarchy(objs, cam)
    seen = []
    for leaf, above in _walk_leaves(root):
        for obj in leaf.objects:
            seen.append(obj.index)
            ball = node_ball(obj.node, cam)
            if ball is None:  # unbounded: evaluated at the root, under no ball
                assert leaf is root
                continue
            assert leaf is not root
            for node in above + [leaf]:
                (c, r), (lo, hi) = node.ball, node.box
                assert math.dist(ball[0], c) + ball[1] <= r, (obj.label, ball, (c, r))
                assert all(l <= x - ball[1] and x + ball[1] <= h for x, l, h in zip(ball[0], lo, hi)), \
                    (obj.label, ball, node.box)
    assert sorted(seen) == sorted(o.index for o in objs)
    todo = list(root.children)  # under the root: binary, a leaf holds objects and no children
    while todo:
        node = todo.pop()
        assert (len(node.children), bool(node.objects)) in ((0, True), (2, False))
        todo += node.children
    assert depth(root) <= 2 + 2 * math.ceil(math.log2(max(2, len(objs))))


def test_a_row_of_spheres_is_cut_between_spheres():
    """Eight equal spheres in a row: the surface-area cut halves it, and leaves hold
    neighbours, not spheres from both ends."""
    text = "material m { color (1, 1, 1) }\ncamera { position (0, 0, 20) }\n" + "".join(
        f"sphere {{ radius 0.4 position ({i}, 0, 0) material m }}\n" for i in range(8))
    scene = parse_string(text, "row.sdf")
    root = build_hierarchy(prepare_objects(scene), scene.camera.position)
    top = root.children[0]
    xs = [sorted(round(o.node.transform.offset[0]) for o, in [(o,) for leaf, _ in _walk_leaves(c) for o in leaf.objects])
          for c in top.children]
    assert xs == [[0, 1, 2, 3], [4, 5, 6, 7]]


def _ball_bound(p, node):
    c, r = node.ball
    return math.dist(p, c) - r


def _box_bound(p, node):
    return box_bound(p, node.box)


def _nearest_first(root, cam, dist_of, p, node_bound=_box_bound):
    """The walk of compiler/tables.py in Python, over the nodes' boxes (or, given
    ``_ball_bound``, their balls): (minimum, objects evaluated)."""
    d = math.inf
    evaluated = []

    def bound(node):
        return node_bound(p, node)

    for obj in root.objects:
        d = min(d, dist_of(obj))
        evaluated.append(obj.index)
    stack = [root.children[0]] if root.children else []
    while stack:
        node = stack.pop()
        if bound(node) >= d:
            continue
        if node.objects:
            for obj in node.objects:
                d = min(d, dist_of(obj))
                evaluated.append(obj.index)
            continue
        kids = sorted(node.children, key=bound)
        stack += kids[::-1]  # the nearer on top
    return d, evaluated


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenes(min_objects=20), st.integers(0, 2**32 - 1))
def test_the_cut_never_skips_the_nearest_object(text, seed):
    scene = parse_string(text, "cut.sdf")
    objs = prepare_objects(scene)
    cam = np.asarray(scene.camera.position)
    root = build_hierarchy(objs, tuple(cam))
    rng = np.random.default_rng(seed)
    centres = np.array([o.node.transform.offset for o in objs])
    pts = np.concatenate([centres[rng.integers(len(objs), size=30)] + rng.normal(size=(30, 3)) * 0.5,
                          rng.normal(size=(10, 3)) * 60])
    by_index = {o.index: o for o in objs}
    for p in pts:
        exact = {o.index: float(reference_sdf.node_distance(o.node, p[None])[0]) for o in objs}
        nearest = min(exact.values())
        for node_bound in (_box_bound, _ball_bound):
            d, evaluated = _nearest_first(root, tuple(cam), lambda o: exact[o.index], tuple(p - cam), node_bound)
            assert d == nearest
            assert any(exact[i] == nearest for i in evaluated)
            assert len(set(evaluated)) == len(evaluated)
            assert all(i in by_index for i in evaluated)


def test_box_bound_is_the_signed_distance_to_the_box():
    box = ((-1.0, 0.0, 2.0), (1.0, 0.5, 3.0))
    assert box_bound((0.0, 0.25, 2.5), box) == -0.25  # inside: minus the nearest face's distance
    assert box_bound((0.0, 1.5, 2.5), box) == 1.0  # above the top face
    assert box_bound((4.0, 4.5, 2.5), box) == 5.0  # past an edge: 3, 4, 5
    assert box_bound((1.0, 0.5, 3.0), box) == 0.0  # on a corner


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenes(min_objects=40, max_objects=200), st.integers(0, 2**32 - 1))
def test_generated_walk_is_the_brute_force_minimum(text, seed):
    """The table walk (every table-able kind a table) gives the inlined code's distances
    bit for bit, and the numpy oracle's to float accuracy, at points near and far."""
    scene = parse_string(text, "walk.sdf")
    rng = np.random.default_rng(seed)
    centres = np.array([o.node.transform.offset for o in prepare_objects(scene)])
    pts = np.concatenate([centres[rng.integers(len(centres), size=200)] + rng.normal(size=(200, 3)),
                          rng.normal(size=(56, 3)) * 40])
    tabled = eval_kernel(scene, "ray", 8, tables=1)(pts)
    inline = eval_kernel(scene, "ray", 8)(pts)
    assert np.array_equal(tabled, inline, equal_nan=True)
    ref = reference_sdf.scene_distance(scene, pts)
    assert np.allclose(tabled, ref, rtol=1e-4, atol=1e-4 * (1 + np.abs(pts).max()))


def test_tree_of_a_big_grid_is_shallow_and_its_boxes_tight():
    """10^4 spheres in a grid: the tables' tree (leaves of TABLE_LEAF) has depth near
    log2(n / TABLE_LEAF), and a leaf's box is a compact block of neighbours (at most 4
    in a row), as flat as one sphere."""
    k = 100
    text = "material m { color (1, 1, 1) }\ncamera { position (0, 12, 0)  rotation (-90, 0, 0) }\n" + "".join(
        f"sphere {{ radius 0.4 position ({i}, 0.4, {j}) material m }}\n" for i in range(k) for j in range(k))
    scene = parse_string(text, "grid.sdf")
    tabs = SceneTables(prepare_objects(scene), scene.camera.position)
    tree = tabs.trees[0]
    assert tree.depth <= math.ceil(math.log2(k * k / TABLE_LEAF)) + 2
    leaves = [n for n in tree.nodes if n.right == -1]
    assert max(max(h - l for l, h in zip(*n.box)) for n in leaves) < 4.0
    assert max(n.box[1][1] - n.box[0][1] for n in leaves) < 0.85  # 0.8 and the margins
    assert sum(e - s for n in leaves for s, e in n.rows) == k * k


def test_boxes_cut_a_flat_grid_far_tighter_than_balls():
    """Spheres on a floor seen from above (bench/scale.py's grid): a cluster of them is a
    flat slab whose ball reaches far above it, so at points above the grid the ball walk
    evaluates many times the objects the box walk does; the box walk evaluates a few
    leaves, whatever the grid's size (a deterministic count, not a time)."""
    def grid(k):
        text = "material m { color (1, 1, 1) }\ncamera { position (0.31, 12, 0.17)  rotation (-90, 0, 0) }\n" + "".join(
            f"sphere {{ radius 0.4 position ({i - (k - 1) / 2}, 0.4, {j - (k - 1) / 2}) material m }}\n"
            for i in range(k) for j in range(k))
        scene = parse_string(text, "grid.sdf")
        objs = prepare_objects(scene)
        return objs, build_hierarchy(objs, scene.camera.position), np.asarray(scene.camera.position)

    rng = np.random.default_rng(5)
    pts = np.column_stack([rng.uniform(-4, 4, 60), rng.uniform(0.85, 10, 60), rng.uniform(-4, 4, 60)])
    per_point = {}
    for k in (10, 60):
        objs, root, cam = grid(k)
        index = {o.index: i for i, o in enumerate(objs)}
        centres = np.array([o.node.transform.offset for o in objs])
        counts = {}
        for name, node_bound in (("box", _box_bound), ("ball", _ball_bound)):
            total = 0
            for p in pts:
                exact = np.linalg.norm(centres - p, axis=1) - 0.4
                d, evaluated = _nearest_first(root, tuple(cam), lambda o: float(exact[index[o.index]]), tuple(p - cam),
                                              node_bound)
                assert d == pytest.approx(exact.min(), abs=1e-12)
                total += len(evaluated)
            counts[name] = total / len(pts)
        per_point[k] = counts
    assert per_point[60]["ball"] > 3 * per_point[60]["box"]
    assert per_point[60]["box"] < 1.5 * per_point[10]["box"]  # 36x the objects, about the same work
    assert per_point[60]["box"] < 20


def test_objects_that_share_centres_keep_the_tree_shallow():
    """The scene hypothesis found (tests/compiler/data/deep_tree.sdf: 102 objects, many of
    them about the same few centres): surface-area cuts peeled them off one at a time to a
    depth of 17; from ceil(log2 n) levels down every cut is now the most even one, so the
    depth stays within the bound whatever the scene."""
    from pathlib import Path

    path = Path(__file__).resolve().parent / "data" / "deep_tree.sdf"
    scene = parse_string(path.read_text(), "deep_tree.sdf")
    objs = prepare_objects(scene)
    root = build_hierarchy(objs, scene.camera.position)
    assert depth(root) <= 2 + 2 * math.ceil(math.log2(len(objs)))
    assert sorted(o.index for lf, _ in _walk_leaves(root) for o in lf.objects) == sorted(o.index for o in objs)


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenes(min_objects=10))
def test_the_tables_tree_is_the_inlined_tree_node_for_node(text):
    """The tables build their tree as arrays (bounds.build_flat, no Python per node), the
    inlined code as BoundsNodes from the same arrays: over the same objects with the same
    leaf size the two are one tree, in preorder: boxes, right children, and each leaf's
    rows are its objects, kind by kind, in leaf order."""
    scene = parse_string(text, "bounds.sdf")
    objs = prepare_objects(scene)
    cam = scene.camera.position
    tabs = SceneTables(objs, cam, 1)
    if not tabs.trees:
        return
    tabled = [o for g in tabs.groups for o in g.objects]
    root = build_hierarchy(sorted(tabled, key=lambda o: objs.index(o)), cam, TABLE_LEAF)
    preorder, todo = [], [root.children[0]]
    while todo:
        node = todo.pop()
        preorder.append(node)
        todo += reversed(node.children)
    tree = tabs.trees[0]
    assert tree.size == len(preorder) and tree.depth == depth(root.children[0])
    for i, (mine, theirs) in enumerate(zip(tree.nodes, preorder)):
        assert mine.box == theirs.box
        if theirs.objects:
            assert mine.right == -1
            rows = [o for gi, (s, e) in enumerate(mine.rows) for o in tabs.groups[gi].objects[s:e]]
            assert sorted(rows, key=lambda o: (o.kind, o.index)) == sorted(theirs.objects, key=lambda o: (o.kind, o.index))
            for gi, (s, e) in enumerate(mine.rows):
                assert list(tabs.groups[gi].objects[s:e]) == [o for o in theirs.objects if o.kind == tabs.groups[gi].variant.kind]
        else:
            assert preorder[mine.right] is theirs.children[1] and preorder[i + 1] is theirs.children[0]
    for g in tabs.groups:  # every row's ball is its object's
        for o, c, r in zip(g.objects, g.centres.tolist(), g.radii.tolist()):
            assert node_ball(o.node, cam) == (tuple(c), r)


@pytest.mark.parametrize("kind", KINDS)
def test_table_constants_are_each_objects_local_frame_to_the_bit(kind):
    """tables.variant_table computes every row's constants at once in numpy: they are
    objects.local_frame's and shapes.constants' per object, bit for bit, for rows plain,
    rotated, scaled and both in one table."""
    from sdfc.compiler import shapes
    from sdfc.compiler.objects import local_frame
    from sdfc.compiler.tables import variant_table
    from sdfc.language.objects import rows_of_nodes

    body = {"sphere": "sphere { radius 0.7 %s }", "box": "box { extents (0.3, 0.2, 0.4) %s }",
            "torus": "torus { major 0.5 minor 0.1 %s }", "boxframe": "boxframe { extents (0.3, 0.3, 0.2) thickness 0.05 %s }"}[kind]
    out = ["material m { color (1, 1, 1) }", "camera { position (0.3, 1.1, 30) }"]
    rng = np.random.default_rng(3)
    for i in range(12):
        where = "position ({:.5f}, {:.5f}, {:.5f})".format(*rng.normal(size=3) * 7)
        if i % 3 == 1:
            where += " rotation ({:.3f}, {:.3f}, {:.3f})".format(*rng.uniform(0, 180, 3))
        shape = body % where
        out.append(f"group {{ scale {1.5 + i / 7:.4f} material m  {shape} }}" if i % 4 == 2
                   else shape[:-1] + "material m }")
    scene = parse_string("\n".join(out) + "\n")
    cam = scene.camera.position
    prims = [o.node for o in scene.objects]
    for chosen in (prims, prims[:1], [p for p in prims if not p.transform.rotated and p.transform.scale == 1.0]):
        v, cols = variant_table(kind, rows_of_nodes(range(len(chosen)), chosen), cam)
        for p, row in zip(chosen, cols.tolist()):
            if kind == "sphere":
                want = tuple(o - k for o, k in zip(p.transform.offset, cam)) + (p.params[0] * p.transform.scale,)
            else:
                f = local_frame(p, cam)
                lin = () if v.plain else tuple(f.linear)
                want = lin + tuple(f.shift) + shapes.constants(kind, p.params) + ((f.scale,) if v.scaled else ())
            assert tuple(row) == want, (p, v)
    if kind != "sphere":
        v, _ = variant_table(kind, rows_of_nodes(range(len(prims)), prims), cam)
        assert not v.plain and v.scaled


def test_the_hierarchy_build_of_one_ball_and_of_none():
    """runtime/tree.c at its edges: one ball is a leaf (its own ball, widened); no balls,
    or centres that do not match the radii, are refused before C sees them."""
    from sdfc.compiler.bounds import build_flat, widen
    from sdfc.runtime.library import Runtime

    flat = build_flat([(1.0, 2.0, 3.0)], [0.5], 8)
    assert flat.size == 1 and flat.depth == 1 and flat.right.tolist() == [-1] and flat.items.tolist() == [0]
    assert (tuple(flat.centre[0].tolist()), float(flat.radius[0])) == widen(((1.0, 2.0, 3.0), 0.5))
    rt = Runtime.load()
    for centres, radii, leaf in (([], [], 8), ([(0.0, 0.0, 0.0)], [1.0, 2.0], 8), ([(0.0, 0.0, 0.0)], [1.0], 0)):
        with pytest.raises(ValueError):
            rt.build_tree(centres, radii, leaf)


def _reference_tree(centres, radii, leaf):
    """runtime/tree.c's documented build with a sort per node (by coordinate along the
    widest axis, ties by item) and the same surface-area cut: (right, first, count,
    items, depth) in preorder."""
    n = len(radii)
    even_from = max(1, math.ceil(math.log2(max(2, n))))
    right, first, count, items = [], [], [], list(range(n))
    depth = [0]

    def area(lo, hi):
        e = [h - l for l, h in zip(lo, hi)]
        return e[0] * e[1] + e[1] * e[2] + e[2] * e[0]

    def build(at, m, level):
        node = len(right)
        right.append(-1), first.append(0), count.append(0)
        depth[0] = max(depth[0], level + 1)
        it = items[at:at + m]
        if m <= leaf:
            first[node], count[node] = at, m
            return
        lo = [min(centres[i][k] for i in it) for k in range(3)]
        hi = [max(centres[i][k] for i in it) for k in range(3)]
        axis = 0
        for k in (1, 2):
            if hi[k] - lo[k] > hi[axis] - lo[axis]:
                axis = k
        it.sort(key=lambda i: (centres[i][axis], i))
        items[at:at + m] = it
        if level >= even_from:
            k = m // 2
        else:
            inf = math.inf
            pre, blo, bhi = [], [inf] * 3, [-inf] * 3
            for i in it:
                blo = [min(a, centres[i][j] - radii[i]) for j, a in enumerate(blo)]
                bhi = [max(a, centres[i][j] + radii[i]) for j, a in enumerate(bhi)]
                pre.append(area(blo, bhi))
            blo, bhi, best, cost = [inf] * 3, [-inf] * 3, inf, [0.0] * m
            for q in range(m - 1, 0, -1):
                i = it[q]
                blo = [min(a, centres[i][j] - radii[i]) for j, a in enumerate(blo)]
                bhi = [max(a, centres[i][j] + radii[i]) for j, a in enumerate(bhi)]
                cost[q - 1] = pre[q - 1] * q + area(blo, bhi) * (m - q)
                best = min(best, cost[q - 1])
            k, even = m // 2, inf
            for c in range(1, m):
                e = abs(c - m / 2)
                if cost[c - 1] <= best * (1 + 1e-9) and e < even:
                    k, even = c, e
        build(at, k, level + 1)
        right[node] = len(right)
        build(at + k, m - k, level + 1)

    build(0, n, 0)
    return right, first, count, items, depth[0]


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 300), st.integers(1, 9), st.integers(0, 10 ** 6), st.sampled_from(["normal", "grid", "zeros"]))
def test_the_hierarchy_build_is_a_sort_per_node_to_the_item(n, leaf, seed, layout):
    """runtime/tree.c sorts each axis once and splits the orders per node: the tree must
    be the one a sort per node gives (ties, shared centres and signed zeros included)."""
    from sdfc.compiler.bounds import build_flat

    rng = np.random.default_rng(seed)
    centres = rng.normal(size=(n, 3)) * 10
    if layout == "grid":
        centres = np.round(centres / 5) * 5
    elif layout == "zeros":
        centres = np.zeros((n, 3))
        centres[::2, 1] = -0.0
        centres[::3, 0] = 1.0
    radii = rng.uniform(0.1, 2.0, n)
    flat = build_flat(centres, radii, leaf)
    right, first, count, items, tree_depth = _reference_tree(centres.tolist(), radii.tolist(), leaf)
    assert flat.right.tolist() == right and flat.depth == tree_depth
    assert flat.first.tolist() == first and flat.count.tolist() == count
    assert flat.items.tolist() == items
