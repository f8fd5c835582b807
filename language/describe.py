"""The evaluated scene model as readable text (``sdfc dump``): what the compiler receives.

Every element shows its values, its resolved transform and the source line it came
from, so a surprise in a render can be traced to the script. ``exact`` prints floats
with ``repr`` instead of 6 significant digits.
"""
from __future__ import annotations

from dataclasses import fields
from typing import List

from .model import IDENTITY, OP_PARAM, Csg, Scene, Settings, Span, Transform
from .shapes import SHAPES


def describe_scene(scene: Scene, exact: bool = False) -> str:
    return _Describer(exact).scene(scene)


class _Describer:
    def __init__(self, exact: bool):
        self.exact = exact
        self.lines: List[str] = []

    def num(self, x) -> str:
        if isinstance(x, int) and not isinstance(x, bool):
            return str(x)
        return repr(x) if self.exact else f"{x:.6g}"

    def vec(self, v) -> str:
        return "(" + ", ".join(self.num(c) for c in v) + ")"

    @staticmethod
    def where(span: Span) -> str:
        return f"[{span.file}:{span.line}]" if span.line > 0 else ""

    def add(self, depth: int, text: str, span: Span = None):
        line = "  " * depth + text
        if span is not None and span.line > 0:
            line = f"{line:<72} {self.where(span)}"
        self.lines.append(line.rstrip())

    def scene(self, s: Scene) -> str:
        self.add(0, f"scene {s.source}")
        cam = s.camera
        self.add(0, f"camera  position {self.vec(cam.position)}  rotation {self.vec(cam.rotation)}  "
                    f"fov {self.num(cam.fov)}", cam.span)
        self.add(0, "settings", s.settings.span)
        for f in fields(Settings):
            if f.name != "span":
                v = getattr(s.settings, f.name)
                shown = self.vec(v) if isinstance(v, tuple) else (v if isinstance(v, str) else self.num(v))
                self.add(1, f"{f.name:<17} {shown}")
        self.add(0, f"materials ({len(s.materials)})")
        for m in s.materials:
            self.add(1, f"{m.name:<12} color {self.vec(m.color)}  reflection {self.num(m.reflection)}  "
                        f"shininess {self.num(m.shininess)}" + (f"  ao {self.num(m.ao)}" if m.ao else ""), m.span)
        self.add(0, f"lights ({len(s.lights)})")
        for i, light in enumerate(s.lights):
            self.add(1, f"#{i}  position {self.vec(light.position)}  emission {self.vec(light.emission)}"
                        f"{'' if light.shadows else '  no shadows'}"
                        f"{f'  softness {self.num(light.softness)}' if light.softness else ''}", light.span)
        self.add(0, f"objects ({len(s.objects)})")
        for i, obj in enumerate(s.objects):
            name = f" '{obj.name}'" if obj.name else ""
            self.node(obj.node, 1, f"#{i}{name}  ", f"  material {obj.material.name}")
        if s.warnings:
            self.add(0, f"warnings ({len(s.warnings)})")
            for w in s.warnings:
                self.add(1, w.splitlines()[0])
        return "\n".join(self.lines) + "\n"

    def node(self, node, depth: int, head: str = "", tail: str = ""):
        if isinstance(node, Csg):
            radius = f"  {OP_PARAM[node.op]} {self.num(node.radius)}" if node.op in OP_PARAM else ""
            if node.op == "repeat":
                p = node.params
                lim = "none" if min(p[16:19]) < 0 else self.vec(p[16:19])
                radius = f"  cell {self.vec(p[13:16])}  limit {lim}  origin {self.vec(p[0:3])}  scale {self.num(p[12])}"
            if node.op in ("twist", "bend"):
                p = node.params
                radius = f"  rate {self.num(p[13])} rad/unit  origin {self.vec(p[0:3])}  scale {self.num(p[12])}"
            self.add(depth, f"{head}{node.op}{radius}{tail}", node.span)
            for child in node.children:
                self.node(child, depth + 2)
            return
        params = "  ".join(f"{n} {self.vec(v) if isinstance(v, tuple) else self.num(v)}"
                           for n, v in SHAPES[node.kind].values(node.params).items())
        self.add(depth, f"{head}{node.kind}  {params}{tail}", node.span)
        self.add(depth + 2, self.transform(node.transform))

    def transform(self, t: Transform) -> str:
        if t.matrix == IDENTITY:
            matrix = "identity"
        else:
            rows = (t.matrix[0:3], t.matrix[3:6], t.matrix[6:9])
            matrix = "[" + "; ".join(" ".join(self.num(x) for x in r) for r in rows) + "]"
        return f"offset {self.vec(t.offset)}  scale {self.num(t.scale)}  matrix {matrix}"
