"""Object tables: big kinds of primitives as loops over constant data, not code.

Inlined, a scene's code grows with its object count (every object's distance is
emitted in the march, the identify step, the shadow march and the normal kernel), and
so does compile time: massive_scene's 91 objects cost ~1.5 s of IR build and machine
code. With ``Plan.tables``, every kind with at least ``TABLE_MIN`` primitives becomes a
constant table, one row per object, walked by a few internal functions that every
kernel calls, so the code is the same whatever the scene holds; planes, CSG objects and
smaller kinds stay code. A kind's rows share one formula (``Variant``): with a rotation
and a scale when any of its objects needs one (an unrotated object multiplies by the
identity, exactly).

The formula is the inlined one with the constants loaded instead of folded: the
operations the inlined code drops (x * 1, + 0 * y) are exact for finite points up to the
sign of a zero that |q| and q^2 discard (as in the generic build, compiler/objects.py), so
distances, t, steps, hits and images are the inlined code's, bit for bit
(tests/compiler/test_tables.py). Loads are L1 hits broadcast into the lanes
(vbroadcastss from memory).

The functions, each emitted once per module:
- ``ray_fn``: W rays (ray and mixed packets, the scalar layout at W = 1). It walks the
  bounding hierarchy (compiler/bounds.py, the one the inlined code is emitted under)
  over the rows nearest child first (``walk_tree``): at an inner node both children's
  boxes (bounds.BoundsNode.box: the signed distance to a box holding the objects'
  balls, no more than any of their distances) are tested against the running minimum,
  the nearer entered and the other kept on a stack with its bound until the minimum
  found meanwhile has had its say; a leaf's rows of each table are a loop. Exact whatever the order, so the minimum is the inlined code's bit
  for bit; fewer objects are evaluated (massive_scene: 43% of the inlined code's evals).
  With segment culling (compiler/segments.py) a march first finds the leaves its rays'
  segments may meet (``prepare_rows``, ``seg_fn``) and each step tests just those.
- ``pack_fn``: one ray, one pack of up to W objects of a kind per vector op, each pack
  skipped when its ball is no closer than the ray's minimum so far (object layout, the
  mixed hand-over).
- ``row_fn``: one object's distance at W points: the identify step (which keeps the
  inlined rule, the first object in kind order within the hit threshold, else the
  first nearest, through per-object keys; it walks the same tree, a node entered when
  its box is within max(threshold, nearest so far), so a hit costs O(log n) rows, not
  n) and the normal kernel.

What it costs: the walk's branches are one site for every node, where the inlined code
has one per node, so the predictor does worse (callgrind on massive_scene: 17x the
mispredicted branches); renders are ~1.3x slower, compiles ~13x faster.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import List, Optional

import numpy as np
from llvmlite import ir

from sdfc.language.model import KINDS
from sdfc.language.objects import KIND_CODE, distinct_rows
from sdfc.language.shapes import SHAPES

from . import abi_types as T
from . import shapes
from .bounds import build_flat, merge_balls, widen
from .identify import INDEX_BITS, kind_key
from .kernel_objects import Subset, object_columns
from .kernel_objects import object_count as _object_count
from .lanes import (Lanes, Preformatted, _ref, any_lane, emit_if, emit_loop, hmin, mask_bits, mask_const,
                    popcount, skip_own, splat, stats_add)
from .objects import LocalFrame, local_point
from .plan import TABLE_KINDS, TABLE_MIN  # noqa: F401 - the thresholds live with the plan's

#: Objects per leaf of the walked hierarchy. Bigger than the inlined code's (LEAF_SIZE):
#: a node visit (two box bounds, their nearest lane, branches) costs several rows'
#: distances, so a leaf of 8 renders faster than one of 3 though it evaluates more
#: (bench/scale.py, 320x240, one thread: grid 10^4 0.81 -> 0.71 s, grid 100 0.198 ->
#: 0.166 s, cloud 10^4 3.75 -> 3.05 s, tori 10^4 1.79 -> 1.70 s; 16 is faster again for
#: spheres only).
TABLE_LEAF = 8


@dataclass(frozen=True)
class Variant:
    """The formula one table's objects share: a kind, with a rotation and a scale unless
    none of its objects needs them (an unrotated object in a rotated table multiplies
    by the identity, exactly)."""

    kind: str
    plain: bool  # no object rotated or scaled: p_local = p - shift
    scaled: bool  # distance times a scale

    @property
    def name(self) -> str:
        if self.kind == "sphere":
            return "sphere"
        return self.kind + (".plain" if self.plain else ".rotated") + (".scaled" if self.scaled else "")



def variant_table(kind: str, rows, camera):
    """(Variant, constants): the one variant that computes every primitive of ``kind``
    in ``rows`` (language/objects.py PrimRows) exactly, and each primitive's constants as
    a row of an (n, K) array, in the order ``emit_formula`` reads them. The operations
    of compiler/objects.py ``local_frame`` (p_local = M (p - o), camera-relative) for all
    rows at once, in the same order, so the numbers are the inlined code's to the bit."""
    rel = rows.offset - np.asarray(camera, dtype=np.float64)
    scale = rows.scale
    if kind == "sphere":  # rotation never changes a sphere; uniform scale scales the radius
        return Variant("sphere", True, False), np.column_stack((rel, rows.params[:, 0] * scale))
    consts = _per_params(kind, rows.params[:, :SHAPES[kind].arity])
    m = rows.matrix
    inv = 1.0 / scale
    ident = np.zeros((len(rows), 9))
    ident[:, 0] = ident[:, 4] = ident[:, 8] = inv
    # Transform.rotated, then local_frame's plain case: no rotation and no scale
    plain = ~(np.abs(m - ident) > 1e-15).any(axis=1) & (scale == 1.0)
    v = Variant(kind, bool(plain.all()), bool((np.where(plain, 1.0, scale) != 1.0).any()))
    # mat_vec(M, rel): ((m0 r0 + m1 r1) + m2 r2) per row of M
    shift = np.column_stack([m[:, 3 * i] * rel[:, 0] + m[:, 3 * i + 1] * rel[:, 1] + m[:, 3 * i + 2] * rel[:, 2]
                             for i in range(3)])
    shift = np.where(plain[:, None], rel, shift)
    parts = []
    if not v.plain:
        eye = np.zeros(9)
        eye[0] = eye[4] = eye[8] = 1.0
        parts.append(np.where(plain[:, None], eye, m))
    parts += [shift, consts]
    if v.scaled:
        parts.append(np.where(plain, 1.0, scale)[:, None])
    return v, np.column_stack(parts)


def _per_params(kind: str, params):
    """(n, K) array of ``shapes.constants(kind, row)`` per row of ``params`` (n, arity):
    the parameters themselves for the kinds whose formula reads them as they are, else
    computed once per distinct row."""
    if shapes.constants_are_params(kind):
        return np.array(params, dtype=np.float64)
    memo = {}
    rows = []
    for p in map(tuple, params.tolist()):
        row = memo.get(p)
        if row is None:
            row = memo[p] = shapes.constants(kind, p)
        rows.append(row)
    return np.array(rows, dtype=np.float64).reshape(len(params), -1)


def row_balls(rows, camera):
    """Every row's bounding ball, as language/bounds.py ``node_ball`` gives a primitive's:
    centres relative to ``camera`` (n, 3) and radii (the kind's bound times the scale)
    (n,), each kind's bound computed once per distinct parameters."""
    radii = np.zeros(len(rows))
    for code in np.unique(rows.kind).tolist():
        kind = KINDS[code]
        mine = np.flatnonzero(rows.kind == code)
        bound = SHAPES[kind].bound
        uniq, inverse = distinct_rows(rows.params[mine, :SHAPES[kind].arity])
        r = np.array([bound(p) for p in map(tuple, uniq.tolist())], dtype=np.float64)
        radii[mine] = r[inverse.reshape(-1)] * rows.scale[mine]
    return rows.offset - np.asarray(camera, dtype=np.float64), radii


def emit_formula(e: Lanes, p, v: Variant, cols):
    """The variant's distance at p from its constants ``cols`` (operands of e's width):
    objects.emit_primitive's operations, nothing folded."""
    if v.kind == "sphere":
        return shapes.sd_sphere(e, tuple(e.sub(p[i], cols[i]) for i in range(3)), cols[3])
    k = 3 if v.plain else 12
    frame = LocalFrame(() if v.plain else cols[:9], cols[k - 3:k], 1.0, v.plain)
    d = shapes.local_distance(e, local_point(e, p, frame), v.kind, cols[k:])
    return e.mul(d, cols[-1]) if v.scaled else d


@dataclass
class Group:
    """One table: objects of a variant in the hierarchy's leaf order, and their constants."""

    variant: Variant
    objects: tuple  # KernelObjects
    columns: object  # (n, K) float64: per object its constants
    centres: object  # (n, 3) float64: per object its bounding ball's centre (unwidened)
    radii: object  # (n,)
    indices: object  # (n,) int64: per object its index (KernelObject.index)


@dataclass(frozen=True)
class Node:
    """A node of the bounding hierarchy in preorder: its box, its right child's index
    (the left child is the next node; -1 for a leaf), and per group the rows of a
    leaf's objects."""

    box: tuple  # ((lo x, y, z), (hi x, y, z)), widened (bounds.BoundsNode.box)
    right: int  # -1 for a leaf
    rows: tuple  # per group of the tree, (start, end) of a leaf's rows; (0, 0)s for inner nodes


@dataclass(frozen=True, eq=False)
class Tree:
    """A hierarchy over the objects of some groups, in preorder, as arrays."""

    groups: tuple  # group indices
    boxes: object  # (N, 6) float64: lo x, y, z, hi x, y, z (widened: bounds.BoundsNode.box)
    right: object  # (N,) int64: the right child's index (the left child is the next node); -1: a leaf
    rows: object  # (N, 2G) int64: per group (start, end) of a leaf's rows; zeros for inner nodes
    depth: int  # nodes on the longest root-to-leaf path: the walk's stack needs depth - 1

    @property
    def size(self) -> int:
        return len(self.right)

    @property
    def nodes(self) -> tuple:
        """The nodes one by one (for readers and tests; the code generator reads the arrays)."""
        boxes, rows = self.boxes.tolist(), self.rows.tolist()
        return tuple(Node((tuple(b[:3]), tuple(b[3:])), r, tuple(zip(rw[0::2], rw[1::2])))
                     for b, r, rw in zip(boxes, self.right.tolist(), rows))


class SceneTables:
    """Which objects of a scene go to tables, and, per module, the tables' globals and
    the functions that loop over them (each emitted once, called from every kernel)."""

    def __init__(self, objects, camera, min_group: Optional[int] = None):
        min_group = TABLE_MIN if min_group is None else min_group
        # the primitives as columns (language/objects.py PrimRows): a big scene's rows
        # never become objects here
        positions, prims = object_columns(objects)
        counts = np.bincount(prims.kind.astype(np.int64), minlength=len(KINDS))
        kinds = [k for k in KINDS if k in TABLE_KINDS and counts[KIND_CODE[k]] >= min_group]
        group_of = np.full(len(KINDS), -1, dtype=np.int64)
        for gi, k in enumerate(kinds):
            group_of[KIND_CODE[k]] = gi
        mine = group_of[prims.kind.astype(np.int64)] >= 0
        # positions in ``objects`` of the tabled objects, and their rows
        tabled, trows = (positions, prims) if mine.all() else (positions[mine], prims.take(mine, prims.GEOMETRY))
        # The bounding hierarchy (compiler/bounds.py) over the tabled objects, leaves of
        # TABLE_LEAF, walked by boxes; each group's rows follow the leaves in preorder,
        # so a leaf is a range of rows per group. Every object's ball once, for the tree
        # and the packs. All of it in arrays: no Python work per node or per object.
        trees, rows_of = [], {k: np.zeros(0, dtype=np.int64) for k in kinds}
        centres, radii = row_balls(trows, camera)
        if kinds:
            flat = build_flat(centres, radii, TABLE_LEAF)
            kind_of = group_of[trows.kind.astype(np.int64)][flat.items]
            leaves = np.flatnonzero(flat.right < 0)  # in preorder, as their items are
            leaf_of = np.repeat(np.arange(len(leaves)), flat.count[leaves])
            spans = np.zeros((flat.size, 2 * len(kinds)), dtype=np.int64)
            for gi, k in enumerate(kinds):
                here = kind_of == gi
                rows_of[k] = flat.items[here]  # positions in ``tabled``, leaf by leaf
                end = np.cumsum(np.bincount(leaf_of[here], minlength=len(leaves)))
                spans[leaves, 2 * gi + 1] = end
                spans[leaves, 2 * gi] = end - np.bincount(leaf_of[here], minlength=len(leaves))
            trees.append(Tree(tuple(range(len(kinds))), np.column_stack((flat.lo, flat.hi)), flat.right, spans,
                              flat.depth))
        self.trees = tuple(trees)
        self.groups: List[Group] = []
        for k in kinds:
            at = rows_of[k]
            grows = trows.take(at, trows.GEOMETRY)
            v, columns = variant_table(k, grows, camera)
            self.groups.append(Group(v, Subset(objects, tabled[at]), columns, centres[at], radii[at],
                                     grows.index.astype(np.int64)))
        done = np.zeros(len(objects), dtype=bool)
        done[tabled] = True
        self.inline = tuple(objects[k] for k in np.flatnonzero(~done).tolist())
        self.count = _object_count(objects)
        self._made = {}
        self._comments = None

    def __bool__(self) -> bool:
        return bool(self.groups)

    def comments(self) -> str:
        """IR comment lines naming the object behind every table row, for readers of
        ``sdfc ir`` (the rows themselves are numbers). Made once: a module's text and
        its build's comments both carry them."""
        if self._comments is None:
            out = ["; object tables (compiler/tables.py): row -> scene object"]
            for g in self.groups:
                head = f"; @sdfc.table.{g.variant.name} row "
                out += [f"{head}{r}: {o.label}" for r, o in enumerate(g.objects)]
            self._comments = "\n".join(out) + "\n"
        return self._comments

    def describe(self) -> str:
        parts = [f"{g.variant.name} {len(g.objects)}" for g in self.groups]
        return ", ".join(parts) + (f"; {len(self.inline)} as code" if self.inline else "")

    def _once(self, module, key, make):
        full = (id(module),) + key
        if full not in self._made:
            self._made[full] = make()
        return self._made[full]

    # -- globals ---------------------------------------------------------------------
    @staticmethod
    def _global(module, name, ty, init):
        g = ir.GlobalVariable(module, ty, name=name)
        g.global_constant = True
        g.linkage = "internal"
        g.initializer = init
        g.align = 64
        return g

    def _data(self, module, name, ty, values, text):
        """A constant table of type ``ty`` holding ``values`` (a numpy array of the
        element type, in memory order): spelled out by ``text()`` (an initializer
        string) when small, so ``sdfc ir`` shows its numbers; as its bytes from
        BYTES_MIN numbers on (``BytesGlobal``)."""
        if values.size < BYTES_MIN:
            return self._global(module, name, ty, Preformatted(ty, text()))
        g = BytesGlobal(module, ty, name, values.tobytes())
        g.global_constant = True
        g.linkage = "internal"
        g.align = 64
        return g

    def rows(self, module, gi: int, scalar):
        """[n x [R x <8 x scalar>]]: one row per object, its constants in R vectors of 8
        (a row is R vector loads, each constant a broadcast of one lane)."""
        def make():
            g = self.groups[gi]
            k = _ncols(g)
            nvec = (k + 7) // 8
            vty = ir.VectorType(scalar, 8)
            ty = ir.ArrayType(ir.ArrayType(vty, nvec), len(g.columns))
            pad = np.zeros((len(g.columns), 8 * nvec))
            pad[:, :k] = g.columns
            row = f"{ty.element} [" + ", ".join(f"{vty} <" + ", ".join([f"{scalar} 0x%016x"] * 8) + ">"
                                                for _ in range(nvec)) + "]"
            return self._data(module, f"sdfc.table.{g.variant.name}.{scalar}", ty, _floats(scalar, pad),
                              lambda: _fill(row, _bits(scalar, pad)))
        return self._once(module, ("rows", gi, str(scalar)), make)

    def _scalar_rows(self, module, name, scalar, rows):
        k = len(rows[0])
        ty = ir.ArrayType(ir.ArrayType(scalar, k), len(rows))
        row = f"{ty.element} [" + ", ".join([f"{scalar} 0x%016x"] * k) + "]"
        return self._data(module, name, ty, _floats(scalar, rows), lambda: _fill(row, _bits(scalar, rows)))

    def _ints(self, module, name, values):
        ty = ir.ArrayType(T.I32, len(values))
        ints = np.asarray(values, dtype=np.int32)
        return self._data(module, name, ty, ints,
                          lambda: "[" + ", ".join(["i32 %d"] * len(ints)) % tuple(ints.tolist()) + "]")

    def node_data(self, module, ti: int, scalar):
        """One tree's [nodes x [6 x scalar]] boxes (lo, hi), [nodes x i32] right children (-1: a
        leaf), [nodes x [2G x i32]] row ranges per group."""
        def make():
            tree = self.trees[ti]
            name = f"sdfc.table.tree{ti}"
            boxes = self._scalar_rows(module, f"{name}.{scalar}", scalar, tree.boxes)
            rights = self._ints(module, f"{name}.right", tree.right)  # -1: a leaf
            ty = ir.ArrayType(ir.ArrayType(T.I32, tree.rows.shape[1]), tree.size)
            row = f"{ty.element} [" + ", ".join(["i32 %d"] * tree.rows.shape[1]) + "]"
            flat = np.asarray(tree.rows, dtype=np.int32)
            rows = self._data(module, f"{name}.rows", ty, flat, lambda: _fill(row, flat.tolist()))
            return boxes, rights, rows
        return self._once(module, ("nodes", ti, str(scalar)), make)

    def keys(self, module, gi: int):
        g = self.groups[gi]
        return self._once(module, ("keys", gi), lambda: self._ints(
            module, f"sdfc.table.{g.variant.name}.keys", kind_key(g.variant.kind) | g.indices))

    def packs(self, module, gi: int, scalar, width: int):
        """[packs x [K x <width x scalar>]] (a short last pack repeats its last object),
        [packs x [4 x scalar]] balls, [packs x i32] object counts."""
        def make():
            g = self.groups[gi]
            n = len(g.objects)
            k = _ncols(g)
            vty = ir.VectorType(scalar, width)
            balls, counts, packed = [], [], []
            columns, centres, radii = g.columns.tolist(), g.centres.tolist(), g.radii.tolist()
            for s in range(0, n, width):
                cols = columns[s:s + width]
                counts.append(len(cols))
                c, r = widen(merge_balls([(tuple(c), r) for c, r in zip(centres[s:s + width], radii[s:s + width])]))
                balls.append(c + (r,))
                packed.append(cols + [cols[-1]] * (width - len(cols)))
            lanes = np.asarray(packed, dtype=np.float64).transpose(0, 2, 1)  # pack, column, lane

            def text():
                rows = ["[" + ", ".join(f"{vty} <" + ", ".join(f"{scalar} {_ref(scalar, x)}" for x in col) + ">"
                                        for col in pk) + "]" for pk in lanes.tolist()]
                return "[" + ", ".join(f"{ty.element} {r}" for r in rows) + "]"

            ty = ir.ArrayType(ir.ArrayType(vty, k), len(packed))
            data = self._data(module, f"sdfc.table.{g.variant.name}.packs{width}.{scalar}", ty,
                              _floats(scalar, lanes), text)
            rows = packed
            bg = self._scalar_rows(module, f"sdfc.table.{g.variant.name}.packballs{width}.{scalar}", scalar, balls)
            cg = self._ints(module, f"sdfc.table.{g.variant.name}.packcounts{width}", counts)
            return data, bg, cg, len(rows)
        return self._once(module, ("packs", gi, str(scalar), width), make)

    def lookup(self, module):
        """[count x i32] group of each object index (-1: not in a table), [count x i32] row."""
        def make():
            group = np.full(max(self.count, 1), -1, dtype=np.int64)
            row = np.zeros(max(self.count, 1), dtype=np.int64)
            for gi, g in enumerate(self.groups):
                group[g.indices], row[g.indices] = gi, np.arange(len(g.objects))
            return (self._ints(module, "sdfc.table.group_of", group), self._ints(module, "sdfc.table.row_of", row))
        return self._once(module, ("lookup",), make)

    # -- functions -------------------------------------------------------------------
    def _function(self, module, name, ret, args, arg_names):
        fn = ir.Function(module, ir.FunctionType(ret, args), name=name)
        fn.linkage = "internal"
        fn.calling_convention = "fastcc"
        fn.attributes.add("noinline")
        for a, n in zip(fn.args, arg_names):
            a.name = n
        b = ir.IRBuilder(fn.append_basic_block("entry"))
        return fn, b

    def row_fn(self, module, gi: int, width: int, precision: str):
        """d(p, row): one object's distance at ``width`` points (identify, normals)."""
        def make():
            g = self.groups[gi]
            e0 = _lanes_type(width, precision)
            fn, b = self._function(module, f"sdfc.{g.variant.name}.row{width}.{precision}", e0,
                                   [e0] * 3 + [T.I32], ("px", "py", "pz", "row"))
            e = Lanes(b, width, precision)
            d = emit_formula(e, tuple(fn.args[:3]), g.variant, load_row(e, self.rows(module, gi, e.scalar),
                                                                       fn.args[3], _ncols(g)))
            b.ret(e.const(d))
            return fn
        return self._once(module, ("row_fn", gi, width, precision), make)

    def ray_fn(self, module, width: int, precision: str, stats: bool, origin: bool = False, seg: bool = False):
        """min(dmin, every tabled object) per lane of ``width`` rays: the hierarchy walked
        nearest child first, a node whose box is no closer than the minimum on every live lane
        skipped with its subtree (exact, compiler/bounds.py), a leaf's rows of each
        table evaluated in a loop. ``origin``: the function takes each ray's origin object
        (i32 lanes) and leaves a row of a convex kind out where it is that object and p is
        outside it, as the inlined code does (compiler/emit_ray.py ``_object_distance``).
        ``seg``: the function takes, per tree, a march's segment culling of rows
        (``prepare_rows``: node masks, leaf list, leaf count) and each lane sees only
        the rows of the leaves its own segment may meet (``_walk``)."""
        def make():
            vty = _lanes_type(width, precision)
            mty = T.I1 if width == 1 else ir.VectorType(T.I1, width)
            ity = T.I32 if width == 1 else ir.VectorType(T.I32, width)
            name = (f"sdfc.tables.ray{width}.{precision}{'.stats' if stats else ''}{'.origin' if origin else ''}"
                    f"{'.seg' if seg else ''}")
            segs = [T.PTR, T.PTR, T.I32] * len(self.trees) if seg else []
            seg_names = tuple(f"tree{ti}.{n}" for ti in range(len(self.trees)) for n in ("masks", "leaves", "count")) \
                if seg else ()
            fn, b = self._function(module, name, vty, [vty] * 4 + [mty, T.PTR] + ([ity] if origin else []) + segs,
                                   ("px", "py", "pz", "dmin", "active", "stats") + (("origin",) if origin else ())
                                   + seg_names)
            e = Lanes(b, width, precision)
            p = tuple(fn.args[:3])
            active, st = fn.args[4], fn.args[5]
            d = fn.args[3]
            rest = list(fn.args[7 if origin else 6:])
            for ti in range(len(self.trees)):
                cull = tuple(rest[3 * ti:3 * ti + 3]) if seg else None
                d = self._walk(module, b, e, ti, p, d, active, st if stats else None, fn.args[6] if origin else None,
                               cull)
            b.ret(d)
            return fn
        return self._once(module, ("ray_fn", width, precision, stats, origin, seg), make)

    def _walk(self, module, b, e, ti, p, dmin, active, st, origin=None, cull=None):
        """One tree's distance walk (``walk_tree``): a node is entered when its box is
        closer than the running minimum on some live lane; a leaf's rows of each group
        are a loop. Exact in any order (compiler/bounds.py): the minimum, hence t,
        steps and images, are the inlined code's; only the objects evaluated differ.

        ``cull`` (a march's ``prepare_rows`` for this tree): each lane's minimum is over
        the rows of the leaves its segment may meet, no other. At most ``list_max``
        such leaves (over the lanes): they are a list, each leaf's box tested against
        the minimum at every step, so a step costs what the packet's few leaves cost,
        whatever the tree's size; more, and the tree is walked from its root with every
        node's bound +inf on the lanes outside its mask. The same rows either way, and
        the minimum over them is exact in any order, so the two agree bit for bit."""
        tree = self.trees[ti]

        def needed(bd, carried):
            return any_lane(b, b.and_(active, e.lt(bd, carried[0])), e.width)

        def fold(i, d, lanes):
            for slot_i, gi in enumerate(tree.groups):
                d = self._leaf_rows(module, b, e, ti, slot_i, gi, i, [d], lanes, st,
                                    self._min_rows(e, p, gi, origin))[0]
            return d

        if cull is None:
            return self.walk_tree(module, b, e, ti, p, [e.const(dmin)], active, needed,
                                  lambda i, carried: [fold(i, carried[0], active)], st)[0]

        masks, leaves, count = cull
        boxes, _, _ = self.node_data(module, ti, e.scalar)

        def lanes_of(i):  # node i's mask (i16) as lanes
            bits = b.load(b.gep(masks, [T.I32(0), i], inbounds=True,
                                source_etype=ir.ArrayType(T.I16, tree.size)), typ=T.I16)
            return b.trunc(bits, T.I1) if e.width == 1 else b.bitcast(b.trunc(bits, ir.IntType(e.width)),
                                                                       ir.VectorType(T.I1, e.width))

        def masked_leaf(i, d, lanes=None):
            lanes = lanes_of(i) if lanes is None else lanes
            return b.select(lanes, fold(i, d, b.and_(active, lanes)), d)

        fn = b.function
        list_bb = fn.append_basic_block(f"tree{ti}.list")
        walk_bb = fn.append_basic_block(f"tree{ti}.rootwalk")
        join_bb = fn.append_basic_block(f"tree{ti}.segdone")
        dmin = e.const(dmin)
        b.cbranch(b.icmp_signed("<=", count, T.I32(list_max(tree))), list_bb, walk_bb)

        b.position_at_end(list_bb)

        def one(j, acc):
            i = b.load(b.gep(leaves, [j], inbounds=True, source_etype=T.I32), typ=T.I32)
            if st is not None:  # a listed leaf's box test counts as a node visit
                stats_add(b, st, "nodes", T.I64(1))
            mask = lanes_of(i)
            bd = box_bound(e, p, load_scalars(e, boxes, i, 6))
            near = any_lane(b, b.and_(b.and_(active, mask), e.lt(bd, acc[0])), e.width)
            return emit_if(b, near, acc, lambda vals: [masked_leaf(i, vals[0], mask)], f"tree{ti}.listleaf")

        d_list = emit_if(b, b.icmp_signed(">", count, T.I32(0)), [dmin],
                         lambda vals: emit_loop(b, T.I32(0), count, vals, one, f"tree{ti}.leaves"),
                         f"tree{ti}.listed")[0]
        list_end = b.block
        b.branch(join_bb)

        b.position_at_end(walk_bb)
        d_walk = self.walk_tree(module, b, e, ti, p, [dmin], active, needed,
                                lambda i, carried: [masked_leaf(i, carried[0])], st, mask_of=lanes_of)[0]
        walk_end = b.block
        b.branch(join_bb)

        b.position_at_end(join_bb)
        out = b.phi(e.ty, name=f"tree{ti}.segd")
        out.add_incoming(d_list, list_end)
        out.add_incoming(d_walk, walk_end)
        return out

    # -- segment culling of rows (compiler/segments.py) ------------------------------
    def prepare_rows(self, e: Lanes, ray, reach, live):
        """A march's segment culling of the rows, per tree: every node whose box, grown
        by ``reach`` (the clearance, plus a cone's radius), a lane's segment o + [0, tmax] d
        meets (a slab test) gets that lane's bit in its mask, ANDed with its parent's,
        and the leaves with any bit are listed (``seg_fn``, once before the loop). A
        lane's rows are then those of the leaves with its bit, a function of its own
        ray and the tree alone: the same in every layout. Returns, per tree, (masks,
        leaves, count) for ``emit_ray_distance``."""
        b = e.b
        module = b.module
        out = []
        for ti, tree in enumerate(self.trees):
            with b.goto_entry_block():
                masks = b.alloca(ir.ArrayType(T.I16, tree.size), name=f"tree{ti}.seg.masks")
                leaves = b.alloca(ir.ArrayType(T.I32, max(1, _leaf_count(tree))), name=f"tree{ti}.seg.leaves")
            fn = self.seg_fn(module, ti, e.width, _precision(e))
            count = b.call(fn, [e.const(v) for v in tuple(ray.o) + tuple(ray.d) + (ray.tmax, reach)] + [live, masks, leaves],
                           cconv="fastcc", name=f"tree{ti}.seg.count")
            out.append((masks, leaves, count))
        return tuple(out)

    def seg_fn(self, module, ti: int, width: int, precision: str):
        """count = seg(o, d, tmax, reach, live, masks, leaves): ``prepare_rows``'s walk of
        tree ``ti`` for ``width`` rays, depth first, every node whose mask is not empty
        entered; writes the masks of the root and of every entered node's children (the
        only ones ``_walk`` reads) and the list of leaves entered."""
        def make():
            tree = self.trees[ti]
            vty = _lanes_type(width, precision)
            mty = T.I1 if width == 1 else ir.VectorType(T.I1, width)
            fn, b = self._function(module, f"sdfc.tables.seg{ti}.{width}.{precision}", T.I32,
                                   [vty] * 8 + [mty, T.PTR, T.PTR],
                                   ("ox", "oy", "oz", "dx", "dy", "dz", "tmax", "reach", "live", "masks", "leaves"))
            e = Lanes(b, width, precision)
            o, d = fn.args[0:3], fn.args[3:6]
            tmax, reach, live, masks, leaves = fn.args[6:11]
            boxes, rights, _ = self.node_data(module, ti, e.scalar)
            mty_arr = ir.ArrayType(T.I16, tree.size)
            big = 1e30  # 1/0 clamped: a slab along an axis the ray does not move on is all t or none
            inv = tuple(e.min(e.max(e.div(1.0, d[c]), -big), big, name=f"inv{c}") for c in range(3))

            def keep_bits(i):
                box = load_scalars(e, boxes, i, 6)
                lo_t, hi_t = e.const(0.0), tmax
                for c in range(3):
                    t1 = e.mul(e.sub(e.sub(box[c], reach), o[c]), inv[c])
                    t2 = e.mul(e.sub(e.add(box[3 + c], reach), o[c]), inv[c])
                    lo_t = e.max(lo_t, e.min(t1, t2))
                    hi_t = e.min(hi_t, e.max(t1, t2))
                keep = b.not_(b.fcmp_ordered(">", lo_t, hi_t), name="seg.meets")
                return b.trunc(mask_bits(b, keep, width), T.I16)

            def mask_at(i):
                return b.gep(masks, [T.I32(0), i], inbounds=True, source_etype=mty_arr)

            sty = ir.ArrayType(T.I32, tree.depth + 2)
            stack = b.alloca(sty, name="stack")

            def slot(i):
                return b.gep(stack, [T.I32(0), i], inbounds=True)

            m0 = b.and_(keep_bits(T.I32(0)), b.trunc(mask_bits(b, live, width), T.I16), name="root.mask")
            b.store(m0, mask_at(T.I32(0)))
            b.store(T.I32(0), slot(T.I32(0)))
            entry = b.block
            head = fn.append_basic_block("head")
            leaf_bb = fn.append_basic_block("leaf")
            inner_bb = fn.append_basic_block("inner")
            latch = fn.append_basic_block("latch")
            exit_bb = fn.append_basic_block("done")
            zero16 = ir.Constant(T.I16, 0)
            b.cbranch(b.icmp_unsigned("!=", m0, zero16), head, exit_bb)

            b.position_at_end(head)
            sp = b.phi(T.I32, name="sp")
            count = b.phi(T.I32, name="count")
            sp1 = b.sub(sp, T.I32(1))
            i = b.load(slot(sp1), typ=T.I32, name="node")
            right = _load_i32(b, rights, i)
            b.cbranch(b.icmp_signed("<", right, T.I32(0)), leaf_bb, inner_bb)

            b.position_at_end(leaf_bb)
            b.store(i, b.gep(leaves, [T.I32(0), count], inbounds=True,
                             source_etype=ir.ArrayType(T.I32, max(1, _leaf_count(tree)))))
            count1 = b.add(count, T.I32(1))
            b.branch(latch)

            b.position_at_end(inner_bb)
            mi = b.load(mask_at(i), typ=T.I16)
            left = b.add(i, T.I32(1))
            ml = b.and_(keep_bits(left), mi)
            mr = b.and_(keep_bits(right), mi)
            b.store(ml, mask_at(left))
            b.store(mr, mask_at(right))
            b.store(right, slot(sp1))  # pushed when its mask is not empty; the left child on top
            sp2 = b.add(sp1, b.zext(b.icmp_unsigned("!=", mr, zero16), T.I32))
            b.store(left, slot(sp2))
            sp3 = b.add(sp2, b.zext(b.icmp_unsigned("!=", ml, zero16), T.I32))
            b.branch(latch)

            b.position_at_end(latch)
            sp_n = b.phi(T.I32, name="sp.next")
            sp_n.add_incoming(sp1, leaf_bb)
            sp_n.add_incoming(sp3, inner_bb)
            count_n = b.phi(T.I32, name="count.next")
            count_n.add_incoming(count1, leaf_bb)
            count_n.add_incoming(count, inner_bb)
            b.cbranch(b.icmp_signed(">", sp_n, T.I32(0)), head, exit_bb)
            sp.add_incoming(T.I32(1), entry)
            sp.add_incoming(sp_n, latch)
            count.add_incoming(T.I32(0), entry)
            count.add_incoming(count_n, latch)

            b.position_at_end(exit_bb)
            out = b.phi(T.I32, name="leaves")
            out.add_incoming(T.I32(0), entry)
            out.add_incoming(count_n, latch)
            b.ret(out)
            return fn
        return self._once(module, ("seg_fn", ti, width, precision), make)

    def _min_rows(self, e, p, gi, origin=None):
        g = self.groups[gi]
        tag = g.variant.name.replace(".", "_")
        rows = self.rows(e.b.module, gi, e.scalar)
        k = _ncols(g)
        skips = origin is not None and SHAPES[g.variant.kind].convex  # every row a primitive of the kind
        keys = self.keys(e.b.module, gi) if skips else None

        def one(j, acc):
            dj = e.const(emit_formula(e, p, g.variant, load_row(e, rows, j, k)))
            if skips:  # the ray's own convex object, p outside it: +inf (``ray_fn``)
                b = e.b
                index = b.and_(_load_i32(b, keys, j), T.I32((1 << INDEX_BITS) - 1), name=f"{tag}.index")
                dj = skip_own(e, dj, origin, splat(b, index, e.width) if e.width > 1 else index, tag)
            return [e.min(acc[0], dj, name=f"{tag}.d")]
        return one

    def _leaf_rows(self, module, b, e, ti, slot_i, gi, i, vals, active, st, one):
        """``one(row, vals)`` folded over leaf ``i``'s rows of group ``gi`` (its ``slot_i``
        in the tree); with ``st``, evals grows by live lanes x rows."""
        tree = self.trees[ti]
        _, _, leaf_rows = self.node_data(module, ti, e.scalar)
        tag = self.groups[gi].variant.name.replace(".", "_")
        lo = b.load(b.gep(leaf_rows, [T.I32(0), i, T.I32(2 * slot_i)], inbounds=True,
                          source_etype=leaf_rows.value_type), typ=T.I32)
        hi = b.load(b.gep(leaf_rows, [T.I32(0), i, T.I32(2 * slot_i + 1)], inbounds=True,
                          source_etype=leaf_rows.value_type), typ=T.I32)

        def evaluate(vals):
            if st is not None:
                live = b.zext(popcount(b, active, e.width), T.I64)
                stats_add(b, st, "evals", b.mul(live, b.zext(b.sub(hi, lo), T.I64)))
            return emit_loop(b, lo, hi, vals, one, f"{tag}.rows")

        if len(tree.groups) == 1:  # every leaf has rows of the one table
            return evaluate(list(vals))
        return emit_if(b, b.icmp_signed("<", lo, hi), list(vals), evaluate, f"{tag}.leaf")

    def walk_tree(self, module, b, e, ti, p, carried, active, needed, leaf, st=None, mask_of=None):
        """Tree ``ti`` walked nearest child first, for the lanes of e: node i is entered
        when ``needed(bound_i, carried)`` (an i1: its box may hold an object that
        changes ``carried``); a leaf folds its rows in, ``carried = leaf(i, carried)``.
        At an inner node both children's boxes are tested, the nearer (at its closest
        live lane) is entered and the other pushed on a stack, tested again when popped
        against what was found meanwhile. A point near a few objects finds them early,
        and what they set then cuts the rest of the tree near its root: O(log n) nodes.
        With ``st``, nodes grows by one per node visited. ``mask_of(i)``: lanes for which
        node i counts at all; its bound is +inf on the others. Returns ``carried`` after the walk."""
        tree = self.trees[ti]
        fn = b.function
        boxes, rights, _ = self.node_data(module, ti, e.scalar)
        inf = e.const(float("inf"))
        with b.goto_entry_block():
            stack = b.alloca(ir.ArrayType(T.I32, max(1, tree.depth)), name=f"tree{ti}.stack")
            # the pushed node's bound, kept so a pop compares it with the minimum found
            # meanwhile instead of computing it again
            stack_bd = b.alloca(ir.ArrayType(e.ty, max(1, tree.depth)), name=f"tree{ti}.stack.bound")
        visit = fn.append_basic_block(f"tree{ti}.visit")
        leaf_bb = fn.append_basic_block(f"tree{ti}.leaf")
        inner_bb = fn.append_basic_block(f"tree{ti}.inner")
        push_bb = fn.append_basic_block(f"tree{ti}.push")
        go_bb = fn.append_basic_block(f"tree{ti}.go")
        pop_bb = fn.append_basic_block(f"tree{ti}.pop")
        popped_bb = fn.append_basic_block(f"tree{ti}.popped")
        exit_bb = fn.append_basic_block(f"tree{ti}.done")
        carried = [e.const(v) if not isinstance(v, ir.Value) else v for v in carried]

        def bound(i):
            bd = box_bound(e, p, load_scalars(e, boxes, i, 6))
            return bd if mask_of is None else b.select(mask_of(i), bd, inf)

        def slot(i):
            return b.gep(stack, [T.I32(0), i], inbounds=True)

        def slot_bd(i):
            return b.gep(stack_bd, [T.I32(0), i], inbounds=True)

        def phis(name):
            return [b.phi(v.type, name=name) for v in carried]

        need0 = needed(bound(T.I32(0)), carried)  # the root
        entry_end = b.block
        b.cbranch(need0, visit, exit_bb)

        b.position_at_end(visit)
        i = b.phi(T.I32, name="node")
        sp = b.phi(T.I32, name="sp")
        c0 = phis("walk")
        if st is not None:
            stats_add(b, st, "nodes", T.I64(1))
        right = _load_i32(b, rights, i)
        b.cbranch(b.icmp_signed("<", right, T.I32(0)), leaf_bb, inner_bb)

        b.position_at_end(leaf_bb)
        c_leaf = leaf(i, list(c0))
        leaf_end = b.block
        b.branch(pop_bb)

        b.position_at_end(inner_bb)
        left = b.add(i, T.I32(1))
        bl, br = bound(left), bound(right)
        nl, nr = needed(bl, c0), needed(br, c0)
        if e.width == 1:
            kl, kr = bl, br
        else:
            kl = hmin(b, b.select(active, bl, inf), e.width)
            kr = hmin(b, b.select(active, br, inf), e.width)
        lfirst = b.fcmp_unordered("<=", kl, kr)
        near = b.select(lfirst, left, right)
        far = b.select(lfirst, right, left)
        n_near = b.select(lfirst, nl, nr)
        n_far = b.select(lfirst, nr, nl)
        b.cbranch(b.and_(n_near, n_far), push_bb, go_bb)

        b.position_at_end(push_bb)
        b.store(far, slot(sp))
        b.store(b.select(lfirst, br, bl), slot_bd(sp))
        sp_pushed = b.add(sp, T.I32(1))
        b.branch(go_bb)

        b.position_at_end(go_bb)
        sp_go = b.phi(T.I32, name="sp.go")
        sp_go.add_incoming(sp, inner_bb)
        sp_go.add_incoming(sp_pushed, push_bb)
        nxt = b.select(n_near, near, far)
        b.cbranch(b.or_(n_near, n_far), visit, pop_bb)

        b.position_at_end(pop_bb)
        sp_pop = b.phi(T.I32, name="sp.pop")
        c_pop = phis("walk.pop")
        b.cbranch(b.icmp_signed("==", sp_pop, T.I32(0)), exit_bb, popped_bb)

        b.position_at_end(popped_bb)
        sp_less = b.sub(sp_pop, T.I32(1))
        j = b.load(slot(sp_less), typ=T.I32)
        b.cbranch(needed(b.load(slot_bd(sp_less), typ=e.ty), c_pop), visit, pop_bb)

        i.add_incoming(T.I32(0), entry_end)
        i.add_incoming(nxt, go_bb)
        i.add_incoming(j, popped_bb)
        sp.add_incoming(T.I32(0), entry_end)
        sp.add_incoming(sp_go, go_bb)
        sp.add_incoming(sp_less, popped_bb)
        sp_pop.add_incoming(sp, leaf_end)
        sp_pop.add_incoming(sp_go, go_bb)
        sp_pop.add_incoming(sp_less, popped_bb)
        for ph, v0, vl, vp in zip(c0, carried, c_leaf, c_pop):
            ph.add_incoming(v0, entry_end)
            ph.add_incoming(ph, go_bb)
            ph.add_incoming(vp, popped_bb)
        for ph, vl, vg in zip(c_pop, c_leaf, c0):
            ph.add_incoming(vl, leaf_end)
            ph.add_incoming(vg, go_bb)
            ph.add_incoming(ph, popped_bb)

        b.position_at_end(exit_bb)
        out = []
        for v0, vp in zip(carried, c_pop):
            ph = b.phi(v0.type, name="walk.done")
            ph.add_incoming(v0, entry_end)
            ph.add_incoming(vp, pop_bb)
            out.append(ph)
        return out

    def pack_indices(self, module, gi: int, width: int):
        """[packs * width x i32]: the object index in each lane of each of the group's packs
        (a short last pack repeats its last object, as ``packs`` does)."""
        def make():
            objs = self.groups[gi].indices.tolist()
            out = []
            for s0 in range(0, len(objs), width):
                chunk = objs[s0:s0 + width]
                out += chunk + [chunk[-1]] * (width - len(chunk))
            return self._ints(module, f"sdfc.table.{self.groups[gi].variant.name}.packindex{width}", out)
        return self._once(module, ("pack_indices", gi, width), make)

    def pack_fn(self, module, gi: int, width: int, precision: str, stats: bool, origin: bool = False):
        """One ray: min(dmin, the group's objects), packs of ``width`` objects per vector
        op, each skipped when its ball is no closer than the minimum so far. ``origin``:
        the function takes the ray's own object (an i32), left out where convex and p is
        outside it (``ray_fn``)."""
        def make():
            g = self.groups[gi]
            e1s = _lanes_type(1, precision)
            name = (f"sdfc.{g.variant.name}.pack{width}.{precision}"
                    f"{'.stats' if stats else ''}{'.origin' if origin else ''}")
            fn, b = self._function(module, name, e1s, [e1s] * 4 + [T.PTR] + ([T.I32] if origin else []),
                                   ("px", "py", "pz", "dmin", "stats") + (("origin",) if origin else ()))
            e1 = Lanes(b, 1, precision)
            ew = Lanes(b, width, precision)
            p = tuple(fn.args[:3])
            st = fn.args[4]
            skips = origin and SHAPES[g.variant.kind].convex
            indices = self.pack_indices(module, gi, width) if skips else None
            own_of = splat(b, fn.args[5], width) if skips else None
            data, balls, counts, npk = self.packs(module, gi, e1.scalar, width)
            pw = tuple(splat(b, c, width) for c in p)
            k = _ncols(g)

            def pack(i, acc):
                (d0,) = acc
                ball = load_scalars(e1, balls, i, 4)
                bd = e1.sub(e1.length3(tuple(e1.sub(p[j], ball[j]) for j in range(3))), ball[3], name="bound")

                def evaluate(vals):
                    if stats:
                        stats_add(b, st, "evals", b.zext(_load_i32(b, counts, i), T.I64))
                    cols = [b.load(b.gep(data, [T.I32(0), i, T.I32(j)], inbounds=True, source_etype=data.value_type),
                                   typ=ew.ty) for j in range(k)]
                    d = ew.const(emit_formula(ew, pw, g.variant, tuple(cols)))
                    if skips:  # the ray's own convex object, p outside it: +inf
                        at = b.gep(indices, [T.I32(0), b.mul(i, T.I32(width))], inbounds=True,
                                   source_etype=indices.value_type)
                        lanes_index = b.load(at, typ=ir.VectorType(T.I32, width), align=4)
                        d = skip_own(ew, d, own_of, lanes_index, "pack")
                    return [e1.min(vals[0], hmin(b, d, width), name="d")]

                return emit_if(b, e1.lt(bd, d0), [d0], evaluate, "pack")

            (dmin,) = emit_loop(b, T.I32(0), T.I32(npk), [fn.args[3]], pack, "packs")
            b.ret(dmin)
            return fn
        return self._once(module, ("pack_fn", gi, width, precision, stats, origin), make)


    # -- the object source's hooks (compiler/sources.py) ----------------------------
    def emit_ray_distance(self, e: Lanes, p, dmin, active, stats=None, origin=None, rows=None):
        """min(dmin, every tabled object) per lane: one call, the hierarchy's walk
        (``origin``: each ray's own object, left out where convex; ``rows``: the march's
        ``prepare_rows``, each lane's rows those its segment may meet: ``ray_fn``)."""
        b = e.b
        fn = self.ray_fn(b.module, e.width, _precision(e), stats is not None, origin is not None, rows is not None)
        args = list(p) + [e.const(dmin), active, _stats_arg(stats)] + ([origin] if origin is not None else [])
        for handle in rows or ():
            args += list(handle)
        return b.call(fn, args, cconv="fastcc")


    def emit_pack_distance(self, e1: Lanes, p, dmin, pack_width, stats=None, origin=None):
        """One ray (scalar operands p): min(dmin, every tabled object), packs of
        ``pack_width(count)`` objects per vector op: one call per table (``origin``: the
        ray's own object, ``pack_fn``)."""
        b = e1.b
        dmin = e1.const(dmin)
        for gi, g in enumerate(self.groups):
            fn = self.pack_fn(b.module, gi, pack_width(len(g.objects)), _precision(e1), stats is not None,
                              origin is not None)
            dmin = b.call(fn, list(p) + [dmin, _stats_arg(stats)] + ([origin] if origin is not None else []),
                          cconv="fastcc")
        return dmin


    def emit_identify_rows(self, ident, state, p):
        """Every table's rows folded into an identify state (compiler/identify.py): each
        tree walked nearest child first (``walk_tree``), a node entered when its box is
        within max(threshold, nearest distance so far) on some lane (an object farther
        than both can change neither 'first' nor 'nearest', ties included); a leaf's rows
        are a loop, a row's key from the table's keys. The rule's fold is order-free, so
        the object is the one every row in turn would give."""
        e = ident.e
        b = e.b
        module = b.module
        every = mask_const(e, True)
        for ti, tree in enumerate(self.trees):
            def needed(bd, carried):
                reach = e.max(ident.thr, carried[1])
                return any_lane(b, e.le(bd, reach), e.width)

            def leaf(i, carried, tree=tree, ti=ti):
                for slot_i, gi in enumerate(tree.groups):
                    fn = self.row_fn(module, gi, e.width, _precision(e))
                    keys = self.keys(module, gi)

                    def one(j, acc, fn=fn, keys=keys):
                        d = b.call(fn, list(p) + [j], cconv="fastcc")
                        return ident.add(acc, d, splat(b, _load_i32(b, keys, j), e.width))
                    carried = self._leaf_rows(module, b, e, ti, slot_i, gi, i, carried, every, None, one)
                return carried

            state = self.walk_tree(module, b, e, ti, p, list(state), every, needed, leaf)
        return state


    def emit_normal_cases(self, e: Lanes, p, oid, done_bb, none_bb, gradient):
        """The normal kernel's fallback for objects in a table: look up the object's group
        and row, its distance at the taps p. Returns (the fallback's first block,
        [(gradient, block)] for the caller's phis)."""
        b = e.b
        module = b.module
        group_of, row_of = self.lookup(module)
        fn = b.function
        table_bb = fn.append_basic_block("obj.tabled")
        b.position_at_end(table_bb)
        in_range = b.and_(b.icmp_signed(">=", oid, T.I32(0)), b.icmp_signed("<", oid, T.I32(self.count)))
        look_bb = fn.append_basic_block("obj.table")
        b.cbranch(in_range, look_bb, none_bb)
        b.position_at_end(look_bb)
        gi_v = _load_i32(b, group_of, oid)
        row = _load_i32(b, row_of, oid)
        sw = b.switch(gi_v, none_bb)
        out = []
        for gi, g in enumerate(self.groups):
            bb = fn.append_basic_block(f"obj.table.{g.variant.name}")
            sw.add_case(T.I32(gi), bb)
            b.position_at_end(bb)
            d = b.call(self.row_fn(module, gi, e.width, _precision(e)), list(p) + [row], cconv="fastcc")
            out.append((gradient(d), b.block))
            b.branch(done_bb)
        return table_bb, out


#: A table of at least this many numbers is in the module as its bytes (``BytesGlobal``).
BYTES_MIN = 4096


class BytesGlobal(ir.GlobalVariable):
    """A constant global of type ``ty`` (what every GEP into it reads it as) written into
    the module as its bytes, an ``[N x i8] c"..."`` string: LLVM reads a byte string in
    one scan, where every number spelled out is a constant it makes, uniques and
    checks (a table of 10^5 spheres: 3.2 MB; parse and verify of its module 2.4 -> 0.X s).
    The bytes are the values' memory image on this little-endian target, so the loads
    read exactly the numbers the spelled-out table would hold."""

    def __init__(self, module, ty, name: str, data: bytes):
        super().__init__(module, ty, name)
        self._stored = ir.ArrayType(T.I8, len(data))
        self._bytes = data

    def descr(self, buf):
        view = self.value_type
        self.value_type = self._stored
        text = 'c"\\' + self._bytes.hex("\\") + '"' if self._bytes else "zeroinitializer"
        self.initializer = Preformatted(self._stored, text)
        try:
            super().descr(buf)
        finally:
            self.value_type, self.initializer = view, None


def _floats(scalar, values):
    """Float constants as the numpy array of ``scalar`` that holds them (rounded as
    ``_bits`` rounds them)."""
    return np.asarray(values, dtype=np.float64).astype(np.float32 if scalar == T.F32 else np.float64)


def _bits(scalar, values):
    """A 2-D array of float constants as the bits their IR spellings (``_ref``'s, 0x and
    16 hex digits: ``%016x``) show: those of the double that holds the value rounded to
    ``scalar``."""
    a = np.asarray(values, dtype=np.float64)
    if scalar == T.F32:
        a = a.astype(np.float32).astype(np.float64)
    return a.view(np.uint64).tolist()


def _fill(row: str, values) -> str:
    """An IR array initializer: ``row`` (a format with one %-field per value) once per
    row of ``values``, joined, in one format call over all of them (a table of 10^5 rows
    is millions of fields: one call, not one f-string each)."""
    if not len(values):
        return "[]"
    flat = [v for r in values for v in r]
    return "[" + ", ".join([row] * len(values)) % tuple(flat) + "]"


def _lanes_type(width: int, precision: str):
    s = T.F32 if precision == "f32" else ir.DoubleType()
    return s if width == 1 else ir.VectorType(s, width)


def _precision(e: Lanes) -> str:
    return "f32" if e.scalar == T.F32 else "f64"


# -- loads -------------------------------------------------------------------------------

def load_row(e: Lanes, table, row, k: int):
    """The k constants of ``row`` of a rows() table, each broadcast to e's lanes."""
    b = e.b
    nvec = (k + 7) // 8
    vty = ir.VectorType(e.scalar, 8)
    vecs = [b.load(b.gep(table, [T.I32(0), row, T.I32(j)], inbounds=True, source_etype=table.value_type), typ=vty)
            for j in range(nvec)]
    out = []
    for j in range(k):
        src = vecs[j // 8]
        if e.width == 1:
            out.append(b.extract_element(src, T.I32(j % 8)))
        else:
            mask = Preformatted(ir.VectorType(T.I32, e.width), f"splat (i32 {j % 8})", [T.I32(j % 8)] * e.width)
            out.append(b.shuffle_vector(src, Preformatted(vty, "poison"), mask))
    return tuple(out)


def load_scalars(e: Lanes, table, row, k: int):
    """k constants of ``row`` of a [n x [k x scalar]] table, broadcast to e's lanes."""
    b = e.b
    out = []
    for j in range(k):
        ptr = b.gep(table, [T.I32(0), row, T.I32(j)], inbounds=True, source_etype=table.value_type)
        out.append(splat(b, b.load(ptr, typ=e.scalar), e.width))
    return tuple(out)


def box_bound(e: Lanes, p, box):
    """The signed distance from p to the box (lo x, y, z, hi x, y, z): bounds.box_bound
    in IR. A NaN coordinate makes it NaN (max(0, NaN) keeps the NaN), so, as with a
    ball, a NaN point enters no node."""
    q = tuple(e.max(e.sub(box[c], p[c]), e.sub(p[c], box[3 + c])) for c in range(3))
    outside = e.length3(tuple(e.max(0.0, v) for v in q))
    inside = e.min(e.max(q[0], e.max(q[1], q[2])), 0.0)
    return e.add(outside, inside, name="bound")


def _load_i32(b, table, index):
    return b.load(b.gep(table, [T.I32(0), index], inbounds=True, source_etype=table.value_type), typ=T.I32)


def _leaf_count(tree: Tree) -> int:
    return int((tree.right < 0).sum())


def list_max(tree: Tree) -> int:
    """Leaves a march's segments may meet (over its lanes) up to which a step tests them
    as a list (``SceneTables._walk``): about what a walk from the root visits."""
    return max(8, 2 * tree.depth)


def _ncols(g: Group) -> int:
    return g.columns.shape[1]


def _stats_arg(stats):
    return stats if stats is not None else Preformatted(T.PTR, "null")
