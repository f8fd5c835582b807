"""The closed scene model: what a script or a paper JSON file evaluates to.

Everything downstream of the front end (decider, effect analysis, code generation,
runtime set-up) consumes only these frozen dataclasses, and ``Scene.objects``, a sequence
of SceneObjects whose primitives are also columns of arrays (language/objects.py, what
the stages that touch every object of a big scene read); no syntax reaches the compiler.
Guarantees:

- every value is a plain float/int/str/tuple, finite and range-checked by the front end;
- transforms are resolved: each primitive carries its world -> local map, so a shape at
  any depth of groups is evaluated as ``scale * sd_kind(matrix @ (p - offset))``;
- every element keeps the ``Span`` it came from, for messages like ``sphere at a.sdf:12``.

Conventions (the paper's, see ../shared/seed-scenes/README.md): angles in degrees;
camera direction ``d = Rz(rz) Ry(ry) Rx(rx) d_cam`` with the camera looking down -z;
object rotation ``p_obj = Rz(-rz) Ry(-ry) Rx(-rx) (p - position)``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import ClassVar, Optional, Sequence, Tuple, Union

from .shapes import KINDS, SHAPES  # noqa: F401 - KINDS: the kinds, in the paper's order

Vec3 = Tuple[float, float, float]
Mat3 = Tuple[float, float, float, float, float, float, float, float, float]  # row-major

IDENTITY: Mat3 = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)

#: Parameter names per primitive kind (the language's spelling, language/shapes.py);
#: ``Primitive.params`` holds their numbers flat, in this order (a vector is 3 numbers).
PARAMS = {kind: tuple(p.name for p in shape.params) for kind, shape in SHAPES.items()}

CSG_OPS = ("union", "intersect", "subtract", "smooth_union", "smooth_subtract", "smooth_intersect",
           "round", "onion", "repeat", "twist", "bend")

#: The one number an operator takes, by its language name: a length in the block's units,
#: scaled with the block into world units (``Csg.radius``). ``round`` and ``onion`` act on
#: the union of their children.
OP_PARAM = {"smooth_union": "radius", "smooth_subtract": "radius", "smooth_intersect": "radius",
            "round": "radius", "onion": "thickness"}


@dataclass(frozen=True)
class Span:
    """A 1-based source location; ``end_col`` is exclusive. ``file`` may be '<cli>'."""

    file: str
    line: int
    col: int
    end_col: int = 0

    def __str__(self) -> str:
        return f"{self.file}:{self.line}"


NO_SPAN = Span("<builtin>", 0, 0, 0)


def _rx(a: float) -> Mat3:
    c, s = math.cos(a), math.sin(a)
    return (1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)


def _ry(a: float) -> Mat3:
    c, s = math.cos(a), math.sin(a)
    return (c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)


def _rz(a: float) -> Mat3:
    c, s = math.cos(a), math.sin(a)
    return (c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)


def mat_mul(a: Mat3, b: Mat3) -> Mat3:
    """a @ b, each entry summed from 0 in k order (0.0 + -0.0 is 0.0, as sum() starts
    from 0), unrolled: a rotated object's matrix is two of these, and a scene may hold 10^5."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = a
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = b
    return (0.0 + a0 * b0 + a1 * b3 + a2 * b6, 0.0 + a0 * b1 + a1 * b4 + a2 * b7, 0.0 + a0 * b2 + a1 * b5 + a2 * b8,
            0.0 + a3 * b0 + a4 * b3 + a5 * b6, 0.0 + a3 * b1 + a4 * b4 + a5 * b7, 0.0 + a3 * b2 + a4 * b5 + a5 * b8,
            0.0 + a6 * b0 + a7 * b3 + a8 * b6, 0.0 + a6 * b1 + a7 * b4 + a8 * b7, 0.0 + a6 * b2 + a7 * b5 + a8 * b8)


def mat_vec(m: Mat3, v: Vec3) -> Vec3:
    return (
        m[0] * v[0] + m[1] * v[1] + m[2] * v[2],
        m[3] * v[0] + m[4] * v[1] + m[5] * v[2],
        m[6] * v[0] + m[7] * v[1] + m[8] * v[2],
    )


def mat_transpose(m: Mat3) -> Mat3:
    return (m[0], m[3], m[6], m[1], m[4], m[7], m[2], m[5], m[8])


DEG = 0.0174532925199  # the paper's degree factor, exactly as its files use it


def camera_matrix(rotation_deg: Vec3) -> Mat3:
    """Camera-to-world rotation ``Rz(rz) Ry(ry) Rx(rx)`` (the paper's camera convention)."""
    rx, ry, rz = (a * DEG for a in rotation_deg)
    return mat_mul(_rz(rz), mat_mul(_ry(ry), _rx(rx)))


def object_matrix(rotation_deg: Vec3) -> Mat3:
    """World-to-object rotation ``Rz(-rz) Ry(-ry) Rx(-rx)`` (the paper's object convention)."""
    rx, ry, rz = (a * DEG for a in rotation_deg)
    return mat_mul(_rz(-rz), mat_mul(_ry(-ry), _rx(-rx)))


@dataclass(frozen=True)
class Transform:
    """World -> local map of one primitive: ``p_local = matrix @ (p - offset)``.

    ``matrix`` includes ``1/scale``; the distance returned in world units is
    ``scale * sd(p_local)``. Uniform scale only, so this stays an exact distance.
    """

    offset: Vec3 = (0.0, 0.0, 0.0)
    matrix: Mat3 = IDENTITY
    scale: float = 1.0

    @property
    def rotated(self) -> bool:
        """True when the linear part is not a plain ``1/scale`` (so a matrix multiply is needed)."""
        inv = 1.0 / self.scale  # each entry against (inv, 0, 0, 0, inv, 0, 0, 0, inv)
        m0, m1, m2, m3, m4, m5, m6, m7, m8 = self.matrix
        return (abs(m0 - inv) > 1e-15 or abs(m4 - inv) > 1e-15 or abs(m8 - inv) > 1e-15 or abs(m1) > 1e-15
                or abs(m2) > 1e-15 or abs(m3) > 1e-15 or abs(m5) > 1e-15 or abs(m6) > 1e-15 or abs(m7) > 1e-15)


@dataclass(frozen=True)
class Material:
    name: str
    color: Vec3
    reflection: float = 0.0  # mirror mix, and the specular weight ks; kd = 1 - ks
    shininess: float = 0.0  # Phong exponent ns
    span: Span = NO_SPAN
    ao: float = 0.0  # ambient occlusion strength in [0, 1]: how much the ambient term is occluded


@dataclass(frozen=True)
class Light:
    position: Vec3
    emission: Vec3  # linear RGB; irradiance is emission / (4 pi d^2)
    shadows: bool = True
    span: Span = NO_SPAN
    softness: float = 0.0  # penumbra width (the light's radius over its distance); 0: hard shadows


@dataclass(frozen=True)
class Primitive:
    kind: str  # one of KINDS
    params: Tuple[float, ...]  # PARAMS[kind] flat, in order (language/shapes.py)
    transform: Transform = Transform()
    span: Span = NO_SPAN

    def param(self, name: str):
        """One parameter by its language name: a number, or a 3-tuple for a vector."""
        return SHAPES[self.kind].values(self.params)[name]


@dataclass(frozen=True)
class Csg:
    """A CSG node over primitives and nested nodes, evaluated as one distance per lane.

    ``radius`` (world units) is the operator's one number (``OP_PARAM``: a blend radius,
    an offset or a shell thickness), else 0. ``subtract`` removes every later child
    from the first.
    """

    kind: ClassVar[str] = "csg"  # as SceneObject.kind names it; not a field
    op: str  # one of CSG_OPS
    children: Tuple["Node", ...]
    radius: float = 0.0
    span: Span = NO_SPAN
    params: Tuple[float, ...] = ()  # repeat, twist and bend: language/bounds.py Repeat, Twist, Bend


Node = Union[Primitive, Csg]


def convex(node: Node) -> bool:
    """The solid of ``node`` is convex: a primitive of a convex kind (language/shapes.py;
    rigid motion and uniform scale keep it so), an intersection of convex solids, or a
    convex solid rounded (grown by a ball). A ray that leaves its surface outwards never
    meets it again. Unions, subtractions, smooth blends, shells, repeats and deformations
    are not (taken as not convex, whatever their children)."""
    if isinstance(node, Primitive):
        return SHAPES[node.kind].convex
    if node.op == "intersect":
        return all(convex(c) for c in node.children)
    if node.op == "round" or (node.op == "union" and len(node.children) == 1):
        return len(node.children) == 1 and convex(node.children[0])
    return False


@dataclass(frozen=True)
class SceneObject:
    """One hittable object: the unit of hit identification, normals and material."""

    node: Node
    material: Material
    name: Optional[str] = None
    span: Span = NO_SPAN

    @property
    def kind(self) -> str:
        """Primitive kind, or 'csg' for a CSG tree (``Csg.kind``)."""
        return self.node.kind


@dataclass(frozen=True)
class Camera:
    position: Vec3 = (0.0, 0.0, 0.0)
    rotation: Vec3 = (0.0, 0.0, 0.0)  # degrees; a look-at target is resolved into this
    fov: float = 60.0  # vertical, degrees, in (0, 180)
    span: Span = NO_SPAN

    @property
    def matrix(self) -> Mat3:
        return camera_matrix(self.rotation)


@dataclass(frozen=True)
class Settings:
    """Every render and accuracy knob, in one place. CLI overrides use these names."""

    width: int = 640
    height: int = 480
    samples: int = 2  # supersampling grid is samples x samples
    pattern: str = "grid"  # grid (the paper's, no half-pixel offset) | rotated | random
    max_distance: float = 100.0
    hit_epsilon: float = 1e-5  # relative: hit when d <= hit_epsilon * t
    t_start: float = 1e-5  # primary and reflection rays start at this t
    max_steps: int = 10000  # per ray; exhausted rays are shaded on their nearest object
    reflection_depth: int = 3
    shadow_epsilon: float = 1e-4  # shadow rays: occluded when d <= shadow_epsilon * t
    shadow_t_start: float = 1e-4
    normal_method: str = "central"  # central (6 taps) | tetra (4 taps) | forward (4 taps)
    normal_epsilon: float = 1e-4
    precision: str = "f32"  # f32 | f64
    background: Vec3 = (0.0, 0.0, 0.0)
    # Ambient radiance reaching every surface (the paper's model has none): adds
    # kd * color * ambient, darkened by a material's ao where the scene crowds a point.
    ambient: Vec3 = (0.0, 0.0, 0.0)
    ao_radius: float = 0.5  # how far along the normal ambient occlusion looks for surfaces
    # How linear radiance becomes an 8-bit image (app/image_io.py): linear (the paper's
    # conversion; the paper's JSON scenes get it) | srgb | filmic (scripts' default).
    display: str = "filmic"
    exposure: float = 0.0  # stops: radiance is multiplied by 2^exposure before display
    frame_first: int = 0  # the sequence's frames, both ends included ('frames 0..119')
    frame_last: int = 0
    fps: float = 24.0  # frames per second: time = frame / fps
    span: Span = NO_SPAN


#: Settings that only change how the image is written, never the kernels.
DISPLAY_SETTINGS = ("display", "exposure")

SETTING_NAMES = tuple(f for f in Settings.__dataclass_fields__ if f != "span")


@dataclass(frozen=True)
class Animation:
    """What of a scene depends on ``time``/``frame`` (the evaluator's marks), and the
    time it was evaluated at. Everything not marked is the same in every frame.

    ``objects``: indices into ``Scene.objects`` whose geometry (transform or shape
    parameters) varies; ``turning``: (object index, path of child indices) of each
    primitive of theirs whose rotation, scale or shape parameters vary (the others only
    move); ``camera``: the camera position varies, so every camera-relative
    constant does; ``view``: its rotation or field of view; ``lights``, ``materials``:
    their values (frame inputs, never compiled in)."""

    time: float = 0.0
    frame: int = 0
    objects: frozenset = frozenset()
    turning: frozenset = frozenset()
    camera: bool = False
    view: bool = False
    lights: bool = False
    materials: bool = False

    @property
    def kernels_vary(self) -> bool:
        """Some kernel constant changes between frames (so kernels read parameters)."""
        return self.camera or bool(self.objects)


@dataclass(frozen=True)
class Scene:
    camera: Camera
    settings: Settings
    materials: Tuple[Material, ...]
    lights: Tuple[Light, ...]
    objects: Sequence[SceneObject]  # language/objects.py Objects: primitives also as columns
    source: str = "<memory>"
    warnings: Tuple[str, ...] = field(default=(), compare=False)
    # The files the scene was read from: the script, then every file it included (each
    # once, as opened); what `sdfc watch` watches. Not part of the scene's value.
    files: Tuple[str, ...] = field(default=(), compare=False)
    # None: the script never reads time or frame (a still scene, compiled as always)
    animation: Optional[Animation] = field(default=None, compare=False)

    def __post_init__(self):
        from .objects import Objects  # the objects as a sequence with columns (language/objects.py)

        if not isinstance(self.objects, Objects):
            object.__setattr__(self, "objects", Objects.of(self.objects))

    def with_settings(self, **changes) -> "Scene":
        """A copy with settings replaced by name, checked as a ``render`` block's are
        (``SdfcError`` for an unknown name, with "did you mean", or a bad value)."""
        from .checks import Problem, settings_problems
        from .errors import SdfcError, did_you_mean

        for name in changes:
            if name not in SETTING_NAMES:
                raise SdfcError(f"unknown setting '{name}'{did_you_mean(name, SETTING_NAMES)}")
        settings = replace(self.settings, **changes)
        try:
            settings_problems(settings)
        except Problem as p:
            raise SdfcError(p.message) from None
        return replace(self, settings=settings)


def primitives(node: Node):
    """Every primitive under a node, depth first, in source order."""
    if isinstance(node, Primitive):
        yield node
    else:
        for child in node.children:
            yield from primitives(child)
