"""Run a parsed script once and produce the closed scene model.

This is where names, loops, includes, groups and materials disappear: the output is a
``Scene`` whose objects carry fully resolved transforms (see ``transforms``). Every
value is type- and range-checked on the way (``checks``), with the span of the text it
came from; inside loops, messages name the loop variables' values.

Rules it enforces beyond the grammar:

- ``camera`` and ``render`` only at the top level (also of an included file that is
  itself included at the top level), at most once each;
- a plain group flattens into its leaves; a CSG block becomes one object whose material
  is its own, else its first shape's (a group inside a CSG is the union of its shapes);
- a shape's material is its own, else the nearest enclosing group's; none is an error;
- at most ``MAX_OBJECTS`` shapes and lights and ``MAX_ITERATIONS`` loop iterations,
  ``MAX_WORK`` units of work in all (statements, blocks and operators, weighted by
  their cost and repeated by loops and includes: about 3 s of CPU),
  ``MAX_INCLUDES`` include statements run in all and ``MAX_NESTING`` levels of groups,
  CSG blocks, loops and includes across files, so no script can make the front end run
  for long or exhaust the stack.

Include policy (scripts from strangers): an included file must be a regular file of at
most ``files.MAX_SCRIPT_BYTES`` whose real path (symbolic links resolved) lies under the
main script's folder or under one of the ``include_path`` folders (``--include-path
DIR``); anything else is refused before it is opened, so no error shows another file's
text.
"""
from __future__ import annotations

import gc
import os
import sys
from dataclasses import dataclass, replace
from typing import Dict, List, NamedTuple, Optional

from . import checks
from .blocks import BOOL, INT, MATERIAL, NUM, PROPS, REQUIRED, SHAPE_PARAMS, VEC
from .checks import Problem
from .errors import SdfcError, did_you_mean, format_diagnostic
from .expressions import CONSTANTS, FUNCTIONS, ExprEvaluator, Scope, type_name
from .lexer import Source
from .model import (
    Camera, Csg, Light, Material, Primitive, Scene, SceneObject, Settings, Span,
)
from .parser import parse
from .syntax import Block, Const, For, Include, Let, Node, Word
from .transforms import ZERO, Frame, child_frame, frame_scale, look_at_rotation, place, place_point

MAX_OBJECTS = 100_000
MAX_ITERATIONS = 1_000_000
MAX_INCLUDE_DEPTH = 64
MAX_INCLUDES = 10_000
MAX_WORK = 6_000_000
#: Work units (about 0.6 us of CPU each): an operator 2, a statement 4, a block 24 more,
#: a shape another 24 (100,000 shapes: 5.2 million), an include 20 more (a path lookup).
_OPERATOR, _STATEMENT, _BLOCK, _SHAPE, _INCLUDE = 2, 4, 24, 24, 20
MAX_NESTING = 200

_CAMERA_DEFAULTS = Camera()
_PYTHON_TYPE = {NUM: float, INT: float, VEC: tuple, BOOL: bool}  # MATERIAL and WORD are not values


@dataclass
class _Context:
    """Where a statement is evaluated."""

    scope: Scope
    src: Source
    frame: Frame = None
    material: Optional[Material] = None  # inherited from the enclosing group
    csg: Optional[list] = None  # the _Parts of the enclosing CSG block
    where: Optional[str] = None  # None at the top level, else "a group", "a loop", ...

    def inner(self, **changes) -> "_Context":
        return replace(self, scope=Scope(self.scope), **changes)


class _Part(NamedTuple):
    """One child of a CSG block, on its way to becoming part of one object."""

    node: object  # Primitive or Csg
    material: Optional[Material]  # its own, else inherited
    sites: tuple  # (Material, Source, start, end) of every 'material' given inside it


_MAX = checks.MAX_MAGNITUDE


def _representable(v) -> bool:
    if type(v) is tuple:
        return -_MAX <= v[0] <= _MAX and -_MAX <= v[1] <= _MAX and -_MAX <= v[2] <= _MAX
    return -_MAX <= v <= _MAX


def _same_material(a: Material, b: Material) -> bool:
    return (a.color, a.reflection, a.shininess) == (b.color, b.reflection, b.shininess)


def evaluate_source(src: Source, include_path=()) -> Scene:
    """The scene of a script. Includes may read files under the script's folder and
    under the folders of ``include_path`` (see the module's include policy)."""
    # The front end allocates many small acyclic objects (tokens, nodes, model values);
    # the cyclic garbage collector would only rescan them, at ~7% of the run time.
    enabled = gc.isenabled()
    gc.disable()
    # Nesting is bounded (parser.MAX_DEPTH per file, MAX_NESTING across includes), to
    # depths that need more than Python's default 1,000 frames in the worst case;
    # Python-to-Python calls do not use the C stack (3.11+), so a higher limit is safe.
    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 6000))
    try:
        return _Evaluator(src, include_path).run()
    finally:
        sys.setrecursionlimit(limit)
        if enabled:
            gc.enable()


class _Evaluator:
    def __init__(self, src: Source, include_path=()):
        self.main = src
        main_dir = os.path.dirname(src.path) if not src.path.startswith("<") else ""
        self.roots = [os.path.realpath(main_dir or ".")] + [os.path.realpath(str(d)) for d in include_path]
        self.n_includes = 0
        self.work = 0
        self.nesting = 0
        self.exprs = ExprEvaluator(self.loop_context)
        self.loops: List[tuple] = []  # (name, value) of the running loops, outermost first
        self.camera: Optional[Camera] = None
        self.settings: Optional[Settings] = None
        self.lights: List[Light] = []
        self.objects: List[SceneObject] = []
        self.materials: Dict[tuple, Material] = {}  # value key -> the model's material
        self.canonical: Dict[int, tuple] = {}  # id(evaluated material) -> (it, the model's material)
        self.names_used: Dict[str, int] = {}  # material name -> how many distinct values
        self.declared: List[tuple] = []  # (name, Source, start, end) declared in the main file
        self.referenced: set = set()  # material names some 'material NAME' refers to
        self.warnings: Dict[str, None] = {}  # formatted, deduplicated, in order
        self.n_objects = 0
        self.n_iterations = 0
        self.including: List[str] = []  # real paths of the files being evaluated
        self.parsed: Dict[str, tuple] = {}  # real path -> (Source, statements)

    # -- diagnostics -----------------------------------------------------------------

    def loop_context(self) -> str:
        if not self.loops:
            return ""
        return " (when " + ", ".join(f"{name} = {value}" for name, value in self.loops) + ")"

    def error(self, src: Source, start: int, end: int, message: str) -> SdfcError:
        return src.error(message + self.loop_context(), start, end)

    def warn(self, src: Source, start: int, end: int, message: str):
        text = format_diagnostic("warning", message, src.span(start, end), src.text)
        self.warnings[text] = None

    @staticmethod
    def where(span: Span, ctx: _Context) -> str:
        """'line 3' in the current file, else 'other.sdf:3'."""
        return f"line {span.line}" if span.file == ctx.src.path else f"{span.file}:{span.line}"

    def warn_file(self, message: str):
        """A warning about the whole scene, with no one place in the file."""
        self.warnings[f"{self.main.path}: warning: {message}"] = None

    # -- driver ----------------------------------------------------------------------

    def run(self) -> Scene:
        src = self.main
        self.including.append(os.path.realpath(src.path))
        statements = parse(src)
        self.statements(statements, _Context(Scope(), src))
        return self.finish()

    def finish(self) -> Scene:
        src = self.main
        top = Span(src.path, 1, 1, 2)
        if self.camera is None:
            self.warn_file("the scene has no camera; using one at the origin looking down -z")
            self.camera = Camera(span=top)
        if self.settings is None:
            self.settings = Settings(span=top)
        if not self.lights:
            self.warn_file("the scene has no lights; with no ambient term the image will be black")
        if not self.objects:
            self.warn_file("the scene has no objects")
        for name, msrc, start, end in self.declared:
            if name not in self.referenced:
                self.warn(msrc, start, end, f"material '{name}' is never used")
        return Scene(
            self.camera, self.settings, tuple(self.materials.values()), tuple(self.lights),
            tuple(self.objects), source=src.path, warnings=tuple(self.warnings),
        )

    def statements(self, nodes: List[Node], ctx: _Context):
        self.work += _STATEMENT * len(nodes)
        if self.work + _OPERATOR * self.exprs.ops > MAX_WORK and nodes:
            raise self.error(ctx.src, nodes[0].start, nodes[0].end,
                             f"the script is too much work to evaluate (over the budget of {MAX_WORK:,} "
                             "units: statements, blocks and operators, repeated by loops and includes)")
        for node in nodes:
            t = type(node)
            if t is Block:
                self.work += _BLOCK
                self.block(node, ctx)
            elif t is Let:
                self.let(node, ctx)
            elif t is For:
                self.for_loop(node, ctx)
            else:
                self.include(node, ctx)

    # -- names -----------------------------------------------------------------------

    def define(self, table: str, name: str, value, ctx: _Context, start: int, end: int):
        if table == "values" and (name in CONSTANTS or name in FUNCTIONS):
            raise self.error(ctx.src, start, end, f"'{name}' is built in and cannot be redefined")
        entries = getattr(ctx.scope, table)
        previous = entries.get(name)
        if previous is not None:
            at = self.where(previous[1].span(previous[2], previous[3]), ctx)
            raise self.error(ctx.src, start, end, f"'{name}' is already defined in this scope (at {at})")
        entries[name] = (value, ctx.src, start, end)

    def let(self, node: Let, ctx: _Context):
        value = self.exprs.value(node.value, ctx.scope, ctx.src)
        self.define("values", node.name, value, ctx, node.start, node.end)

    # -- loops and includes ----------------------------------------------------------

    def whole(self, node: Node, ctx: _Context, what: str) -> int:
        v = self.exprs.value(node, ctx.scope, ctx.src)
        if type(v) is not float:
            raise self.error(ctx.src, node.start, node.end, f"{what} must be a number, got {type_name(v)}")
        if v != int(v):
            raise self.error(ctx.src, node.start, node.end, f"{what} must be a whole number, got {checks.num(v)}")
        return int(v)

    def for_loop(self, node: For, ctx: _Context):
        low = self.whole(node.low, ctx, "the start of a loop range")
        high = self.whole(node.high, ctx, "the end of a loop range")
        count = high - low
        if count <= 0:
            self.warn(ctx.src, node.start, node.end, f"this loop runs zero times ({low}..{high} is empty)")
            return
        if self.n_iterations + count > MAX_ITERATIONS:
            raise self.error(ctx.src, node.start, node.end,
                             f"this loop runs {count} times; loops may run at most {MAX_ITERATIONS:,} times in all")
        objects0, iterations0 = self.n_objects, self.n_iterations
        self.nest(ctx, node)
        inner = ctx.inner(where=ctx.where or "a loop")
        for i in range(low, high):
            inner.scope = Scope(ctx.scope)
            inner.scope.values[node.var] = (float(i), ctx.src, node.var_start, node.var_end)
            self.loops.append((node.var, i))
            self.statements(node.body, inner)
            self.loops.pop()
            self.n_iterations += 1
            if i == low:  # extrapolate from the first pass, before doing the work
                made = (self.n_objects - objects0) * count
                if objects0 + made > MAX_OBJECTS:
                    raise self.error(ctx.src, node.start, node.end,
                                     f"this loop would make {made:,} objects; the limit is {MAX_OBJECTS:,}")
                runs = (self.n_iterations - iterations0) * count
                if iterations0 + runs > MAX_ITERATIONS:
                    raise self.error(ctx.src, node.start, node.end,
                                     f"these loops would run {runs:,} times; the limit is {MAX_ITERATIONS:,}")
        self.nesting -= 1

    def nest(self, ctx: _Context, node: Node):
        self.nesting += 1
        if self.nesting > MAX_NESTING:
            raise self.error(ctx.src, node.start, node.end,
                             f"groups, loops and includes are nested more than {MAX_NESTING} deep")

    def allowed(self, real: str) -> bool:
        return any(real == root or real.startswith(root.rstrip(os.sep) + os.sep) for root in self.roots)

    def include(self, node: Include, ctx: _Context):
        if "\0" in node.path or not node.path:
            raise self.error(ctx.src, node.start, node.end,
                             "an include needs a file name without NUL characters" if node.path
                             else "an include needs a file name")
        base = os.path.dirname(ctx.src.path) if not ctx.src.path.startswith("<") else ""
        path = os.path.join(base, node.path) if base else node.path
        real = os.path.realpath(path)
        if not self.allowed(real):
            raise self.error(ctx.src, node.start, node.end,
                             f"cannot include '{node.path}': it is outside the script's folder "
                             "(allow a folder with --include-path DIR)")
        self.n_includes += 1
        self.work += _INCLUDE
        if self.n_includes > MAX_INCLUDES:
            raise self.error(ctx.src, node.start, node.end,
                             f"the script runs more than {MAX_INCLUDES:,} includes in all")
        if real in self.including:
            chain = self.including[self.including.index(real):] + [real]
            shown = " -> ".join(os.path.basename(p) for p in chain)
            raise self.error(ctx.src, node.start, node.end, f"include cycle: {shown}")
        if len(self.including) >= MAX_INCLUDE_DEPTH:
            raise self.error(ctx.src, node.start, node.end, f"includes are nested more than {MAX_INCLUDE_DEPTH} deep")
        entry = self.parsed.get(real)
        try:
            if entry is None:
                from .files import FileProblem, read_text

                try:
                    text = read_text(path)
                except FileProblem as exc:
                    raise self.error(ctx.src, node.start, node.end, f"cannot read '{node.path}': {exc}") from None
                src = Source(path, text)
                entry = self.parsed[real] = (src, parse(src))
            src, statements = entry
            self.including.append(real)
            self.nest(ctx, node)
            self.statements(statements, replace(ctx, src=src))
            self.nesting -= 1
            self.including.pop()
        except SdfcError as err:
            if err.span is not None and err.span.file != ctx.src.path or err.notes:
                at = ctx.src.span(node.start, node.end)
                err.notes.append(f"{at.file}:{at.line}:{at.col}: note: included from here")
            raise

    # -- blocks ----------------------------------------------------------------------

    def props(self, block: Block, ctx: _Context) -> dict:
        """Evaluated property values, type-checked; a missing required one is an error."""
        types = PROPS[block.kind]
        out = {}
        value = self.exprs.value
        for name, node in block.props.items():
            typ = types[name]
            want = _PYTHON_TYPE.get(typ)
            if want is None:
                out[name] = self.material_value(node, ctx) if typ == MATERIAL else node.name
                continue
            v = node.value if type(node) is Const else value(node, ctx.scope, ctx.src)
            if type(v) is not want:
                raise self.error(ctx.src, node.start, node.end, f"'{name}' must be {typ}, got {type_name(v)}")
            if want is not bool and not _representable(v):
                raise self.error(ctx.src, node.start, node.end,
                                 f"'{name}' is too large; numbers in a scene are at most "
                                 f"{checks.num(checks.MAX_MAGNITUDE)} in magnitude")
            if typ == INT:
                if v != int(v):
                    raise self.error(ctx.src, node.start, node.end, f"'{name}' must be a whole number, got {checks.num(v)}")
                v = int(v)
            out[name] = v
        for name in REQUIRED.get(block.kind, ()):
            if name not in out:
                raise self.error(ctx.src, block.start, block.end, f"this {block.kind} needs '{name}'")
        return out

    def check(self, block: Block, ctx: _Context, check, *values):
        """Run a ``checks`` function on a block's values: an error or warning is placed
        at the value of the property it is about (else at the block)."""
        try:
            found = check(*values)
        except Problem as p:
            node = block.props.get(p.prop, block)
            raise self.error(ctx.src, node.start, node.end, p.message) from None
        for prop_name, message in found or ():
            node = block.props.get(prop_name, block)
            self.warn(ctx.src, node.start, node.end, message)

    def span(self, block: Block, ctx: _Context) -> Span:
        return ctx.src.span(block.start, block.end)

    def block(self, block: Block, ctx: _Context):
        kind = block.kind
        if kind in SHAPE_PARAMS:
            self.shape(block, ctx)
        elif kind == "material":
            mat = self.material(block, ctx, block.name)
            self.define("materials", block.name, mat, ctx, block.name_start, block.name_end)
            if ctx.src is self.main:
                self.declared.append((block.name, ctx.src, block.name_start, block.name_end))
        elif kind == "light":
            self.light(block, ctx)
        elif kind in ("camera", "render"):
            if ctx.where is not None:
                raise self.error(ctx.src, block.start, block.end,
                                 f"'{kind}' must be at the top level of a file, not inside {ctx.where}")
            if kind == "camera":
                self.set_camera(block, ctx)
            else:
                self.set_settings(block, ctx)
        else:
            self.container(block, ctx)

    def set_camera(self, block: Block, ctx: _Context):
        if self.camera is not None:
            raise self.error(ctx.src, block.start, block.end, f"the camera is already set (at {self.where(self.camera.span, ctx)})")
        v = self.props(block, ctx)
        position = v.get("position", _CAMERA_DEFAULTS.position)
        rotation = v.get("rotation", _CAMERA_DEFAULTS.rotation)
        fov = v.get("fov", _CAMERA_DEFAULTS.fov)
        self.check(block, ctx, checks.check_fov, fov)
        if "look_at" in v:
            if "rotation" in v:
                raise self.error(ctx.src, block.start, block.end, "give the camera 'rotation' or 'look_at', not both")
            target = v["look_at"]
            if target == position:
                node = block.props["look_at"]
                raise self.error(ctx.src, node.start, node.end, "the camera cannot look at its own position")
            rotation = look_at_rotation(position, target)
            if abs(abs(rotation[0]) - 90.0) < 1e-9:
                node = block.props["look_at"]
                self.warn(ctx.src, node.start, node.end, "the camera looks straight up or down; the image's up is then world -z or +z")
        self.camera = Camera(position, rotation, fov, self.span(block, ctx))

    def set_settings(self, block: Block, ctx: _Context):
        if self.settings is not None:
            raise self.error(ctx.src, block.start, block.end,
                             f"render settings are already given (at {self.where(self.settings.span, ctx)})")
        v = self.props(block, ctx)
        settings = Settings(**v, span=self.span(block, ctx))
        self.check(block, ctx, checks.settings_problems, settings)
        self.settings = settings

    def material(self, block: Block, ctx: _Context, name: str) -> Material:
        v = self.props(block, ctx)
        color, reflection, shininess = v["color"], v.get("reflection", 0.0), v.get("shininess", 0.0)
        self.check(block, ctx, checks.check_material, color, reflection, shininess)
        return Material(name, color, reflection, shininess, self.span(block, ctx))

    def material_value(self, node: Node, ctx: _Context) -> Material:
        if type(node) is Word:
            self.referenced.add(node.name)
            entry = ctx.scope.lookup("materials", node.name)
            if entry is None:
                hint = self.declared_later(node, ctx) or did_you_mean(node.name, ctx.scope.visible("materials"))
                raise self.error(ctx.src, node.start, node.end, f"unknown material '{node.name}'{hint}")
            return entry[0]
        return self.material(node, ctx, "")

    @staticmethod
    def declared_later(node: Word, ctx: _Context) -> str:
        """A hint when ``material NAME {`` appears later in the same file: order matters."""
        toks = ctx.src.tokens
        kinds, texts = toks.kinds, toks.texts
        for k in range(node.end, len(kinds) - 2):
            if texts[k] == "material" and texts[k + 1] == node.name and kinds[k + 2] == "{":
                return (f"; it is declared later, at line {toks.lines[k]}: a material must be declared "
                        "before its first use")
        return ""

    def use_material(self, mat: Material) -> Material:
        """The scene's copy of a material an object uses (named, deduplicated by value)."""
        seen = self.canonical.get(id(mat))
        if seen is not None and seen[0] is mat:
            return seen[1]
        key = (mat.name, mat.color, mat.reflection, mat.shininess)
        found = self.materials.get(key)
        if found is not None:
            self.canonical[id(mat)] = (mat, found)  # holding mat keeps its id unique
            return found
        base = mat.name or "inline"
        n = self.names_used.get(base, 0) + 1
        self.names_used[base] = n
        if not mat.name:
            name = f"inline#{n}"
        else:
            name = mat.name if n == 1 else f"{mat.name}#{n}"
        found = self.materials[key] = replace(mat, name=name)
        self.canonical[id(mat)] = (mat, found)
        return found

    def light(self, block: Block, ctx: _Context):
        if ctx.csg is not None:
            raise self.error(ctx.src, block.start, block.end, f"a light cannot be part of {ctx.where}")
        v = self.props(block, ctx)
        self.check(block, ctx, checks.check_light, v["emission"])
        self.count(block, ctx)
        position = place_point(ctx.frame, v["position"])
        if ctx.frame is not None:
            self.check_placed(block, ctx, "position", position)
        self.lights.append(Light(position, v["emission"], v.get("shadows", True), self.span(block, ctx)))

    def count(self, block: Block, ctx: _Context):
        self.n_objects += 1
        if self.n_objects > MAX_OBJECTS:
            raise self.error(ctx.src, block.start, block.end, f"the scene has more than {MAX_OBJECTS:,} objects")

    def shape(self, block: Block, ctx: _Context):
        self.work += _SHAPE
        kind = block.kind
        v = self.props(block, ctx)
        own = SHAPE_PARAMS[kind]
        params: tuple = ()
        for name in own:
            value = v[name]
            params += value if type(value) is tuple else (value,)
        self.check(block, ctx, checks.check_shape, kind, params)
        rotation = v.get("rotation", ZERO)
        if kind == "sphere" and rotation != ZERO:
            node = block.props["rotation"]
            self.warn(ctx.src, node.start, node.end, "rotation has no effect on a sphere")
        self.count(block, ctx)
        params, transform = place(ctx.frame, kind, params, v.get("position", ZERO), rotation)
        if ctx.frame is not None:
            self.check_placed(block, ctx, "position", transform.offset)
        span = self.span(block, ctx)
        prim = Primitive(kind, params, transform, span)
        material = v.get("material", ctx.material)
        if ctx.csg is not None:
            own = block.props.get("material")
            sites = ((material, ctx.src, own.start, own.end),) if own is not None else ()
            ctx.csg.append(_Part(prim, material, sites))
            return
        if material is None:
            raise self.error(ctx.src, block.start, block.end,
                             f"this {kind} has no material; give it 'material NAME' or put it in a group with one")
        self.objects.append(SceneObject(prim, self.use_material(material), block.name, span))

    def container(self, block: Block, ctx: _Context):
        """A group or a CSG block: its transform, material and children."""
        v = self.props(block, ctx)
        scale = v.get("scale", 1.0)
        self.check(block, ctx, checks.check_scale, scale)
        frame = child_frame(ctx.frame, v.get("translate", ZERO), v.get("rotate", ZERO), scale)
        self.check_frame(block, ctx, frame)
        self.nest(ctx, block)
        try:
            self.container_body(block, ctx, v, frame)
        finally:
            self.nesting -= 1

    def check_frame(self, block: Block, ctx: _Context, frame):
        """Nested scales and translations multiply and add up: the result must stay
        representable (``checks.MAX_MAGNITUDE``, 1/scale too)."""
        if frame is None:
            return
        m, s, t = frame
        try:
            if not 1.0 / checks.MAX_SCALE <= s <= checks.MAX_SCALE:
                raise Problem("scale", f"the scale is {checks.num(s)}; scales multiplied are between "
                                       f"{checks.num(1.0 / checks.MAX_SCALE)} and {checks.num(checks.MAX_SCALE)}")
            checks.check_magnitudes("translate", t)
            checks.check_magnitudes("rotate", m)
        except Problem as p:
            node = block.props.get(p.prop, block)
            raise self.error(ctx.src, node.start, node.end,
                             f"with the enclosing groups, {p.message}") from None

    def check_placed(self, block: Block, ctx: _Context, prop: str, point):
        """A position carried by the enclosing groups' transforms must stay representable
        (each value and each group's own transform are checked where they are written)."""
        if not _representable(point):
            node = block.props.get(prop, block)
            raise self.error(ctx.src, node.start, node.end,
                             f"with the enclosing groups' transforms, the {prop} {checks.vec(point)} is too large; "
                             f"numbers in a scene are at most {checks.num(checks.MAX_MAGNITUDE)} in magnitude")

    def container_body(self, block: Block, ctx: _Context, v: dict, frame):
        material = v.get("material", ctx.material)
        if block.kind == "group" and ctx.csg is None:
            inner = ctx.inner(frame=frame, material=material, where=ctx.where or "a group")
            self.statements(block.body, inner)
            return
        children: list = []
        if block.kind == "group":
            what = ctx.where
        else:
            what = f"a {block.kind}" if block.kind != "intersect" else "an intersect"
        inner = ctx.inner(frame=frame, material=material, csg=children, where=what)
        self.statements(block.body, inner)
        if not children:
            raise self.error(ctx.src, block.start, block.end, f"this {block.kind} has no shapes")
        span = self.span(block, ctx)
        nodes = tuple(c.node for c in children)
        if block.kind == "group":
            node = nodes[0] if len(nodes) == 1 else Csg("union", nodes, 0.0, span)
        else:
            radius = 0.0
            if block.kind == "smooth_union":
                radius = v["radius"]
                self.check(block, ctx, checks.check_blend_radius, radius)
                radius *= frame_scale(frame)
                if not _representable(radius):
                    node = block.props["radius"]
                    raise self.error(ctx.src, node.start, node.end,
                                     f"with the enclosing groups' scale, the radius {checks.num(radius)} is too large")
            if block.kind == "subtract" and len(nodes) == 1:
                self.warn(ctx.src, block.start, block.end, "this subtract has only one shape; nothing is removed")
            node = Csg(block.kind, nodes, radius, span)
        own = block.props.get("material")
        chosen = material if own is not None else children[0].material
        sites = tuple(site for c in children for site in c.sites)
        if own is not None:
            sites = ((material, ctx.src, own.start, own.end),) + sites
        if ctx.csg is not None:
            ctx.csg.append(_Part(node, chosen, sites))
            return
        if chosen is None:
            raise self.error(ctx.src, block.start, block.end,
                             f"this {block.kind} has no material; give it 'material NAME' or give one to its first shape")
        for mat, src, start, end in sites:
            if not _same_material(mat, chosen):
                self.warn(src, start, end, f"this material is ignored: a {block.kind} has one material "
                                           "(its own, else its first shape's)")
        self.objects.append(SceneObject(node, self.use_material(chosen), block.name, span))
