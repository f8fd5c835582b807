"""Per-frame parameters: the kernel constants of an animated scene that change between frames.

The evaluator marks what depends on ``time``/``frame`` (``Scene.animation``). A build of
an animated scene folds everything else into the kernels as always; what varies is read
from a parameter block of doubles the runtime hands every kernel
(``sdfc_rays.params``/``sdfc_points.params``, from ``sdfc_frame.params``). A slot is
one number; its value for a frame is computed on the host, in f64, camera-relative, by
the same functions that compute the folded constants (compiler/objects.py,
compiler/bounds.py), and rounded to the kernel's precision once, as folding does, so a
parameterized frame renders what the static build of that frame renders.

Which numbers are slots (``ParamLayout``, a function of the KernelInputs only, so a
cache hit knows its slots without building IR):

- a primitive that turns or changes size (``Animation.turning``): all its numbers (a
  sphere's centre and radius, a plane's normal and offset, a local frame's matrix,
  shift, scale and the shape's parameters), its matrix kept whole (no rotation is
  folded away);
- a primitive that only moves (of an object in ``Animation.objects``, not turning),
  and when the camera moves (``Animation.camera``) every other one: its camera-relative offset
  (a sphere's centre, a plane's offset, a local frame's shift); its rotation, scale and
  size stay folded. Objects that do not move share the slot of an offset with equal
  world coordinates (a row of columns has one x), as folding shares the constant;
- the bounding ball (centre, radius) of every cluster of the bounding hierarchy
  (compiler/bounds.py) that holds one of those objects, refitted per frame over the same
  clusters, so culling stays exact.

The kernels load the slots once, in their entry block, so the march loop sees them as
loop-invariant values.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Dict, List, Optional, Tuple

from sdfc.language.model import Csg, Primitive, Scene

from .bounds import LEAF_SIZE, build_hierarchy, merge_balls, node_ball, widen

#: What becomes of an object's numbers: all read from the block, or its offset only.
FULL, OFFSET = "full", "offset"


def _offset_keys(prim, plain: bool):
    """What the offset slots of an object that does not move depend on besides the
    camera (equal keys: equal values in every frame, computed by the same f64 steps)."""
    tr = prim.transform
    if prim.kind == "plane":
        return [("plane", tuple(tr.matrix), tr.scale, tuple(prim.params), tuple(tr.offset))]
    if prim.kind == "sphere" or plain:
        return [("axis", k, tr.offset[k]) for k in range(3)]
    m = tr.matrix
    return [("row", tuple(m[3 * k:3 * k + 3]), tuple(tr.offset)) for k in range(3)]


@dataclass(frozen=True)
class Slot:
    label: str  # what it holds, for `sdfc plan` and `sdfc ir` (e.g. "sphere1@turn.sdf:7 centre.x")
    numbers: Callable[[Scene], tuple]  # the frame's scene -> the numbers (f64) of this slot's primitive or ball
    k: int  # which of them is this slot's

    def value(self, scene: Scene) -> float:
        return self.numbers(scene)[self.k]


def _prim_at(node, path):
    for k in path:
        node = node.children[k]
    return node


def _prims(node, path=()):
    if isinstance(node, Primitive):
        yield path, node
    else:
        assert isinstance(node, Csg)
        for k, child in enumerate(node.children):
            yield from _prims(child, path + (k,))


class ParamLayout:
    """The slots of one build (see the module docstring). ``objects``: the KernelInputs'
    prepared objects (camera-relative at the sequence's reference frame); ``varying``:
    model indices of objects whose geometry varies; ``camera``: the camera moves."""

    def __init__(self, objects, camera, varying, turning, camera_moves: bool):
        from .objects import local_frame, plane_constants, sphere_constants

        self.slots: List[Slot] = []
        self.modes: Dict[int, str] = {}  # model object index -> FULL or OFFSET
        self.prim_slots: Dict[int, Tuple[str, tuple]] = {}  # id(reference prim) -> (mode, slot indices)
        self.ball_slots: Dict[tuple, tuple] = {}  # object indices of a cluster -> 4 slot indices
        varying, turning = frozenset(varying), frozenset(tuple(t) for t in turning)
        shared: Dict[tuple, int] = {}  # (placement key, component) -> slot
        for obj in objects:
            if obj.index not in varying and not camera_moves:
                continue
            for path, prim in _prims(obj.node):
                mode = FULL if (obj.index, path) in turning else OFFSET
                if self.modes.get(obj.index) != FULL:
                    self.modes[obj.index] = mode
                base = f"{obj.label}{''.join(f'.{k}' for k in path)}"

                def get(scene, i=obj.index, path=path):
                    return _prim_at(scene.objects[i].node, path), scene.camera.position

                if prim.kind == "sphere":
                    names = ("centre.x", "centre.y", "centre.z") + (("radius",) if mode == FULL else ())
                    fn = lambda sc, get=get: (lambda c_r: c_r[0] + (c_r[1],))(sphere_constants(*get(sc)))
                elif prim.kind == "plane":
                    names = (("normal.x", "normal.y", "normal.z") if mode == FULL else ()) + ("offset",)
                    fn = lambda sc, get=get: (lambda n_o: n_o[0] + (n_o[1],))(plane_constants(*get(sc)))
                    if mode == OFFSET:
                        fn = lambda sc, get=get: (plane_constants(*get(sc))[1],)
                elif mode == FULL:
                    from .shapes import constants as shape_constants  # the kind's f64 constants

                    names = tuple(f"m{k}" for k in range(9)) + ("shift.x", "shift.y", "shift.z", "scale") + tuple(
                        f"param{k}" for k in range(len(shape_constants(prim.kind, prim.params))))

                    def fn(sc, get=get, shape_constants=shape_constants):
                        p, cam = get(sc)
                        f = local_frame(p, cam)
                        return tuple(f.linear) + tuple(f.shift) + (f.scale,) + tuple(shape_constants(p.kind, p.params))
                else:
                    names = ("shift.x", "shift.y", "shift.z")
                    fn = lambda sc, get=get: tuple(local_frame(*get(sc)).shift)
                if prim.kind == "sphere" and mode == OFFSET:
                    fn = lambda sc, get=get: sphere_constants(*get(sc))[0]
                keys = [None] * len(names)
                if mode == OFFSET and obj.index not in varying:
                    keys = _offset_keys(prim, prim.kind not in ("sphere", "plane")
                                        and local_frame(prim, camera).plain)
                mine = []
                for k, name in enumerate(names):
                    if keys[k] is not None and keys[k] in shared:
                        mine.append(shared[keys[k]])
                        continue
                    mine.append(len(self.slots))
                    if keys[k] is not None:
                        shared[keys[k]] = len(self.slots)
                    self.slots.append(Slot(f"{base} {name}", fn, k))
                self.prim_slots[id(prim)] = (mode, tuple(mine))
        if self.modes and len(objects) > LEAF_SIZE:
            self._balls(build_hierarchy(objects, camera))

    def _balls(self, node) -> tuple:
        """Object indices under ``node``; slots for the balls of clusters holding a
        parameterized object (the root, never culled, has no ball)."""
        inside = tuple(o.index for o in node.objects)
        for child in node.children:
            inside += self._balls(child)
        if node.ball is not None and any(i in self.modes for i in inside):
            first = len(self.slots)

            def ball(sc, inside=inside):
                cam = sc.camera.position
                centre, radius = widen(merge_balls([node_ball(sc.objects[i].node, cam) for i in inside]))
                return (*centre, radius)

            for k, name in enumerate(("centre.x", "centre.y", "centre.z", "radius")):
                self.slots.append(Slot(f"cluster of {len(inside)} {name}", ball, k))
            self.ball_slots[tuple(sorted(inside))] = tuple(range(first, first + 4))
        return inside

    def __len__(self) -> int:
        return len(self.slots)

    def values(self, scene: Scene) -> List[float]:
        """The block for the frame whose scene is ``scene`` (f64, camera-relative): each
        primitive's or ball's numbers computed once, however many slots they fill."""
        numbers: Dict[int, tuple] = {}
        out = []
        for s in self.slots:
            got = numbers.get(id(s.numbers))
            if got is None:
                got = numbers[id(s.numbers)] = s.numbers(scene)
            out.append(float(got[s.k]))
        return out

    def describe(self) -> List[str]:
        full = sum(1 for m, _ in self.prim_slots.values() if m == FULL)
        moved = len(self.prim_slots) - full
        out = [f"{len(self.slots)} parameter slots ({8 * len(self.slots)} bytes per frame), loaded once per kernel call"]
        if full:
            out.append(f"{full} primitive(s) turn or change size: every number of theirs read from the block")
        if moved:
            out.append(f"{moved} primitive(s) read only their camera-relative offset from the block "
                       "(they or the camera move)")
        if self.ball_slots:
            out.append(f"{len(self.ball_slots)} bounding ball(s) refitted per frame")
        return out


def layout_of(inputs) -> Optional[ParamLayout]:
    """The parameter layout of a KernelInputs (None when nothing varies in the kernels)."""
    if inputs.animated is None:
        return None
    varying, turning, camera_moves = inputs.animated
    return ParamLayout(inputs.objects, inputs.camera, varying, turning, camera_moves)
