"""The scene's objects as the kernels read them: ``KernelObject``s in the paper's kind order.

Apart from the emission (compiler/objects.py) and without llvmlite, so the kernel
cache's key (compiler/codegen.py ``KernelInputs``) is computed on a cache hit without
loading the code generator.
"""
from __future__ import annotations

from dataclasses import dataclass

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


def prepare_objects(scene: Scene):
    """Scene objects in kind order (the paper's tie-break order), then file order."""
    files = {}
    by_kind = {}  # kind -> objects in file order; then the kinds in rank order
    for i, o in enumerate(scene.objects):
        kind = o.node.kind  # SceneObject.kind
        obj = KernelObject(i, kind, o.node, label_of(o, i, files))
        group = by_kind.get(kind)
        if group is None:
            by_kind[kind] = [obj]
        else:
            group.append(obj)
    return tuple(o for k in sorted(by_kind, key=lambda k: _KIND_RANK.get(k, len(KINDS))) for o in by_kind[k])
