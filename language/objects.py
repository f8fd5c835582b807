"""``Objects``: a scene's objects, its primitives held as columns.

A scene of 10^5 shapes is mostly top-level primitives, and a Python object per shape
(a SceneObject, its Primitive, Transform and Span: four frozen dataclasses, ~6 us) is a
third of a budget of 2 s for loading and compiling it. So ``Scene.objects`` is this
sequence: every object whose node is a ``Primitive`` is also a row of ``PrimRows``
(its kind, numbers, transform, material and source line as arrays), and the stages
that touch every object of a big scene (the decider's counts, effect analysis, the
kernel cache key, object tables, bounds) read the rows. Indexing and iteration give
SceneObjects as ever: the ones the evaluator made, or, for rows the front end wrote
straight into columns (``written``: language/batch.py), made on first access, equal to
what the ordinary path would have made. CSG objects are only SceneObjects.

numpy is loaded only when columns are asked for: a small scene's render from the
kernel cache never imports it (tests/runtime/test_object_loader.py), so the counts
below are plain Python while no row was written as columns.
"""
from __future__ import annotations

from collections import Counter
from typing import Dict, Optional, Sequence

from .model import KINDS, Material, Primitive, SceneObject, Span, Transform
from .shapes import SHAPES

#: Numbers per row of ``PrimRows.params``: the largest arity of a kind (capsule's 7).
PARAM_WIDTH = max(s.arity for s in SHAPES.values())
#: From this many objects a scene's passes over every object read columns (``columnar``).
COLUMNAR_MIN = 2000
_PAD = [(0.0,) * (PARAM_WIDTH - k) for k in range(PARAM_WIDTH + 1)]  # params -> PARAM_WIDTH numbers
#: A kind's code in ``PrimRows.kind`` and ``Objects.kind_codes``: its index in KINDS
#: (the paper's order); a CSG object's code is CSG.
KIND_CODE = {k: i for i, k in enumerate(KINDS)}
CSG = len(KINDS)


class PrimRows:
    """The primitive objects of a scene as columns, one row each, in object order.

    ``index``: the object's index in the scene; ``kind``: its KIND_CODE; ``params``:
    ``Primitive.params`` padded with zeros to PARAM_WIDTH; ``offset``, ``matrix``,
    ``scale``: its Transform; ``material``: an index into ``Objects.materials``;
    ``file``, ``line``, ``col``, ``end_col``: its Span (``file`` indexes
    ``Objects.files``)."""

    __slots__ = ("index", "kind", "params", "offset", "matrix", "scale", "material", "file", "line", "col",
                 "end_col")
    FIELDS = __slots__

    def __init__(self, **columns):
        for name in self.FIELDS:
            setattr(self, name, columns[name])

    def __len__(self) -> int:
        return len(self.index)

    @classmethod
    def empty(cls) -> "PrimRows":
        return cls(**_empty_columns(0))

    @classmethod
    def concat(cls, parts) -> "PrimRows":
        import numpy as np

        parts = [p for p in parts if len(p)]
        if not parts:
            return cls.empty()
        if len(parts) == 1:
            return parts[0]
        return cls(**{name: np.concatenate([getattr(p, name) for p in parts]) for name in cls.FIELDS})

    #: The columns of a primitive's geometry (what the kernels read).
    GEOMETRY = ("index", "kind", "params", "offset", "matrix", "scale")

    def take(self, at, fields=None) -> "PrimRows":
        """The rows at positions ``at`` (an index array or a boolean mask); ``fields``:
        only these columns (the others None)."""
        fields = self.FIELDS if fields is None else fields
        return PrimRows(**{name: getattr(self, name)[at] if name in fields else None for name in self.FIELDS})


def _empty_columns(n: int) -> dict:
    import numpy as np

    return dict(index=np.zeros(n, np.int64), kind=np.zeros(n, np.int8), params=np.zeros((n, PARAM_WIDTH)),
                offset=np.zeros((n, 3)), matrix=np.zeros((n, 9)), scale=np.ones(n), material=np.zeros(n, np.int32),
                file=np.zeros(n, np.int32), line=np.zeros(n, np.int32), col=np.zeros(n, np.int32),
                end_col=np.zeros(n, np.int32))


class Objects(Sequence):
    """The scene's objects in file order (a read-only sequence of SceneObjects)."""

    __slots__ = ("written", "materials", "files", "names", "_items", "_rows", "_row_at", "_singles")

    def __init__(self, items: list, written: Optional[PrimRows] = None, materials: tuple = (), files: tuple = (),
                 names: Optional[Dict[int, str]] = None):
        self._items = items  # per object its SceneObject, or None: a written row not made yet
        self.written = written  # PrimRows of the objects written as columns (None: none)
        # Material per ``rows.material`` index, file name per ``rows.file`` index: the
        # written rows', extended by the made objects' when ``rows`` is first read (the
        # written rows' indices stay what they are)
        self.materials = materials
        self.files = files
        self.names = names or {}  # object index -> block name, for written rows that have one
        self._rows = None
        self._row_at = None
        self._singles = None

    @classmethod
    def of(cls, objects) -> "Objects":
        """``objects`` as Objects (as it is when it is one already)."""
        return objects if isinstance(objects, Objects) else cls(list(objects))

    # -- the sequence ----------------------------------------------------------------
    def __len__(self) -> int:
        return len(self._items)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return tuple(self[k] for k in range(*i.indices(len(self))))
        item = self._items[i]
        if item is None:
            if i < 0:
                i += len(self)
            item = self._items[i] = self._make(i)
        return item

    def __iter__(self):
        items = self._items
        for i, item in enumerate(items):
            yield item if item is not None else self[i]

    def __eq__(self, other) -> bool:  # as the tuple of its objects compares
        if isinstance(other, (Objects, tuple)):
            return len(self) == len(other) and tuple(self) == tuple(other)
        return NotImplemented

    def __hash__(self) -> int:
        return hash(tuple(self))

    def __repr__(self) -> str:
        return f"Objects({len(self)} objects, {self.n_written} written as columns)"

    def __reduce__(self):
        # written rows travel as arrays, not as the objects made of them since
        items = list(self._items)
        if self.written is not None:
            for i in self.written.index.tolist():
                items[i] = None
        return (Objects, (items, self.written, self.materials, self.files, self.names))

    # -- what every object's pass would compute --------------------------------------
    @property
    def n_written(self) -> int:
        return 0 if self.written is None else len(self.written)

    @property
    def columnar(self) -> bool:
        """Passes over every object read ``rows`` for the primitives: some were written
        as rows, or there are COLUMNAR_MIN objects or more (a loop's 10^5 shapes; below,
        plain Python, so a small scene's cached render never loads numpy)."""
        return bool(self.n_written) or len(self._items) >= COLUMNAR_MIN

    def singles(self):
        """(index, SceneObject) of the objects a pass visits one by one: every object,
        or, when ``columnar``, those that are not rows (CSG objects)."""
        if self._singles is None:
            if not self.columnar:
                self._singles = list(enumerate(self._items))
            else:
                at = self.row_at.tolist()
                self._singles = [(i, self[i]) for i, r in enumerate(at) if r < 0]
        return self._singles

    @property
    def kind_codes(self):
        """Per object its KIND_CODE (CSG for a CSG object), an int64 array."""
        import numpy as np

        codes = np.full(len(self._items), CSG, dtype=np.int64)
        codes[self.rows.index] = self.rows.kind
        return codes

    def kind_counts(self) -> Counter:
        """Objects per kind ('csg' for a CSG object): ``Counter(o.kind for o in objects)``."""
        counts = Counter(o.node.kind for _, o in self.singles())
        if self.columnar:
            import numpy as np

            for c, n in enumerate(np.bincount(self.rows.kind, minlength=CSG).tolist()):
                if n:
                    counts[KINDS[c]] += n
        return counts

    def material_users(self):
        """(material, index of the first object using it) per distinct material (by
        identity), in order of first use."""
        first = {}  # id -> (index, material)
        for i, o in self.singles():
            if id(o.material) not in first:
                first[id(o.material)] = (i, o.material)
        if self.columnar:
            import numpy as np

            rows = self.rows
            mats, at = np.unique(rows.material, return_index=True)
            for m, r in zip(mats.tolist(), at.tolist()):
                mat = self.materials[m]
                i = int(rows.index[r])
                if id(mat) not in first or first[id(mat)][0] > i:
                    first[id(mat)] = (i, mat)
        return [(m, i) for i, m in sorted(first.values(), key=lambda e: e[0])]

    def material_list(self) -> list:
        """Per object its Material (``[o.material for o in objects]``, no object made)."""
        out = [None if o is None else o.material for o in self._items]
        if self.n_written:
            mats = self.materials
            for i, m in zip(self.written.index.tolist(), self.written.material.tolist()):
                out[i] = mats[m]
        return out

    # -- columns ---------------------------------------------------------------------
    @property
    def rows(self) -> PrimRows:
        """Every primitive object as a row (written rows and the made ones), in object order."""
        if self._rows is None:
            import numpy as np

            written = self.n_written and frozenset(self.written.index.tolist())
            made = [(i, o) for i, o in enumerate(self._items)
                    if o is not None and type(o.node) is Primitive and not (written and i in written)]
            b = _RowLists(self)
            parts = [p for p in [b.rows(made)] + ([self.written] if self.written is not None else []) if len(p)]
            rows = PrimRows.concat(parts)
            if len(parts) > 1:
                rows = rows.take(np.argsort(rows.index, kind="stable"))
            self.materials, self.files = tuple(b.materials), tuple(b.files)  # before the rows that index them
            self._rows = rows
        return self._rows

    @property
    def row_at(self):
        """Per object its row in ``rows``, or -1 (a CSG object)."""
        if self._row_at is None:
            import numpy as np

            at = np.full(len(self._items), -1, dtype=np.int64)
            at[self.rows.index] = np.arange(len(self.rows))
            self._row_at = at
        return self._row_at

    def _make(self, i: int) -> SceneObject:
        import numpy as np

        w = self.written
        r = int(np.searchsorted(w.index, i))
        kind = KINDS[w.kind[r]]
        params = tuple(w.params[r, :SHAPES[kind].arity].tolist())
        transform = Transform(tuple(w.offset[r].tolist()), tuple(w.matrix[r].tolist()), float(w.scale[r]))
        span = Span(self.files[w.file[r]], int(w.line[r]), int(w.col[r]), int(w.end_col[r]))
        return SceneObject(Primitive(kind, params, transform, span), self.materials[w.material[r]],
                           self.names.get(i), span)


class _RowLists:
    """Rows of made primitive objects, a column at a time; material and file indices
    continue the written rows' (``Objects.materials``, ``files``)."""

    def __init__(self, objects: Objects):
        self.materials = list(objects.materials)
        self.files = list(objects.files)

    def rows(self, made) -> PrimRows:
        """PrimRows of ``made``: (index, SceneObject of a primitive) pairs, in order."""
        import numpy as np

        from .bounds import rows_of

        n = len(made)
        mat_at = {id(m): k for k, m in enumerate(self.materials)}
        file_at = {f: k for k, f in enumerate(self.files)}
        for _, o in made:
            if id(o.material) not in mat_at:
                mat_at[id(o.material)] = len(self.materials)
                self.materials.append(o.material)
            if o.span.file not in file_at:
                file_at[o.span.file] = len(self.files)
                self.files.append(o.span.file)
        pad = [(0.0,) * (PARAM_WIDTH - k) for k in range(PARAM_WIDTH + 1)]
        # two passes: every object's numbers in one row, its integers in another
        nums = rows_of([o.node.params + pad[len(o.node.params)] + o.node.transform.offset + o.node.transform.matrix
                        + (o.node.transform.scale,) for _, o in made], PARAM_WIDTH + 13)
        ints = np.array([(i, KIND_CODE[o.node.kind], mat_at[id(o.material)], file_at[o.span.file], o.span.line,
                          o.span.col, o.span.end_col) for i, o in made], dtype=np.int64).reshape(n, 7)
        return _packed_rows(nums, ints)


def _packed_rows(nums, ints) -> PrimRows:
    """PrimRows of packed rows: ``nums`` (n, PARAM_WIDTH + 13) the padded parameters,
    offset, matrix and scale; ``ints`` (n, 7) index, kind, material, file, line, col,
    end_col."""
    import numpy as np

    w = PARAM_WIDTH
    return PrimRows(index=ints[:, 0].copy(), kind=ints[:, 1].astype(np.int8), params=nums[:, :w].copy(),
                    offset=nums[:, w:w + 3].copy(), matrix=nums[:, w + 3:w + 12].copy(), scale=nums[:, w + 12].copy(),
                    material=ints[:, 2].astype(np.int32), file=ints[:, 3].astype(np.int32),
                    line=ints[:, 4].astype(np.int32), col=ints[:, 5].astype(np.int32),
                    end_col=ints[:, 6].astype(np.int32))


class ObjectsBuilder:
    """The evaluator's objects: SceneObjects appended one by one, and rows written as
    columns many at a time (``add_rows``, the front end's batch path)."""

    def __init__(self):
        self.items: list = []
        self.names: Dict[int, str] = {}
        self.materials: list = []
        self._material_at: Dict[int, int] = {}  # id(material) -> index (materials holds them)
        self.files: list = []
        self._file_at: Dict[str, int] = {}
        self._chunks: list = []  # PrimRows written, in order
        self._py = None  # rows appended one by one since the last chunk: (numbers, integers)

    def __len__(self) -> int:
        return len(self.items)

    def __bool__(self) -> bool:
        return bool(self.items)

    def append(self, obj: SceneObject):
        self.items.append(obj)

    def append_row(self, kind: str, params: tuple, transform: Transform, material: Material, name, span: Span):
        """A primitive object as a row, no SceneObject made (the evaluator's, for a big
        scene: ``columnar``); kept in lists until ``build`` or the next ``add_rows``."""
        i = len(self.items)
        self.items.append(None)
        if name is not None:
            self.names[i] = name
        if self._py is None:
            self._py = ([], [])
        nums, ints = self._py
        nums.append(params + _PAD[len(params)] + transform.offset + transform.matrix + (transform.scale,))
        ints.append((i, KIND_CODE[kind], self.material_index(material), self.file_index(span.file), span.line,
                     span.col, span.end_col))

    def _flush(self):
        """The rows appended one by one since the last chunk, as a chunk."""
        if self._py is None:
            return
        import numpy as np

        from .bounds import rows_of

        nums, ints = self._py
        self._py = None
        self._chunks.append(_packed_rows(rows_of(nums, PARAM_WIDTH + 13),
                                         np.array(ints, dtype=np.int64).reshape(len(ints), 7)))

    def file_index(self, file: str) -> int:
        k = self._file_at.get(file)
        if k is None:
            k = self._file_at[file] = len(self.files)
            self.files.append(file)
        return k

    def material_index(self, m: Material) -> int:
        k = self._material_at.get(id(m))
        if k is None:
            k = self._material_at[id(m)] = len(self.materials)
            self.materials.append(m)
        return k

    def add_rows(self, kind, params, offset, matrix, scale, material, file: str, line, col, end_col,
                 names: Optional[Dict[int, str]] = None):
        """n primitive objects at once, appended in row order: numpy arrays of n rows
        each (``material``: indices from ``material_index``); ``names``: row -> name."""
        import numpy as np

        self._flush()
        n = len(kind)
        start = len(self.items)
        self.items.extend([None] * n)
        for r, name in (names or {}).items():
            self.names[start + r] = name
        at = self.file_index(file)
        self._chunks.append(PrimRows(
            index=np.arange(start, start + n, dtype=np.int64), kind=np.asarray(kind, np.int8),
            params=np.asarray(params, np.float64).reshape(n, PARAM_WIDTH),
            offset=np.asarray(offset, np.float64).reshape(n, 3), matrix=np.asarray(matrix, np.float64).reshape(n, 9),
            scale=np.asarray(scale, np.float64).reshape(n), material=np.asarray(material, np.int32),
            file=np.full(n, at, np.int32), line=np.asarray(line, np.int32),
            col=np.asarray(col, np.int32), end_col=np.asarray(end_col, np.int32)))

    def build(self) -> Objects:
        self._flush()
        if not self._chunks:
            return Objects(self.items)
        return Objects(self.items, PrimRows.concat(self._chunks), tuple(self.materials), tuple(self.files),
                       dict(self.names))


def rows_of_nodes(indices, nodes) -> PrimRows:
    """PrimRows of primitives given as nodes (material, file and line left 0)."""
    return _RowLists(Objects([])).rows([(i, SceneObject(node, _NO_MATERIAL, None, node.span))
                                        for i, node in zip(indices, nodes)])


_NO_MATERIAL = Material("", (0.0, 0.0, 0.0))


def distinct_rows(a):
    """(distinct rows of the 2-d float64 array ``a``, per row the index of its distinct
    row), for computing a pure function of a row once per distinct row: rows are
    distinct by their bytes (so 0.0 and -0.0 apart, which only costs a second call), and
    one repeated row (a generated scene's radius) costs no sort."""
    import numpy as np

    a = np.ascontiguousarray(a, dtype=np.float64)
    bits = a.view(np.uint64)
    if len(a) == 0 or (bits == bits[0]).all():
        return a[:1], np.zeros(len(a), dtype=np.int64)
    keys = a.view(np.dtype((np.void, 8 * a.shape[1]))).reshape(-1)
    _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    return a[first], inverse.reshape(-1)
