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

Animation: ``time`` and ``frame`` are values like any other, but the evaluator marks
what reads them (an expression, a ``let`` of one, a group whose transform does) and
records the marks in ``Scene.animation`` (``model.Animation``): which objects' geometry
varies, whether the camera, the lights or the materials do. A value the compiler needs
before any frame exists (a loop bound, a render setting, a blend radius, a reflection
that decides which effects are compiled) may not vary: that is a positioned error.
"""
from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass, replace
from typing import Dict, List, NamedTuple, Optional

from . import checks
from .blocks import BOOL, INT, MATERIAL, NUM, PROPS, REQUIRED, SHAPE_PARAMS, VEC
from .checks import MAX_OBJECTS, Problem
from .gcpause import paused_gc
from .errors import SdfcError, did_you_mean, format_diagnostic
from .expressions import CONSTANTS, FUNCTIONS, ExprEvaluator, Scope, type_name
from .lexer import Source
from .model import (
    IDENTITY, KINDS, OP_PARAM, Animation, Camera, Csg, Light, Material, Primitive, Scene, SceneObject, Settings, Span,
)
from .parser import parse
from .shapes import SHAPES
from .batch import NoRows
from . import objects as _objects
from .objects import ObjectsBuilder
from .syntax import Block, Const, For, Include, Let, LineShape, Node, Rows, Word
from .bounds import DEFORMS, LOOSE_TWIST, Repeat, child_balls
from .transforms import (
    ZERO, Frame, child_frame, frame_scale, look_at_rotation, look_at_up_rotation, object_matrices, place, place_point,
)

MAX_ITERATIONS = 1_000_000
MAX_INCLUDE_DEPTH = 64
MAX_INCLUDES = 10_000
MAX_WORK = 6_000_000
#: Work units (about 0.6 us of CPU each): an operator 2, a statement 4, a block 24 more,
#: a shape another 24 (100,000 shapes: 5.2 million), an include 20 more (a path lookup).
_OPERATOR, _STATEMENT, _BLOCK, _SHAPE, _INCLUDE = 2, 4, 24, 24, 20
MAX_NESTING = 200

_CAMERA_DEFAULTS = Camera()
#: Kinds whose transform is an offset alone (transforms.place): their rows' rotation is
#: not a matrix (a plane is never a row; a sphere's row has no rotation).
_UNFRAMED = [i for i, k in enumerate(KINDS) if not SHAPES[k].frame]
DEG_EXACT = math.pi / 180.0  # twist rates: not the paper's DEG, which is for its rotations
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
    moving: bool = False  # the enclosing groups' transform depends on time
    turning: bool = False  # ... their rotation or scale does
    scaling: bool = False  # ... their scale does

    def inner(self, **changes) -> "_Context":
        return replace(self, scope=Scope(self.scope), **changes)


class _Part(NamedTuple):
    """One child of a CSG block, on its way to becoming part of one object."""

    node: object  # Primitive or Csg
    material: Optional[Material]  # its own, else inherited
    sites: tuple  # (Material, Source, start, end) of every 'material' given inside it
    varying: bool = False  # its geometry depends on time
    turning: tuple = ()  # paths (child indices) of its primitives whose rotation, scale or size varies


_MAX = checks.MAX_MAGNITUDE
_NOTHING: frozenset = frozenset()  # no property of a literal block reads time


def _representable(v) -> bool:
    if type(v) is tuple:
        return -_MAX <= v[0] <= _MAX and -_MAX <= v[1] <= _MAX and -_MAX <= v[2] <= _MAX
    return -_MAX <= v <= _MAX


def _same_material(a: Material, b: Material) -> bool:
    return (a.color, a.reflection, a.shininess) == (b.color, b.reflection, b.shininess)


def evaluate_source(src: Source, include_path=(), *, time: float = 0.0, frame: int = 0,
                    files: Optional[Dict[str, str]] = None, read: Optional[Dict[str, str]] = None) -> Scene:
    """The scene of a script at ``time``/``frame`` (the animation built-ins). Includes may
    read files under the script's folder and under the folders of ``include_path`` (see
    the module's include policy).
    ``files``: the text of every included file by the path the include opens (the
    include's path joined to its includer's folder, normalized), used instead of the
    disk; a script evaluated elsewhere from what ``read`` collected on the client
    (sdfc.distributed) is the same scene. ``read``: filled with exactly that mapping
    for every file this evaluation included."""
    # Nesting is bounded (parser.MAX_DEPTH per file, MAX_NESTING across includes), to
    # depths that need more than Python's default 1,000 frames in the worst case;
    # Python-to-Python calls do not use the C stack (3.11+), so a higher limit is safe.
    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 6000))
    try:
        with paused_gc():  # many small acyclic objects: language/gcpause.py
            for rows in (True, False):
                ev = _Evaluator(src, include_path, time, frame)
                ev.files, ev.read, ev.use_rows = files, ({} if read is not None else None), rows
                try:
                    scene = ev.run()
                except NoRows:  # a run of rows cannot be taken as read (language/batch.py)
                    continue
                if read is not None:
                    read.update(ev.read)
                return scene
            raise AssertionError("unreachable: the evaluation without rows never raises NoRows")
    finally:
        sys.setrecursionlimit(limit)


class _Evaluator:
    def __init__(self, src: Source, include_path=(), time: float = 0.0, frame: int = 0):
        self.main = src
        main_dir = os.path.dirname(src.path) if not src.path.startswith("<") else ""
        self.roots = [os.path.realpath(main_dir or ".")] + [os.path.realpath(str(d)) for d in include_path]
        self.n_includes = 0
        self.work = 0
        self.nesting = 0
        self.exprs = ExprEvaluator(self.loop_context, time, frame)
        self.time, self.frame = float(time), int(frame)
        self.varying_props: set = set()  # the last props() call's properties that read time
        self.varying_objects: List[int] = []  # indices into self.objects
        self.turning_objects: List[tuple] = []  # (object index, path) of primitives whose rotation, scale or size varies
        self.marks = {"camera": False, "view": False, "lights": False, "materials": False}
        self.loops: List[tuple] = []  # (name, value) of the running loops, outermost first
        self.camera: Optional[Camera] = None
        self.settings: Optional[Settings] = None
        self.lights: List[Light] = []
        self.objects = ObjectsBuilder()  # SceneObjects, and rows written as columns (language/objects.py)
        self.materials: Dict[tuple, Material] = {}  # value key -> the model's material
        self.canonical: Dict[int, tuple] = {}  # id(evaluated material) -> (it, the model's material)
        self.names_used: Dict[str, int] = {}  # material name -> how many distinct values
        self.declared: List[tuple] = []  # (name, Source, start, end) declared in the main file
        self.referenced: set = set()  # material names some 'material NAME' refers to
        self.warnings: Dict[str, None] = {}  # formatted, deduplicated, in order
        self.warned: set = set()  # (file, start, end, message) of the warnings above
        self.realpaths: Dict[str, str] = {}  # include path as written -> its real path
        self.n_objects = 0
        self.n_iterations = 0
        self.including: List[str] = []  # real paths of the files being evaluated
        self.parsed: Dict[str, tuple] = {}  # real path -> (Source, statements)
        self.files: Optional[Dict[str, str]] = None  # included texts instead of the disk
        self.read: Optional[Dict[str, str]] = None  # collects the included texts
        self.use_rows = False  # read runs of top-level shape lines as columns (language/batch.py)
        self.spans: Dict[tuple, Span] = {}  # (id(Source), start, end) -> its Span (``span``)

    # -- diagnostics -----------------------------------------------------------------

    def loop_context(self) -> str:
        if not self.loops:
            return ""
        return " (when " + ", ".join(f"{name} = {value}" for name, value in self.loops) + ")"

    def error(self, src: Source, start: int, end: int, message: str) -> SdfcError:
        return src.error(message + self.loop_context(), start, end)

    def warn(self, src: Source, start: int, end: int, message: str):
        # A statement run many times (a loop, a fan-out of includes) warns once: the
        # place and message are the key, so a repeat costs a set lookup, not formatting
        # (bench/fuzz.py seed 97222: 10,000 includes of a warning plane spent a third of
        # their time formatting the same caret line).
        key = (src.path, start, end, message)
        if key in self.warned:
            return
        self.warned.add(key)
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
        statements = parse(src, self.use_rows)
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
        animation = None
        if self.exprs.read_time:
            animation = Animation(self.time, self.frame, frozenset(self.varying_objects),
                                  frozenset(self.turning_objects), **self.marks)
        return Scene(
            self.camera, self.settings, tuple(self.materials.values()), tuple(self.lights),
            self.objects.build(), source=src.path, warnings=tuple(self.warnings), animation=animation,
            files=(src.path, *(entry[0].path for entry in self.parsed.values())),
        )

    def statements(self, nodes: List[Node], ctx: _Context):
        self.work += _STATEMENT * (len(nodes) + getattr(nodes, "rows_extra", 0))
        if self.work + _OPERATOR * self.exprs.ops > MAX_WORK and nodes:
            if type(nodes[0]) is Rows:
                raise NoRows  # the error is placed at the first statement: its ordinary token
            raise self.error(ctx.src, nodes[0].start, nodes[0].end,
                             f"the script is too much work to evaluate (over the budget of {MAX_WORK:,} "
                             "units: statements, blocks and operators, repeated by loops and includes)")
        for node in nodes:
            t = type(node)
            if t is Block or t is LineShape:
                self.work += _BLOCK
                self.block(node, ctx)
            elif t is Let:
                self.let(node, ctx)
            elif t is For:
                self.for_loop(node, ctx)
            elif t is Rows:
                self.rows(node.run, ctx)
            else:
                self.include(node, ctx)

    # -- names -----------------------------------------------------------------------

    def define(self, table: str, name: str, value, ctx: _Context, start: int, end: int, varying: bool = False):
        if table == "values" and (name in CONSTANTS or name in FUNCTIONS):
            raise self.error(ctx.src, start, end, f"'{name}' is built in and cannot be redefined")
        entries = getattr(ctx.scope, table)
        previous = entries.get(name)
        if previous is not None:
            at = self.where(previous[1].span(previous[2], previous[3]), ctx)
            raise self.error(ctx.src, start, end, f"'{name}' is already defined in this scope (at {at})")
        entries[name] = (value, ctx.src, start, end, True) if varying else (value, ctx.src, start, end)

    def let(self, node: Let, ctx: _Context):
        self.exprs.varying = False
        value = self.exprs.value(node.value, ctx.scope, ctx.src)
        self.define("values", node.name, value, ctx, node.start, node.end, varying=self.exprs.varying)

    def fixed(self, src: Source, node, what: str, why: str):
        """An error unless the last evaluation was the same in every frame: ``what``
        cannot depend on time or frame, because ``why``."""
        if self.exprs.varying:
            raise self.error(src, node.start, node.end,
                             f"{what} cannot depend on 'time' or 'frame': {why}")

    # -- loops and includes ----------------------------------------------------------

    def whole(self, node: Node, ctx: _Context, what: str) -> int:
        self.exprs.varying = False
        v = self.exprs.value(node, ctx.scope, ctx.src)
        self.fixed(ctx.src, node, what, "it decides how many objects the scene has, "
                                        "which is compiled once for every frame")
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
        real = self.realpaths.get(path)
        if real is None:  # resolved once per load: a fan-out includes the same paths again
            real = self.realpaths[path] = os.path.realpath(path)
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

                shipped = os.path.normpath(path)
                if self.files is not None:
                    if shipped not in self.files:
                        raise self.error(ctx.src, node.start, node.end,
                                         f"cannot read '{node.path}': not among the files sent with the script")
                    text = self.files[shipped]
                else:
                    try:
                        text = read_text(path)
                    except FileProblem as exc:
                        raise self.error(ctx.src, node.start, node.end, f"cannot read '{node.path}': {exc}") from None
                if self.read is not None:
                    self.read[shipped] = text
                src = Source(path, text)
                entry = self.parsed[real] = (src, parse(src, self.use_rows))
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
        if type(block) is LineShape:
            return self.line_props(block, ctx)
        types = PROPS[block.kind]
        out = {}
        value = self.exprs.value
        varying = set()
        for name, node in block.props.items():
            typ = types[name]
            want = _PYTHON_TYPE.get(typ)
            if want is None:
                out[name] = self.material_value(node, ctx) if typ == MATERIAL else node.name
                continue
            if type(node) is Const:
                v = node.value
            else:
                self.exprs.varying = False
                v = value(node, ctx.scope, ctx.src)
                if self.exprs.varying:
                    varying.add(name)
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
        self.varying_props = varying
        return out

    def line_props(self, block: LineShape, ctx: _Context) -> dict:
        """``props`` of the parser's fast path: its literals are checked already; a
        material is looked up by name, and only an unknown one costs the block's syntax
        nodes (the ordinary error, placed at the name)."""
        out = dict(block.values)
        name = out.get("material")
        if name is not None:
            out["material"] = self.named_material(name, ctx, lambda: block.props["material"])
        self.varying_props = _NOTHING
        return out

    def fixed_props(self, block: Block, ctx: _Context, names, why: str):
        """A positioned error for the first of ``names`` that read time in the last props()."""
        for name in block.props:
            if name in self.varying_props and (names is None or name in names):
                node = block.props[name]
                raise self.error(ctx.src, node.start, node.end,
                                 f"'{name}' cannot depend on 'time' or 'frame': {why}")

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
        """The block's span, made once per block of a file: a loop's body evaluates the
        same blocks again and again (Spans are immutable, so the one made is shared)."""
        key = (id(ctx.src), block.start, block.end)
        span = self.spans.get(key)
        if span is None:
            span = self.spans[key] = ctx.src.span(block.start, block.end)
        return span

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
        moving = self.varying_props
        if "position" in moving:
            self.marks["camera"] = True
        if moving & {"position", "rotation", "look_at", "fov", "up"}:
            self.marks["view"] = True
        position = v.get("position", _CAMERA_DEFAULTS.position)
        rotation = v.get("rotation", _CAMERA_DEFAULTS.rotation)
        fov = v.get("fov", _CAMERA_DEFAULTS.fov)
        self.check(block, ctx, checks.check_fov, fov)
        if "up" in v and "look_at" not in v:
            node = block.props["up"]
            raise self.error(ctx.src, node.start, node.end, "'up' needs 'look_at' (it orients the view toward a target)")
        if "look_at" in v:
            if "rotation" in v:
                raise self.error(ctx.src, block.start, block.end, "give the camera 'rotation' or 'look_at', not both")
            target = v["look_at"]
            if target == position:
                node = block.props["look_at"]
                raise self.error(ctx.src, node.start, node.end, "the camera cannot look at its own position")
            if "up" in v:
                rotation = look_at_up_rotation(position, target, v["up"])
                if rotation is None:
                    node = block.props["up"]
                    raise self.error(ctx.src, node.start, node.end,
                                     "the camera's 'up' is parallel to its view direction (or zero)")
            else:
                rotation = look_at_rotation(position, target)
            if "up" not in v and abs(abs(rotation[0]) - 90.0) < 1e-9:
                node = block.props["look_at"]
                self.warn(ctx.src, node.start, node.end, "the camera looks straight up or down; the image's up is then world -z or +z")
        self.camera = Camera(position, rotation, fov, self.span(block, ctx))

    def set_settings(self, block: Block, ctx: _Context):
        if self.settings is not None:
            raise self.error(ctx.src, block.start, block.end,
                             f"render settings are already given (at {self.where(self.settings.span, ctx)})")
        v = self.props(block, ctx)
        self.fixed_props(block, ctx, None, "render settings are the same for every frame of a sequence")
        settings = Settings(**v, span=self.span(block, ctx))
        self.check(block, ctx, checks.settings_problems, settings)
        self.settings = settings

    def material(self, block: Block, ctx: _Context, name: str) -> Material:
        v = self.props(block, ctx)
        self.fixed_props(block, ctx, ("reflection",), "whether anything reflects decides which shading "
                                                     "effects are compiled, once for every frame")
        self.fixed_props(block, ctx, ("ao",), "whether anything is occluded decides whether the ambient "
                                              "occlusion kernel is compiled, once for every frame")
        if self.varying_props:
            self.marks["materials"] = True
        color, reflection, shininess = v["color"], v.get("reflection", 0.0), v.get("shininess", 0.0)
        ao = v.get("ao", 0.0)
        self.check(block, ctx, checks.check_material, color, reflection, shininess, ao)
        return Material(name, color, reflection, shininess, self.span(block, ctx), ao)

    def material_value(self, node: Node, ctx: _Context) -> Material:
        if type(node) is Word:
            return self.named_material(node.name, ctx, lambda: node)
        return self.material(node, ctx, "")

    def named_material(self, name: str, ctx: _Context, word) -> Material:
        """The material called ``name`` in scope; an unknown one is an error placed at
        ``word()``, its Word node (a LineShape makes its syntax nodes only then)."""
        self.referenced.add(name)
        entry = ctx.scope.lookup("materials", name)
        if entry is None:
            node = word()
            hint = self.declared_later(node, ctx) or did_you_mean(name, ctx.scope.visible("materials"))
            raise self.error(ctx.src, node.start, node.end, f"unknown material '{name}'{hint}")
        return entry[0]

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
        key = (mat.name, mat.color, mat.reflection, mat.shininess, mat.ao)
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
        self.fixed_props(block, ctx, ("shadows", "softness"),
                         "whether a light casts shadows, and whether they are soft, decides which kernels are compiled")
        if self.varying_props or ctx.moving:
            self.marks["lights"] = True
        softness, shadows = v.get("softness", 0.0), v.get("shadows", True)
        self.check(block, ctx, checks.check_light, v["emission"], softness, shadows)
        self.count(block, ctx)
        position = place_point(ctx.frame, v["position"])
        if ctx.frame is not None:
            self.check_placed(block, ctx, "position", position)
        self.lights.append(Light(position, v["emission"], shadows, self.span(block, ctx), softness))

    def count(self, block: Block, ctx: _Context):
        self.n_objects += 1
        if self.n_objects > MAX_OBJECTS:
            raise self.error(ctx.src, block.start, block.end, f"the scene has more than {MAX_OBJECTS:,} objects")

    def shape(self, block: Block, ctx: _Context):
        self.work += _SHAPE
        kind = block.kind
        v = self.props(block, ctx)
        geometry = self.varying_props - {"material"}
        varying = ctx.moving or bool(geometry)
        turning = ctx.turning or bool(geometry - {"position"})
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
        material = v.get("material", ctx.material)
        if ctx.csg is not None:
            prim = Primitive(kind, params, transform, span)
            own = block.props.get("material")
            sites = ((material, ctx.src, own.start, own.end),) if own is not None else ()
            ctx.csg.append(_Part(prim, material, sites, varying, ((),) if turning else ()))
            return
        if material is None:
            raise self.error(ctx.src, block.start, block.end,
                             f"this {kind} has no material; give it 'material NAME' or put it in a group with one")
        self.mark(varying, ((),) if turning else ())
        if len(self.objects) >= _objects.COLUMNAR_MIN:  # a big scene's primitive: a row (language/objects.py)
            self.objects.append_row(kind, params, transform, self.use_material(material), block.name, span)
        else:
            self.objects.append(SceneObject(Primitive(kind, params, transform, span), self.use_material(material),
                                            block.name, span))

    def rows(self, run, ctx: _Context):
        """A run of rows (language/batch.py): what ``shape`` does for each of its lines,
        as arrays, where that needs no diagnostic; else ``NoRows``."""
        import numpy as np

        if ctx.frame is not None or ctx.csg is not None or ctx.moving or ctx.turning:
            raise NoRows  # an include inside a group: its transform, or its CSG block
        self.work += (_BLOCK + _SHAPE) * run.n  # the statements were counted with the file's
        if self.n_objects + run.n > MAX_OBJECTS:
            raise NoRows  # the ordinary error, at its line
        self.n_objects += run.n
        index = {}
        for name in dict.fromkeys(run.material):  # in order of first use, as shape() would
            entry = ctx.scope.lookup("materials", name)
            if entry is None:
                raise NoRows  # the ordinary error, with its hints
            self.referenced.add(name)
            index[name] = self.objects.material_index(self.use_material(entry[0]))
        materials = np.array([index[m] for m in run.material], dtype=np.int32)
        matrix = np.tile(np.array(IDENTITY), (run.n, 1))
        turned = (run.rotation != 0.0).any(axis=1) & ~np.isin(run.kind, _UNFRAMED)
        if turned.any():  # transforms.place: object_matrix(rotation) unless it is ZERO
            matrix[turned] = object_matrices(run.rotation[turned])
        names = {r: n for r, n in enumerate(run.name) if n is not None}
        self.objects.add_rows(run.kind, run.params, run.position, matrix, np.ones(run.n), materials, ctx.src.path,
                              run.line, run.col, run.end_col, names)

    def repeat_params(self, block: Block, ctx: _Context, v: dict, frame, nodes) -> tuple:
        """A repeat's frame, cell and limit (language/bounds.py Repeat), checked: sizes,
        whole limits, and shapes that fit in their cell."""
        cell, limit = v["cell"], v.get("limit")
        self.check(block, ctx, checks.check_repeat, cell, limit)
        rotation, scale, origin = frame if frame is not None else (IDENTITY, 1.0, ZERO)
        lim = tuple(-1.0 for _ in cell) if limit is None else tuple(float(x) for x in limit)
        rep = Repeat(origin, rotation, scale, cell, lim)
        kids = child_balls(Csg("union", nodes))
        if kids is None:
            raise self.error(ctx.src, block.start, block.end,
                             "a repeat cannot hold a plane or another unbounded shape; its copies would overlap")
        self.check(block, ctx, checks.check_repeat_fits, rep.gaps(kids), cell, rep.reach(kids))
        return rep.pack()

    def deform_params(self, block: Block, ctx: _Context, v: dict, frame, nodes) -> tuple:
        """A twist's or bend's frame and rate (degrees per unit along its local y, or x
        for a bend; in radians here), with a warning when its step scale 1 / L makes the
        march slow."""
        op = block.kind
        rotation, scale, origin = frame if frame is not None else (IDENTITY, 1.0, ZERO)
        tw = DEFORMS[op](origin, rotation, scale, v["rate"] * DEG_EXACT)
        kids = child_balls(Csg("union", nodes))
        if kids is None:
            raise self.error(ctx.src, block.start, block.end,
                             f"a {op} cannot hold a plane or another unbounded shape; its distance bound needs their reach")
        lip = tw.lipschitz(kids)
        if lip > LOOSE_TWIST:
            node = block.props["rate"]
            self.warn(ctx.src, node.start, node.end,
                      f"this {op} turns its shapes {checks.num(abs(v['rate']) * tw.reach(kids))} degrees per unit at "
                      f"their rim, so its distance is a loose bound: the march steps 1/{checks.num(lip)} of it (slow)")
        return tw.pack()

    def mark(self, varying: bool, turning: tuple):
        """Marks of the object about to be appended (``turning``: paths in its node)."""
        if varying:
            self.varying_objects.append(len(self.objects))
        if turning:
            self.turning_objects.extend((len(self.objects), path) for path in turning)

    def container(self, block: Block, ctx: _Context):
        """A group or a CSG block: its transform, material and children."""
        v = self.props(block, ctx)
        own_varying = self.varying_props
        moving = ctx.moving or bool(own_varying & {"translate", "rotate", "scale"})
        turning = ctx.turning or bool(own_varying & {"rotate", "scale"})
        scaling = ctx.scaling or "scale" in own_varying
        scale = v.get("scale", 1.0)
        self.check(block, ctx, checks.check_scale, scale)
        frame = child_frame(ctx.frame, v.get("translate", ZERO), v.get("rotate", ZERO), scale)
        self.check_frame(block, ctx, frame)
        self.nest(ctx, block)
        try:
            self.container_body(block, ctx, v, frame, own_varying, moving, turning, scaling)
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

    def container_body(self, block: Block, ctx: _Context, v: dict, frame, own_varying, moving, turning, scaling):
        material = v.get("material", ctx.material)
        if block.kind == "group" and ctx.csg is None:
            inner = ctx.inner(frame=frame, material=material, where=ctx.where or "a group",
                              moving=moving, turning=turning, scaling=scaling)
            self.statements(block.body, inner)
            return
        children: list = []
        if block.kind == "group":
            what = ctx.where
        else:
            what = f"a {block.kind}" if block.kind != "intersect" else "an intersect"
        inner = ctx.inner(frame=frame, material=material, csg=children, where=what, moving=moving,
                          turning=turning, scaling=scaling)
        self.statements(block.body, inner)
        if not children:
            raise self.error(ctx.src, block.start, block.end, f"this {block.kind} has no shapes")
        span = self.span(block, ctx)
        nodes = tuple(c.node for c in children)
        if block.kind == "group":
            node = nodes[0] if len(nodes) == 1 else Csg("union", nodes, 0.0, span)
        else:
            radius = 0.0
            if block.kind in OP_PARAM:
                name = OP_PARAM[block.kind]
                what = "blend radius" if block.kind.startswith("smooth") else f"{block.kind} {name}"
                why = f"the {what} is compiled into the kernels once for every frame"
                self.varying_props = own_varying  # the children's props() came since
                self.fixed_props(block, ctx, (name,), why)
                if scaling:
                    raise self.error(ctx.src, block.start, block.end,
                                     f"a {block.kind} inside a group whose 'scale' depends on 'time' or 'frame': "
                                     f"its scaled {name} would vary, and {why}")
                radius = v[name]
                self.check(block, ctx, checks.check_op_param, block.kind, name, radius)
                radius *= frame_scale(frame)
                if not _representable(radius):
                    node = block.props[name]
                    raise self.error(ctx.src, node.start, node.end,
                                     f"with the enclosing groups' scale, the radius {checks.num(radius)} is too large")
            if block.kind == "subtract" and len(nodes) == 1:
                self.warn(ctx.src, block.start, block.end, "this subtract has only one shape; nothing is removed")
            if block.kind in ("subtract", "smooth_subtract") and len(nodes) > 1:
                skin = checks.coincident_cut(nodes[0], nodes[1:])
                if skin:
                    self.warn(ctx.src, block.start, block.end, skin)
            params = ()
            if block.kind == "repeat":
                params = self.repeat_params(block, ctx, v, frame, nodes)
            elif block.kind in DEFORMS:
                params = self.deform_params(block, ctx, v, frame, nodes)
            node = Csg(block.kind, nodes, radius, span, params)
        own = block.props.get("material")
        chosen = material if own is not None else children[0].material
        sites = tuple(site for c in children for site in c.sites)
        if own is not None:
            sites = ((material, ctx.src, own.start, own.end),) + sites
        varying = moving or any(c.varying for c in children)
        if len(nodes) == 1 and block.kind == "group":
            turning = children[0].turning
        else:
            turning = tuple((k,) + path for k, c in enumerate(children) for path in c.turning)
        if ctx.csg is not None:
            ctx.csg.append(_Part(node, chosen, sites, varying, turning))
            return
        if chosen is None:
            raise self.error(ctx.src, block.start, block.end,
                             f"this {block.kind} has no material; give it 'material NAME' or give one to its first shape")
        for mat, src, start, end in sites:
            if not _same_material(mat, chosen):
                self.warn(src, start, end, f"this material is ignored: a {block.kind} has one material "
                                           "(its own, else its first shape's)")
        self.mark(varying, turning)
        self.objects.append(SceneObject(node, self.use_material(chosen), block.name, span))
