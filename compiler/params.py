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

- an object whose geometry varies (``Animation.objects``): all its numbers (a sphere's
  centre and radius, a plane's normal and offset, a local frame's matrix, shift, scale
  and the shape's parameters), its matrix kept whole (no rotation is folded away);
- when the camera moves (``Animation.camera``), every other object's camera-relative
  offset (a sphere's centre, a plane's offset, a local frame's shift); its rotation,
  scale and size stay folded;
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


@dataclass(frozen=True)
class Slot:
    label: str  # what it holds, for `sdfc plan` and `sdfc ir` (e.g. "sphere1@turn.sdf:7 centre.x")
    value: Callable[[Scene], float]  # the frame's scene -> this slot's number (f64)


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

    def __init__(self, objects, camera, varying, camera_moves: bool):
        from .objects import local_frame, plane_constants, sphere_constants

        self.slots: List[Slot] = []
        self.modes: Dict[int, str] = {}  # model object index -> FULL or OFFSET
        self.prim_slots: Dict[int, Tuple[str, tuple]] = {}  # id(reference prim) -> (mode, slot indices)
        self.ball_slots: Dict[tuple, tuple] = {}  # object indices of a cluster -> 4 slot indices
        varying = frozenset(varying)
        for obj in objects:
            mode = FULL if obj.index in varying else (OFFSET if camera_moves else None)
            if mode is None:
                continue
            self.modes[obj.index] = mode
            for path, prim in _prims(obj.node):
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
                    names = tuple(f"m{k}" for k in range(9)) + ("shift.x", "shift.y", "shift.z", "scale") + tuple(
                        f"param{k}" for k in range(len(prim.params)))

                    def fn(sc, get=get):
                        p, cam = get(sc)
                        f = local_frame(p, cam)
                        return tuple(f.linear) + tuple(f.shift) + (f.scale,) + tuple(p.params)
                else:
                    names = ("shift.x", "shift.y", "shift.z")
                    fn = lambda sc, get=get: tuple(local_frame(*get(sc)).shift)
                if prim.kind == "sphere" and mode == OFFSET:
                    fn = lambda sc, get=get: sphere_constants(*get(sc))[0]
                first = len(self.slots)
                for k, name in enumerate(names):
                    self.slots.append(Slot(f"{base} {name}", lambda sc, fn=fn, k=k: fn(sc)[k]))
                self.prim_slots[id(prim)] = (mode, tuple(range(first, len(self.slots))))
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
                return widen(merge_balls([node_ball(sc.objects[i].node, cam) for i in inside]))

            for k, name in enumerate(("centre.x", "centre.y", "centre.z", "radius")):
                self.slots.append(Slot(f"cluster of {len(inside)} {name}",
                                       lambda sc, ball=ball, k=k: ball(sc)[0][k] if k < 3 else ball(sc)[1]))
            self.ball_slots[tuple(sorted(inside))] = tuple(range(first, first + 4))
        return inside

    def __len__(self) -> int:
        return len(self.slots)

    def values(self, scene: Scene) -> List[float]:
        """The block for the frame whose scene is ``scene`` (f64, camera-relative)."""
        return [float(s.value(scene)) for s in self.slots]

    def describe(self) -> List[str]:
        full = sum(1 for m in self.modes.values() if m == FULL)
        moved = len(self.modes) - full
        out = [f"{len(self.slots)} parameter slots ({8 * len(self.slots)} bytes per frame), loaded once per kernel call"]
        if full:
            out.append(f"{full} object(s) with varying geometry: every number read from the block")
        if moved:
            out.append(f"{moved} object(s) read their camera-relative offset from the block (the camera moves)")
        if self.ball_slots:
            out.append(f"{len(self.ball_slots)} bounding ball(s) refitted per frame")
        return out


def layout_of(inputs) -> Optional[ParamLayout]:
    """The parameter layout of a KernelInputs (None when nothing varies in the kernels)."""
    if inputs.animated is None:
        return None
    varying, camera_moves = inputs.animated
    return ParamLayout(inputs.objects, inputs.camera, varying, camera_moves)
