"""The scene's objects as the kernels read them: ``KernelObject``s in the paper's kind order.

Apart from the emission (compiler/objects.py) and without llvmlite, so the kernel
cache's key (compiler/codegen.py ``KernelInputs``) is computed on a cache hit without
loading the code generator.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

from sdfc.language.model import KINDS, Node, Scene

_KIND_RANK = {k: i for i, k in enumerate(KINDS)}


@dataclass(frozen=True, init=False)
class KernelObject:
    index: int  # index into scene.objects (material table, hit id)
    kind: str  # primitive kind or "csg"
    node: Node
    label: str  # e.g. "sphere@easy.sdf:12", used for IR value names

    def __init__(self, index: int, kind: str, node: Node, label: str):
        # the fields in one write, not four frozen setattr calls: 10^5 objects are
        # made per cold compile of a big scene (0.3 -> 0.15 s here)
        self.__dict__.update(index=index, kind=kind, node=node, label=label)


def label_of(obj, index: int, _files=None) -> str:
    """``_files``: a dict of file names already cut to their last component."""
    span = obj.span
    if span.line > 0:
        base = _files.get(span.file) if _files is not None else None
        if base is None:
            base = span.file.rsplit('/', 1)[-1]
            if _files is not None:
                _files[span.file] = base
        where = f"{base}:{span.line}"
    else:
        where = f"#{index}"
    return f"{obj.name or obj.node.kind}{index}@{where}"


def ir_name(label: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "._@:" else "_" for ch in label)


class KernelObjects(Sequence):
    """The scene's objects in kind order as KernelObjects, each made on first access:
    a big scene's table rows are read as columns (``columns``) and never become one."""

    def __init__(self, scene_objects, order):
        self.scene_objects = scene_objects  # language/objects.py Objects
        self.order = order  # object index at each position (a list, or an int64 array)
        self._made = {}
        self._files = {}

    def __len__(self) -> int:
        return len(self.order)

    def __getitem__(self, k):
        if isinstance(k, slice):
            return tuple(self[j] for j in range(*k.indices(len(self))))
        if k < 0:
            k += len(self)
        if not 0 <= k < len(self):
            raise IndexError("KernelObjects index out of range")
        obj = self._made.get(k)
        if obj is None:
            i = int(self.order[k])
            o = self.scene_objects[i]
            obj = self._made[k] = KernelObject(i, o.node.kind, o.node, label_of(o, i, self._files))
        return obj

    def __iter__(self):
        for k in range(len(self.order)):
            yield self[k]

    def __eq__(self, other) -> bool:  # as the tuple of its objects compares
        if isinstance(other, (KernelObjects, tuple)):
            return len(self) == len(other) and tuple(self) == tuple(other)
        return NotImplemented

    __hash__ = None  # compared by value, never a key

    def __repr__(self) -> str:
        return f"KernelObjects({len(self)})"

    def kind_counts(self):
        """Objects per kind, as ``Counter(o.kind for o in self)``."""
        return self.scene_objects.kind_counts()

    def columns(self):
        """(positions, rows): the primitive objects' positions in this order (int64) and
        their language/objects.py PrimRows, row k being position k's object."""
        import numpy as np

        from sdfc.language.objects import PrimRows

        objs = self.scene_objects
        order = np.asarray(self.order, dtype=np.int64)
        at = objs.row_at[order]
        positions = np.flatnonzero(at >= 0)
        return positions, objs.rows.take(at[positions], PrimRows.GEOMETRY)


def prepare_objects(scene: Scene) -> KernelObjects:
    """Scene objects in kind order (the paper's tie-break order), then file order."""
    objs = scene.objects
    if objs.columnar:  # a big scene: sorted as arrays, no object made
        import numpy as np

        return KernelObjects(objs, np.argsort(objs.kind_codes, kind="stable"))
    by_kind = {}  # kind -> object indices in file order; then the kinds in rank order
    for i, o in enumerate(objs):
        kind = o.node.kind  # SceneObject.kind
        group = by_kind.get(kind)
        if group is None:
            by_kind[kind] = [i]
        else:
            group.append(i)
    return KernelObjects(objs, [i for k in sorted(by_kind, key=lambda k: _KIND_RANK.get(k, len(KINDS)))
                                for i in by_kind[k]])


class Subset(Sequence):
    """The objects of a KernelObjects (or any sequence) at some positions, made on access."""

    def __init__(self, objects, positions):
        self.objects, self.positions = objects, positions

    def __len__(self) -> int:
        return len(self.positions)

    def __getitem__(self, k):
        if isinstance(k, slice):
            return tuple(self[j] for j in range(*k.indices(len(self))))
        return self.objects[int(self.positions[k])]


def object_columns(objects):
    """(positions, rows) of a sequence of KernelObjects: the positions of its primitive
    objects (int64) and their language/objects.py PrimRows in that order. Columns of the
    scene's for KernelObjects (no object made); made from the nodes for any other."""
    if isinstance(objects, KernelObjects):
        return objects.columns()
    import numpy as np

    from sdfc.language.model import Primitive
    from sdfc.language.objects import rows_of_nodes

    positions = [k for k, o in enumerate(objects) if type(o.node) is Primitive]
    return (np.array(positions, dtype=np.int64),
            rows_of_nodes([objects[k].index for k in positions], [objects[k].node for k in positions]))


def object_count(objects) -> int:
    """One more than the largest object index in ``objects`` (the scene's object count)."""
    if isinstance(objects, KernelObjects):
        return len(objects.scene_objects)
    return max((o.index for o in objects), default=-1) + 1
