"""Effect analysis: which effects this scene needs, each with the source that requires it.

A pass from the scene model to ``Effects``. Code generation and the runtime variant
include only what is listed here; everything else is absent from the code, not skipped
at run time. Every decision keeps a human reason ("reflections: material chrome,
a.sdf:12, reflection 0.5") for ``sdfc plan``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Tuple

from sdfc.language.model import KINDS, Csg, Scene, primitives


@dataclass(frozen=True)
class Effect:
    name: str
    on: bool
    reason: str


@dataclass(frozen=True)
class Effects:
    shadows: bool
    specular: bool
    reflections: bool
    reflection_depth: int  # depth the code supports (0 when nothing reflects)
    kinds: Tuple[str, ...]
    rotated: int  # objects that need a matrix multiply
    csg: bool
    smooth: bool
    lights: int
    samples: int
    f64: bool
    report: Tuple[Effect, ...]

    @property
    def runtime_flags(self) -> int:
        """SDFC_FX_* bits of runtime/sdfc_abi.h."""
        return (1 if self.shadows else 0) | (2 if self.specular else 0) | (4 if self.reflections else 0)


def _where(span) -> str:
    return f"{span.file}:{span.line}" if span.line > 0 else "(no source)"


def analyze(scene: Scene) -> Effects:
    s = scene.settings
    rep = []
    mats = {}
    for o in scene.objects:
        mats.setdefault(o.material.name, o.material)
    refl = [m for m in mats.values() if m.reflection > 0]
    if refl and s.reflection_depth > 0:
        m = refl[0]
        rep.append(Effect("reflections", True,
                          f"material {m.name}, {_where(m.span)}, reflection {m.reflection:g}"
                          + (f" (+{len(refl) - 1} more)" if len(refl) > 1 else "")
                          + f"; depth {s.reflection_depth}"))
    elif refl:
        rep.append(Effect("reflections", False, "reflection_depth is 0"))
    else:
        rep.append(Effect("reflections", False, "no material has reflection > 0"))
    reflections = bool(refl) and s.reflection_depth > 0
    # In the paper's model the highlight is weighted by ks = reflection.
    if refl:
        m = refl[0]
        rep.append(Effect("specular", True, f"material {m.name}, {_where(m.span)}, ks {m.reflection:g}, shininess {m.shininess:g}"))
    else:
        rep.append(Effect("specular", False, "no material has ks = reflection > 0"))
    casting = [l for l in scene.lights if l.shadows]
    if casting:
        rep.append(Effect("shadows", True, f"{len(casting)} of {len(scene.lights)} lights cast shadows, first at {_where(casting[0].span)}"))
    else:
        rep.append(Effect("shadows", False, "no light casts shadows" if scene.lights else "no lights"))
    kinds = []
    rotated = 0
    csg = smooth = False
    for o in scene.objects:
        if isinstance(o.node, Csg):
            csg = True
        for prim in primitives(o.node):
            if prim.kind not in kinds:
                kinds.append(prim.kind)
            if prim.kind in ("box", "boxframe", "torus") and prim.transform.rotated:
                rotated += 1
        stack = [o.node]
        while stack:
            n = stack.pop()
            if isinstance(n, Csg):
                smooth |= n.op == "smooth_union"
                stack.extend(n.children)
    kinds_sorted = tuple(k for k in KINDS if k in kinds)
    rep.append(Effect("shape kinds", True, ", ".join(kinds_sorted) or "none"))
    absent = [k for k in KINDS if k not in kinds]
    if absent:
        rep.append(Effect("shape kinds absent", False, ", ".join(absent)))
    rep.append(Effect("rotations", rotated > 0, f"{rotated} object(s) need a matrix"))
    rep.append(Effect("csg", csg, "CSG nodes present" if csg else "no CSG"))
    rep.append(Effect("smooth operators", smooth, "smooth_union present" if smooth else "none"))
    rep.append(Effect("lights", bool(scene.lights), f"{len(scene.lights)}"))
    rep.append(Effect("supersampling", s.samples > 1, f"{s.samples}x{s.samples} {s.pattern}"))
    rep.append(Effect("f64", s.precision == "f64", f"precision {s.precision}"))
    return Effects(
        shadows=bool(casting), specular=bool(refl), reflections=reflections,
        reflection_depth=s.reflection_depth if reflections else 0,
        kinds=kinds_sorted, rotated=rotated, csg=csg, smooth=smooth,
        lights=len(scene.lights), samples=s.samples, f64=s.precision == "f64",
        report=tuple(rep),
    )
