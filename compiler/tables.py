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
  ray layout's own bounding hierarchy (compiler/bounds.py) over the rows in preorder:
  an inner node whose ball is no closer than the running minimum on every live lane is
  skipped with its subtree, a leaf's rows of each table are a loop. The same balls in
  the same order as the inlined code, so the same objects are evaluated (equal evals
  counters) and the minimum is exact.
- ``pack_fn``: one ray, one pack of up to W objects of a kind per vector op, each pack
  skipped when its ball is no closer than the ray's minimum so far (object layout, the
  mixed hand-over).
- ``row_fn``: one object's distance at W points: the identify step (which keeps the
  inlined rule, the first object in kind order within the hit threshold, else the
  first nearest, through per-object keys) and the normal kernel.

What it costs: the walk's branches are one site for every node, where the inlined code
has one per node, so the predictor does worse (callgrind on massive_scene: 17x the
mispredicted branches); renders are ~1.3x slower, compiles ~13x faster.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Optional, Tuple

from llvmlite import ir

from sdfc.language.model import KINDS, Primitive
from sdfc.language.shapes import SHAPES

from . import abi_types as T
from . import shapes
from .bounds import LEAF_SIZE, build_hierarchy, merge_balls, node_ball, widen
from .identify import key_of
from .lanes import Lanes, Preformatted, _ref, any_lane, emit_if, emit_loop, hmin, popcount, splat, stats_add
from .objects import LocalFrame, local_frame, local_point

TABLE_MIN = 8  # primitives of one kind from which they go to a table
TABLE_LEAF = LEAF_SIZE  # objects per leaf of the walked hierarchy: the inlined one's
TABLE_KINDS = tuple(k for k, shape in SHAPES.items() if shape.tableable)  # planes and CSG stay code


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

    def columns(self, prim: Primitive, camera) -> Tuple[float, ...]:
        """The constants of one object, in the order ``emit_formula`` reads them."""
        tr = prim.transform
        if self.kind == "sphere":
            return tuple(o - k for o, k in zip(tr.offset, camera)) + (prim.params[0] * tr.scale,)
        frame = local_frame(prim, camera)
        lin = () if self.plain else tuple(frame.linear)
        return lin + tuple(frame.shift) + shapes.constants(prim.kind, prim.params) + ((frame.scale,) if self.scaled else ())


def variant_for(prims, camera) -> Variant:
    """The one variant that computes every primitive of a kind in ``prims`` exactly."""
    kind = prims[0].kind
    if kind == "sphere":
        return Variant("sphere", True, False)
    frames = [local_frame(p, camera) for p in prims]
    return Variant(kind, all(f.plain for f in frames), any(f.scale != 1.0 for f in frames))


def emit_formula(e: Lanes, p, v: Variant, cols):
    """The variant's distance at p from its constants ``cols`` (operands of e's width):
    objects.emit_primitive's operations, nothing folded."""
    if v.kind == "sphere":
        return shapes.sd_sphere(e, tuple(e.sub(p[i], cols[i]) for i in range(3)), cols[3])
    k = 3 if v.plain else 12
    frame = LocalFrame(() if v.plain else cols[:9], cols[k - 3:k], 1.0, v.plain)
    d = shapes.local_distance(e, local_point(e, p, frame), v.kind, cols[k:])
    return e.mul(d, cols[-1]) if v.scaled else d


def _flatten(node, out, leaves):
    """Preorder (ball, skip, leaf index or None) of a bounds.BoundsNode subtree; a leaf's
    objects are appended to ``leaves``."""
    at = len(out)
    out.append(None)
    leaf = None
    if node.objects:
        assert not node.children
        leaf = len(leaves)
        leaves.append(node.objects)
    for child in node.children:
        _flatten(child, out, leaves)
    out[at] = (node.ball, len(out), leaf)


@dataclass
class Group:
    """One table: objects of a variant in the hierarchy's leaf order, and their constants."""

    variant: Variant
    objects: tuple  # KernelObjects
    columns: tuple  # per object, a tuple of floats
    balls: tuple  # per object, its bounding ball


@dataclass(frozen=True)
class Node:
    """A node of the bounding hierarchy in preorder: its ball, the index after its
    subtree (where a culled node continues), and per group the rows of its objects."""

    ball: tuple  # ((x, y, z), r), widened
    skip: int  # -1 for a leaf, which is never tested (its parent's ball gates it)
    rows: tuple  # per group of the tree, (start, end) of a leaf's rows; empty for inner nodes


@dataclass(frozen=True)
class Tree:
    """A hierarchy over the objects of some groups, in preorder."""

    groups: tuple  # group indices
    nodes: tuple


class SceneTables:
    """Which objects of a scene go to tables, and, per module, the tables' globals and
    the functions that loop over them (each emitted once, called from every kernel)."""

    def __init__(self, objects, camera, min_group: Optional[int] = None):
        min_group = TABLE_MIN if min_group is None else min_group
        by_kind: Dict[str, list] = {}
        for obj in objects:
            if isinstance(obj.node, Primitive) and obj.kind in TABLE_KINDS:
                by_kind.setdefault(obj.kind, []).append(obj)
        kinds = [k for k in KINDS if len(by_kind.get(k, ())) >= min_group]
        tabled = [o for o in objects if o.kind in kinds and isinstance(o.node, Primitive)]
        # The ray layout's own bounding hierarchy (compiler/bounds.py) over the tabled
        # objects, so a packet tests the same balls in the same order as the inlined
        # code and evaluates the same objects; each group's rows follow the leaves in
        # preorder, so a leaf is a range of rows per group.
        rows_of = {k: [] for k in kinds}
        trees = []
        for tree_kinds in [kinds] if kinds else []:
            objs = [o for o in tabled if o.kind in tree_kinds]
            nodes, leaf_order = [], []
            root = build_hierarchy(objs, camera, TABLE_LEAF)
            assert not root.objects  # every tabled kind is bounded
            _flatten(root.children[0], nodes, leaf_order)
            ranges = []
            for leaf in leaf_order:
                span = []
                for k in tree_kinds:
                    start = len(rows_of[k])
                    rows_of[k] += [o for o in leaf if o.kind == k]
                    span.append((start, len(rows_of[k])))
                ranges.append(tuple(span))
            empty = tuple((0, 0) for _ in tree_kinds)
            trees.append(Tree(tuple(kinds.index(k) for k in tree_kinds),
                              tuple(Node(ball, -1 if leaf is not None else skip,
                                         ranges[leaf] if leaf is not None else empty)
                                    for ball, skip, leaf in nodes)))
        self.trees = tuple(trees)
        self.groups: List[Group] = []
        for k in kinds:
            objs = rows_of[k]
            v = variant_for([o.node for o in objs], camera)
            self.groups.append(Group(v, tuple(objs), tuple(v.columns(o.node, camera) for o in objs),
                                     tuple(node_ball(o.node, camera) for o in objs)))
        done = {o.index for o in tabled}
        self.inline = tuple(o for o in objects if o.index not in done)
        self.count = max((o.index for o in objects), default=-1) + 1
        self._made = {}

    def __bool__(self) -> bool:
        return bool(self.groups)

    def untabled(self, objects):
        """The given objects that are code, not table rows."""
        keep = {o.index for o in self.inline}
        return tuple(o for o in objects if o.index in keep)

    def comments(self) -> str:
        """IR comment lines naming the object behind every table row, for readers of
        ``sdfc ir`` (the rows themselves are numbers)."""
        out = ["; object tables (compiler/tables.py): row -> scene object"]
        for g in self.groups:
            for r, o in enumerate(g.objects):
                out.append(f"; @sdfc.table.{g.variant.name} row {r}: {o.label}")
        return "\n".join(out) + "\n"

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

    def rows(self, module, gi: int, scalar):
        """[n x [R x <8 x scalar>]]: one row per object, its constants in R vectors of 8
        (a row is R vector loads, each constant a broadcast of one lane)."""
        def make():
            g = self.groups[gi]
            k = _ncols(g)
            nvec = (k + 7) // 8
            vty = ir.VectorType(scalar, 8)
            ty = ir.ArrayType(ir.ArrayType(vty, nvec), len(g.columns))
            zero = _ref(scalar, 0.0)
            rows = []
            for row in g.columns:
                vals = [_ref(scalar, x) for x in row] + [zero] * (8 * nvec - k)
                rows.append("[" + ", ".join(f"{vty} <" + ", ".join(f"{scalar} {x}" for x in vals[8 * j:8 * j + 8]) + ">"
                                            for j in range(nvec)) + "]")
            init = Preformatted(ty, "[" + ", ".join(f"{ty.element} {r}" for r in rows) + "]")
            return self._global(module, f"sdfc.table.{g.variant.name}.{scalar}", ty, init)
        return self._once(module, ("rows", gi, str(scalar)), make)

    def _scalar_rows(self, module, name, scalar, rows):
        k = len(rows[0])
        ty = ir.ArrayType(ir.ArrayType(scalar, k), len(rows))
        body = ", ".join(f"{ty.element} [" + ", ".join(f"{scalar} {_ref(scalar, x)}" for x in r) + "]" for r in rows)
        return self._global(module, name, ty, Preformatted(ty, f"[{body}]"))

    def _ints(self, module, name, values):
        ty = ir.ArrayType(T.I32, len(values))
        return self._global(module, name, ty, Preformatted(ty, "[" + ", ".join(f"i32 {v}" for v in values) + "]"))

    def node_data(self, module, ti: int, scalar):
        """One tree's [nodes x [4 x scalar]] balls, [nodes x i32] skips, [nodes x [2G x i32]]
        row ranges per group."""
        def make():
            tree = self.trees[ti]
            name = f"sdfc.table.tree{ti}"
            balls = self._scalar_rows(module, f"{name}.{scalar}", scalar, [n.ball[0] + (n.ball[1],) for n in tree.nodes])
            skips = self._ints(module, f"{name}.skip", [n.skip for n in tree.nodes])  # -1: a leaf
            spans = [n.rows for n in tree.nodes]
            ty = ir.ArrayType(ir.ArrayType(T.I32, 2 * len(spans[0])), len(tree.nodes))
            body = ", ".join(f"{ty.element} [" + ", ".join(f"i32 {x}" for se in sp for x in se) + "]"
                             for sp in spans)
            rows = self._global(module, f"{name}.rows", ty, Preformatted(ty, f"[{body}]"))
            return balls, skips, rows
        return self._once(module, ("nodes", ti, str(scalar)), make)

    def keys(self, module, gi: int):
        g = self.groups[gi]
        return self._once(module, ("keys", gi), lambda: self._ints(
            module, f"sdfc.table.{g.variant.name}.keys", [key_of(o) for o in g.objects]))

    def packs(self, module, gi: int, scalar, width: int):
        """[packs x [K x <width x scalar>]] (a short last pack repeats its last object),
        [packs x [4 x scalar]] balls, [packs x i32] object counts."""
        def make():
            g = self.groups[gi]
            n = len(g.objects)
            k = _ncols(g)
            vty = ir.VectorType(scalar, width)
            rows, balls, counts = [], [], []
            for s in range(0, n, width):
                cols = list(g.columns[s:s + width])
                counts.append(len(cols))
                c, r = widen(merge_balls(g.balls[s:s + width]))
                balls.append(c + (r,))
                cols += [cols[-1]] * (width - len(cols))
                rows.append("[" + ", ".join(f"{vty} <" + ", ".join(f"{scalar} {_ref(scalar, col[j])}" for col in cols)
                                            + ">" for j in range(k)) + "]")
            ty = ir.ArrayType(ir.ArrayType(vty, k), len(rows))
            data = self._global(module, f"sdfc.table.{g.variant.name}.packs{width}.{scalar}", ty,
                                Preformatted(ty, "[" + ", ".join(f"{ty.element} {r}" for r in rows) + "]"))
            bg = self._scalar_rows(module, f"sdfc.table.{g.variant.name}.packballs{width}.{scalar}", scalar, balls)
            cg = self._ints(module, f"sdfc.table.{g.variant.name}.packcounts{width}", counts)
            return data, bg, cg, len(rows)
        return self._once(module, ("packs", gi, str(scalar), width), make)

    def lookup(self, module):
        """[count x i32] group of each object index (-1: not in a table), [count x i32] row."""
        def make():
            group = [-1] * max(self.count, 1)
            row = [0] * max(self.count, 1)
            for gi, g in enumerate(self.groups):
                for r, o in enumerate(g.objects):
                    group[o.index], row[o.index] = gi, r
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

    def ray_fn(self, module, width: int, precision: str, stats: bool):
        """min(dmin, every tabled object) per lane of ``width`` rays: the hierarchy walked
        in preorder, a node whose ball is no closer than the minimum on every live lane
        skipped with its subtree (exact, compiler/bounds.py), a leaf's rows of each
        table evaluated in a loop."""
        def make():
            vty = _lanes_type(width, precision)
            mty = T.I1 if width == 1 else ir.VectorType(T.I1, width)
            fn, b = self._function(module, f"sdfc.tables.ray{width}.{precision}{'.stats' if stats else ''}",
                                   vty, [vty] * 4 + [mty, T.PTR], ("px", "py", "pz", "dmin", "active", "stats"))
            e = Lanes(b, width, precision)
            p = tuple(fn.args[:3])
            active, st = fn.args[4], fn.args[5]
            d = fn.args[3]
            for ti in range(len(self.trees)):
                d = self._walk(module, b, e, ti, p, d, active, st if stats else None)
            b.ret(d)
            return fn
        return self._once(module, ("ray_fn", width, precision, stats), make)

    def _walk(self, module, b, e, ti, p, dmin, active, st):
        """One tree's walk, in preorder: an inner node's ball gates its subtree; a leaf
        (skip -1) is evaluated as soon as it is reached, as the inlined hierarchy does
        (emit_ray): its rows of each group in a loop."""
        tree = self.trees[ti]
        fn = b.function
        vty = e.ty
        balls, skips, leaf_rows = self.node_data(module, ti, e.scalar)
        body = fn.append_basic_block(f"tree{ti}.node")
        test_bb = fn.append_basic_block(f"tree{ti}.test")
        eval_bb = fn.append_basic_block(f"tree{ti}.leaf")
        latch = fn.append_basic_block(f"tree{ti}.next")
        exit_bb = fn.append_basic_block(f"tree{ti}.done")
        entry = b.block
        b.branch(body)

        b.position_at_end(body)
        i = b.phi(T.I32, name="node")
        d0 = b.phi(vty, name="dmin")
        skip = _load_i32(b, skips, i)
        i1 = b.add(i, T.I32(1))
        b.cbranch(b.icmp_signed("<", skip, T.I32(0)), eval_bb, test_bb)

        b.position_at_end(test_bb)
        ball = load_scalars(e, balls, i, 4)
        bd = e.sub(e.length3(tuple(e.sub(p[c], ball[c]) for c in range(3))), ball[3], name="bound")
        need = any_lane(b, b.and_(active, e.lt(bd, d0)), e.width)
        inner_next = b.select(need, i1, skip)
        b.branch(latch)

        b.position_at_end(eval_bb)

        def leaf_loop(gi, slot, d):
            g = self.groups[gi]
            tag = g.variant.name.replace(".", "_")
            lo = b.load(b.gep(leaf_rows, [T.I32(0), i, T.I32(2 * slot)], inbounds=True,
                              source_etype=leaf_rows.value_type), typ=T.I32)
            hi = b.load(b.gep(leaf_rows, [T.I32(0), i, T.I32(2 * slot + 1)], inbounds=True,
                              source_etype=leaf_rows.value_type), typ=T.I32)
            rows = self.rows(module, gi, e.scalar)
            k = _ncols(g)

            def evaluate(vals):
                if st is not None:
                    live = b.zext(popcount(b, active, e.width), T.I64)
                    stats_add(b, st, "evals", b.mul(live, b.zext(b.sub(hi, lo), T.I64)))

                def one(j, acc):
                    dj = emit_formula(e, p, g.variant, load_row(e, rows, j, k))
                    return [e.min(acc[0], dj, name=f"{tag}.d")]
                return emit_loop(b, lo, hi, vals, one, f"{tag}.rows")

            if len(tree.groups) == 1:  # every leaf has rows of the one table
                return evaluate([d])[0]
            return emit_if(b, b.icmp_signed("<", lo, hi), [d], evaluate, f"{tag}.leaf")[0]

        d = d0
        for slot, gi in enumerate(tree.groups):
            d = leaf_loop(gi, slot, d)
        eval_end = b.block
        b.branch(latch)

        b.position_at_end(latch)
        nxt = b.phi(T.I32, name="node.next")
        nxt.add_incoming(inner_next, test_bb)
        nxt.add_incoming(i1, eval_end)
        dn = b.phi(vty, name="dmin.next")
        dn.add_incoming(d0, test_bb)
        dn.add_incoming(d, eval_end)
        b.cbranch(b.icmp_signed("<", nxt, T.I32(len(tree.nodes))), body, exit_bb)
        i.add_incoming(T.I32(0), entry)
        i.add_incoming(nxt, latch)
        d0.add_incoming(dmin, entry)
        d0.add_incoming(dn, latch)
        b.position_at_end(exit_bb)
        return dn


    def pack_fn(self, module, gi: int, width: int, precision: str, stats: bool):
        """One ray: min(dmin, the group's objects), packs of ``width`` objects per vector
        op, each skipped when its ball is no closer than the minimum so far."""
        def make():
            g = self.groups[gi]
            e1s = _lanes_type(1, precision)
            fn, b = self._function(module, f"sdfc.{g.variant.name}.pack{width}.{precision}{'.stats' if stats else ''}",
                                   e1s, [e1s] * 4 + [T.PTR], ("px", "py", "pz", "dmin", "stats"))
            e1 = Lanes(b, 1, precision)
            ew = Lanes(b, width, precision)
            p = tuple(fn.args[:3])
            st = fn.args[4]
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
                    d = emit_formula(ew, pw, g.variant, tuple(cols))
                    return [e1.min(vals[0], hmin(b, d, width), name="d")]

                return emit_if(b, e1.lt(bd, d0), [d0], evaluate, "pack")

            (dmin,) = emit_loop(b, T.I32(0), T.I32(npk), [fn.args[3]], pack, "packs")
            b.ret(dmin)
            return fn
        return self._once(module, ("pack_fn", gi, width, precision, stats), make)


    # -- the object source's hooks (compiler/sources.py) ----------------------------
    def emit_ray_distance(self, e: Lanes, p, dmin, active, stats=None):
        """min(dmin, every tabled object) per lane: one call, the hierarchy's walk."""
        b = e.b
        fn = self.ray_fn(b.module, e.width, _precision(e), stats is not None)
        return b.call(fn, list(p) + [e.const(dmin), active, _stats_arg(stats)], cconv="fastcc")


    def emit_pack_distance(self, e1: Lanes, p, dmin, pack_width, stats=None):
        """One ray (scalar operands p): min(dmin, every tabled object), packs of
        ``pack_width(count)`` objects per vector op: one call per table."""
        b = e1.b
        dmin = e1.const(dmin)
        for gi, g in enumerate(self.groups):
            fn = self.pack_fn(b.module, gi, pack_width(len(g.objects)), _precision(e1), stats is not None)
            dmin = b.call(fn, list(p) + [dmin, _stats_arg(stats)], cconv="fastcc")
        return dmin


    def emit_identify_rows(self, ident, state, p):
        """Every table's rows folded into an identify state (compiler/identify.py), a loop
        per table; a row's key comes from the table's keys."""
        e = ident.e
        b = e.b
        module = b.module
        for gi, g in enumerate(self.groups):
            fn = self.row_fn(module, gi, e.width, _precision(e))
            keys = self.keys(module, gi)

            def one(j, acc, fn=fn, keys=keys):
                d = b.call(fn, list(p) + [j], cconv="fastcc")
                return ident.add(acc, d, splat(b, _load_i32(b, keys, j), e.width))

            state = emit_loop(b, T.I32(0), T.I32(len(g.objects)), state, one, f"id.{g.variant.name.replace('.', '_')}")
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


def _load_i32(b, table, index):
    return b.load(b.gep(table, [T.I32(0), index], inbounds=True, source_etype=table.value_type), typ=T.I32)


def _ncols(g: Group) -> int:
    return len(g.columns[0])


def _stats_arg(stats):
    return stats if stats is not None else Preformatted(T.PTR, "null")
