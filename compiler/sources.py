"""Where an object's distance comes from: inline code, or a row of an object table.

An ``ObjectSource`` is chosen once, when the module is built (compiler/codegen.py), and
handed to every emitter: the layouts' march and shadow kernels, the identify step and
the normal kernel. Emitters emit the source's ``code`` objects their own way (a
bounding hierarchy per packet, packs per ray, one case per object) and then ask the
source for the rest through five hooks, so no emitter knows whether tables exist:

- ``add_ray_distance``: min(dmin, the rest) for W rays (ray, mixed and scalar layouts; the
  object layout's too when the rest is segment culled, ``prepare_rows``);
- ``prepare_rows``: a march's segment culling of the rest (compiler/segments.py);
- ``add_pack_distance``: the same for one ray, objects packed in the lanes (object layout);
- ``add_identify``: the rest folded into an identify state (compiler/identify.py);
- ``normal_fallback``: the normal kernel's blocks for an object that has no case.

``InlineSource``: every object is code, the hooks add nothing. ``TableSource``: kinds
big enough for a table are rows walked by loops (compiler/tables.py), the rest code.
Either way the constants policy (folded, or loaded in the generic build) is the
source's ``consts`` (compiler/objects.py).
"""
from __future__ import annotations

from typing import Optional

from .identify import Identify, key_of
from .lanes import Lanes, int_const
from .objects import Constants, emit_node, ir_name


class InlineSource:
    """Every object is inline code."""

    tables = None
    rows_culled = False  # whether ``prepare_rows`` culls anything

    def __init__(self, objects, consts: Constants):
        self.objects = objects  # every object, in kind order (kernel_objects.KernelObjects)
        self.code = self.objects  # the ones emitted as code
        self.consts = consts

    @property
    def camera(self):
        return self.consts.camera

    def describe(self) -> str:
        return "inline code"

    def comments(self) -> str:
        """Leading IR comment lines for readers of ``sdfc ir`` (none for inline code)."""
        return ""

    # -- hooks -----------------------------------------------------------------------
    def add_ray_distance(self, e: Lanes, p, dmin, active, stats=None, origin=None, cull=None):
        return dmin

    def prepare_rows(self, e: Lanes, ray, reach, live):
        """A march's segment culling of what is not code (compiler/segments.py), or None."""
        return None

    def add_pack_distance(self, e1: Lanes, p, dmin, pack_width, stats=None, origin=None):
        return dmin

    def add_identify(self, ident: Identify, state, p):
        return state

    def normal_fallback(self, e: Lanes, p, oid, done_bb, none_bb, gradient):
        """(block an object without a case of its own goes to, [(gradient, block)])."""
        return none_bb, []

    # -- built on them ---------------------------------------------------------------
    def identify(self, e: Lanes, p, t, hit_epsilon: float):
        """Hit object per lane at p (compiler/identify.py's rule): the code objects one
        after another in kind order, then whatever the source adds."""
        ident = Identify(e, e.mul(t, hit_epsilon))
        state = ident.start()
        for obj in self.code:
            d = emit_node(e, p, obj.node, self.consts, name=f"id.{ir_name(obj.label)}")
            state = ident.add(state, d, int_const(e.width, key_of(obj)), ordered=True)
        return ident.result(self.add_identify(ident, state, p))


class TableSource(InlineSource):
    """Kinds of at least ``tables.TABLE_MIN`` primitives as rows of constant tables."""

    rows_culled = True

    def __init__(self, objects, consts: Constants, tables):
        super().__init__(objects, consts)
        self.tables = tables
        self.code = tables.inline  # the objects that are code, in kind order

    def describe(self) -> str:
        return self.tables.describe()

    def comments(self) -> str:
        return self.tables.comments()

    def add_ray_distance(self, e, p, dmin, active, stats=None, origin=None, cull=None):
        return self.tables.emit_ray_distance(e, p, dmin, active, stats, origin,
                                             None if cull is None else cull.rows)

    def prepare_rows(self, e, ray, reach, live):
        return self.tables.prepare_rows(e, ray, reach, live)

    def add_pack_distance(self, e1, p, dmin, pack_width, stats=None, origin=None):
        return self.tables.emit_pack_distance(e1, p, dmin, pack_width, stats, origin)

    def add_identify(self, ident, state, p):
        return self.tables.emit_identify_rows(ident, state, p)

    def normal_fallback(self, e, p, oid, done_bb, none_bb, gradient):
        return self.tables.emit_normal_cases(e, p, oid, done_bb, none_bb, gradient)


def object_source(objects, camera, *, generic: bool = False, tables: bool = False,
                  min_group: Optional[int] = None, params=None) -> InlineSource:
    """The source a module's kernels share: tables when asked for and some kind is big
    enough for one (otherwise every object is code), constants folded unless ``generic``."""
    consts = Constants(camera, generic, params)
    if tables and params is None:
        # Here, not at the top: tables (and numpy, which their hierarchy is built with)
        # cost a small scene's cold compile ~0.15 s of imports it never uses.
        from .tables import SceneTables

        st = SceneTables(objects, camera, min_group)
        if st:
            return TableSource(objects, consts, st)
    return InlineSource(objects, consts)
