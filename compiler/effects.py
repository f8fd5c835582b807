"""Effect analysis: which effects this scene needs, each with the source that requires it.

A pass from the scene model to ``Effects``. Code generation and the runtime variant
include only what is listed here; everything else is absent from the code, not skipped
at run time. Every decision keeps a human reason ("reflections: material chrome,
a.sdf:12, reflection 0.5") for ``sdfc plan``.

What each decision switches (the specialized build; ``Plan.specialize=False`` compiles
everything in and turns it off through data instead):

- shadows: the ``sdfc_shadow`` kernel and the runtime's shadow pass (SDFC_FX_SHADOWS);
  per light, a light with ``shadows false`` spawns no shadow rays in either build;
- specular: the highlight and its power (SDFC_FX_SPECULAR), on when some ks > 0 and a
  light exists (the paper weights the highlight by ks = reflection);
- reflections: the bounce loop (SDFC_FX_REFLECT), up to the configured depth: a mirror
  ray may meet a reflective object again (self-hits included, at grazing angles), so
  no smaller depth is provably enough;
- soft shadows (opt-in: a light with ``softness`` > 0): the ``sdfc_soft_shadow`` kernel,
  which also tracks the penumbra, in place of ``sdfc_shadow``, and the runtime's
  visibility-weighted shading (SDFC_FX_SOFT);
- ambient (opt-in: the ``ambient`` setting > 0): the ambient term (SDFC_FX_AMBIENT);
- ambient occlusion (opt-in: ambient on and a material with ``ao`` > 0): the
  ``sdfc_occlusion`` kernel and its call (SDFC_FX_AO). The opt-in effects are compiled in
  only where a scene asks for them, in the generic build too (they are not part of the
  paper's model, whose variant the generic build runs);
- shape kinds, rotations, scale, CSG, smooth operators: code exists per object only
  (compiler/objects.py), so an absent kind or an unrotated box costs nothing;
- lights, supersampling, f64: reported; the runtime loops over lights and samples
  from the frame, and the precision is the plan's.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Iterable, List, Tuple

from sdfc.language.model import KINDS, Csg, Primitive, Scene, SceneObject, Span, primitives
from sdfc.language.shapes import SHAPES

_MATRIX_KINDS = tuple(k for k, shape in SHAPES.items() if shape.frame)  # spheres and planes never multiply
_FRAMED = "/".join(_MATRIX_KINDS)  # "box/boxframe/torus" in the report
_FRAMED_OR = ", ".join(_MATRIX_KINDS[:-1]) + " or " + _MATRIX_KINDS[-1]


@dataclass(frozen=True)
class Effect:
    name: str
    on: bool
    reason: str

    def __str__(self) -> str:
        return f"{self.name}: {self.reason}"


@dataclass(frozen=True)
class Effects:
    shadows: bool
    specular: bool
    reflections: bool
    reflection_depth: int  # depth the code supports (0 when nothing reflects)
    kinds: Tuple[str, ...]
    rotated: int  # primitives that need a matrix multiply
    csg: bool
    smooth: bool
    lights: int
    samples: int
    f64: bool
    report: Tuple[Effect, ...]  # the specialized build: what is compiled in and why
    shadow_lights: Tuple[bool, ...] = ()  # per light: spawns shadow rays
    generic_report: Tuple[Effect, ...] = ()  # the same for Plan.specialize=False
    soft: bool = False  # a shadowing light has softness > 0 (opt-in)
    ambient: bool = False  # the ambient setting is > 0 (opt-in)
    ao: bool = False  # ambient, and a material with ao > 0 (opt-in)

    @property
    def runtime_flags(self) -> int:
        """SDFC_FX_* bits of runtime/sdfc_abi.h."""
        return (1 if self.shadows else 0) | (2 if self.specular else 0) | (4 if self.reflections else 0) \
            | self.opt_in_flags

    @property
    def opt_in_flags(self) -> int:
        """The SDFC_FX_* bits of the opt-in effects (the same in the generic build)."""
        return (8 if self.soft else 0) | (16 if self.ambient else 0) | (32 if self.ao else 0)


def report_lines(effects: Effects, specialize: bool = True) -> List[str]:
    """The report as ``sdfc plan`` prints it: compiled in, then left out."""
    report = effects.report if specialize else effects.generic_report
    head = "effects compiled in:" if specialize else \
        "effects compiled in (generic build: every effect, unused ones switched off by data):"
    lines = [head] + [f"  {e}" for e in report if e.on]
    lines += ["effects left out:"] + ([f"  {e}" for e in report if not e.on] or ["  none"])
    return lines


def where(span: Span) -> str:
    """'scene.sdf:12', or '(no source)' for built-in defaults."""
    return f"{os.path.basename(span.file)}:{span.line}" if span.line > 0 else "(no source)"


def _object_name(o: SceneObject, index: int) -> str:
    kind = o.node.op if isinstance(o.node, Csg) else o.kind
    return f"{kind} '{o.name}'" if o.name else f"{kind} #{index}"


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" + ("" if n == 1 else "s")


def _material_name(m) -> str:
    return "an inline material" if m.name.startswith("inline") else f"material {m.name}"


def _listing(items: List[str], limit: int = 3) -> str:
    more = len(items) - limit
    return ", ".join(items[:limit]) + (f" and {more} more" if more > 0 else "")


def _at(prims, scale: bool = False) -> List[str]:
    """'box at file:line' of each primitive (and its scale): for the few a listing shows."""
    return [f"{p.kind} at {where(p.span)}" + (f" (scale {p.transform.scale:g})" if scale else "") for p in prims]


def _csg_nodes(node) -> Iterable[Csg]:
    if isinstance(node, Csg):
        yield node
        for child in node.children:
            yield from _csg_nodes(child)


# What leaving a runtime effect out removes (specialized build), and which frame data
# switches it off instead (generic build).
_REMOVED = {"reflections": "no bounce loop", "specular": "no highlight, no power",
            "shadows": "no shadow kernel, no shadow pass"}
_DATA_SWITCH = {"reflections": "ks and reflection_depth in the frame", "specular": "ks in the frame",
                "shadows": "the lights' shadow flags"}


def _reflections(scene: Scene, users) -> Tuple[bool, int, str]:
    s = scene.settings
    refl = [(m, i) for m, i in users if m.reflection > 0]
    if not refl:
        return False, 0, "no material has reflection > 0"
    if s.reflection_depth <= 0:
        return False, 0, f"reflection_depth is 0 ({where(s.span)})"
    m, i = refl[0]
    more = f"; {_count(len(refl) - 1, 'more reflective material')}" if len(refl) > 1 else ""
    return True, s.reflection_depth, (
        f"{_material_name(m)} ({_object_name(scene.objects[i], i)}), {where(m.span)}, "
        f"reflection {m.reflection:g}{more}; up to {s.reflection_depth} bounces "
        f"(the configured depth: a mirror ray may meet a reflective object again)")


def _specular(scene: Scene, users) -> Tuple[bool, str]:
    shiny = [(m, i) for m, i in users if m.reflection > 0]
    if not shiny:
        return False, "no material has ks = reflection > 0"
    if not scene.lights:
        return False, "no lights"
    m, i = shiny[0]
    return True, (f"{_material_name(m)} ({_object_name(scene.objects[i], i)}), {where(m.span)}, "
                  f"ks = reflection {m.reflection:g}, shininess {m.shininess:g}")


def _shadows(scene: Scene) -> Tuple[Tuple[bool, ...], str, List[Effect]]:
    """(per light: spawns shadow rays, the scene-wide fact, one entry per light)."""
    per_light = tuple(bool(l.shadows) and bool(scene.objects) for l in scene.lights)
    casting = [k for k, on in enumerate(per_light) if on]
    if casting:
        share = (f"every light casts shadows ({len(casting)})" if len(casting) == len(scene.lights)
                 else f"{len(casting)} of {_count(len(scene.lights), 'light')} cast shadows")
        fact = f"{share}, the first at {where(scene.lights[casting[0]].span)}"
    elif not scene.lights:
        fact = "no lights"
    elif not scene.objects:
        fact = "no objects to cast shadows"
    else:
        fact = "every light says shadows false"
    lights = []
    for k, (light, on) in enumerate(zip(scene.lights, per_light)):
        why = "casts shadows" if on else ("shadows false: no shadow rays" if not light.shadows
                                          else "nothing to cast them: no shadow rays")
        lights.append(Effect(f"shadows from light {k + 1}", on, f"{where(light.span)}, {why}"))
    return per_light, fact, lights


def _soft(scene: Scene, per_light) -> Tuple[bool, str]:
    soft = [(k, l) for k, (l, on) in enumerate(zip(scene.lights, per_light)) if on and l.softness > 0]
    if not soft:
        return False, ("no shadow-casting light has softness > 0: hard shadows only, "
                       "no penumbra tracking" if any(per_light) else "no shadows")
    k, light = soft[0]
    more = f"; {_count(len(soft) - 1, 'more soft light')}" if len(soft) > 1 else ""
    return True, (f"light {k + 1} at {where(light.span)}, softness {light.softness:g}{more}: "
                  "sdfc_soft_shadow tracks each shadow ray's penumbra (hard lights ride along "
                  "with softness 0)")


def _ambient(scene: Scene, users) -> Tuple[bool, bool, str, str]:
    s = scene.settings
    if max(s.ambient) <= 0.0:
        return False, False, "ambient is 0: no ambient term", "ambient is 0: nothing to occlude"
    if not scene.objects:
        return False, False, "no objects to light", "no objects"
    amb = (f"ambient ({s.ambient[0]:g}, {s.ambient[1]:g}, {s.ambient[2]:g}) at {where(s.span)}: "
           "kd * color * ambient at every hit")
    occluded = [(m, i) for m, i in users if m.ao > 0]
    if not occluded:
        return True, False, amb, "no material has ao > 0: the ambient term is not occluded"
    m, i = occluded[0]
    more = f"; {_count(len(occluded) - 1, 'more occluded material')}" if len(occluded) > 1 else ""
    return True, True, amb, (f"{_material_name(m)} ({_object_name(scene.objects[i], i)}), {where(m.span)}, "
                             f"ao {m.ao:g}{more}: sdfc_occlusion samples the distance 5 times along "
                             f"the normal, out to ao_radius {s.ao_radius:g}")


def _runtime_effect(name: str, on: bool, fact: str, specialize: bool) -> Effect:
    if not specialize:
        state = "in use" if on else f"switched off by {_DATA_SWITCH[name]}"
        return Effect(name, True, f"compiled in, {state}: {fact}")
    return Effect(name, on, fact if on else f"{fact}: {_REMOVED[name]}")


def _geometry(scene: Scene):
    """(kinds, rotated count, csg, smooth, report entries) for the shapes."""
    first = {}  # kind -> (count, index of the first object with one, span)
    rotated, scaled, plain = [], [], 0  # (object index, primitive or None: a written row)
    csg_objs, smooth = [], []
    objects = scene.objects
    for i, o in objects.singles():
        # most objects of a big scene are one primitive: no walk, no CSG nodes
        for prim in (o.node,) if type(o.node) is Primitive else primitives(o.node):
            n, at, span = first.get(prim.kind, (0, i, prim.span))
            first[prim.kind] = (n + 1, at, span)
            if prim.kind not in _MATRIX_KINDS:
                continue
            if prim.transform.rotated:
                rotated.append((i, prim))
            elif prim.transform.scale != 1.0:
                scaled.append((i, prim))
            else:
                plain += 1
        if type(o.node) is Primitive:
            continue
        nodes = list(_csg_nodes(o.node))
        if nodes:
            csg_objs.append(f"{_object_name(o, i)} at {where(o.span)}")
        smooth += [f"{where(n.span)} ({n.op + ', ' if n.op != 'smooth_union' else ''}radius {n.radius:g})"
                   for n in nodes if n.op.startswith("smooth_")]
    if objects.columnar:
        plain += _row_geometry(objects, first, rotated, scaled)
    rotated = _prims(objects, rotated)
    scaled = _prims(objects, scaled)
    shapes = []
    for kind in KINDS:
        if kind in first:
            n, _, span = first[kind]
            shapes.append(Effect(f"shape {kind}", True, f"{_count(n, 'primitive')}, the first at {where(span)}"))
        else:
            shapes.append(Effect(f"shape {kind}", False, "none in the scene: no code"))
    rep = []
    if rotated:
        rep.append(Effect("rotations", True, f"{_count(len(rotated), 'rotated primitive')} "
                          f"({_listing(_at(rotated[:4]) + rotated[4:])}) multiply by a 3x3 matrix; "
                          f"{_count(plain, f'unrotated {_FRAMED} primitive')} by none"))
    else:
        rep.append(Effect("rotations", False, f"no rotated {_FRAMED_OR}: no matrix multiply "
                          "(spheres and planes never need one)"))
    if scaled:
        rep.append(Effect("scale", True, f"{_count(len(scaled), 'scaled, unrotated primitive')} "
                          f"({_listing(_at(scaled[:4], True) + scaled[4:])}) multiply by a diagonal and "
                          "scale the distance"))
    else:
        rep.append(Effect("scale", False, f"no scaled {_FRAMED_OR}"))
    if csg_objs:
        rep.append(Effect("csg", True, f"{_count(len(csg_objs), 'CSG object')}: {_listing(csg_objs)}"))
    else:
        rep.append(Effect("csg", False, "no CSG: no operator code"))
    if smooth:
        rep.append(Effect("smooth operators", True, f"{_count(len(smooth), 'smooth operator')}: {_listing(smooth)}"))
    else:
        rep.append(Effect("smooth operators", False, "no smooth operator"))
    # The generic build folds no transform: every box, frame and torus multiplies.
    n_matrix = len(rotated) + len(scaled) + plain
    generic = [Effect("rotations", n_matrix > 0,
                      f"generic build: every {_FRAMED} ({n_matrix}) does the full matrix "
                      "multiply and distance scale, with constants read from data"
                      if n_matrix else f"no {_FRAMED_OR}")]
    kinds = tuple(k for k in KINDS if k in first)
    return kinds, len(rotated), bool(csg_objs), bool(smooth), shapes + rep, shapes + generic + rep[2:]


def _row_geometry(objects, first, rotated, scaled) -> int:
    """``_geometry``'s loop over the primitives as rows (language/objects.py, a columnar
    scene), the same tests as arrays; returns how many of them are plain framed ones."""
    import numpy as np

    from sdfc.language.objects import KIND_CODE

    w = objects.rows
    for kind in np.unique(w.kind).tolist():
        kind = KINDS[kind]
        mine = np.flatnonzero(w.kind == KIND_CODE[kind])
        n, at, span = first.get(kind, (0, len(objects), None))
        if w.index[mine[0]] < at:
            at, span = int(w.index[mine[0]]), objects[int(w.index[mine[0]])].node.span
        first[kind] = (n + len(mine), at, span)
    framed = np.isin(w.kind, [KIND_CODE[k] for k in _MATRIX_KINDS])
    inv = 1.0 / w.scale
    ident = np.zeros_like(w.matrix)
    ident[:, 0] = ident[:, 4] = ident[:, 8] = inv
    turned = framed & (np.abs(w.matrix - ident) > 1e-15).any(axis=1)  # Transform.rotated
    sized = framed & ~turned & (w.scale != 1.0)
    for found, these in ((rotated, turned), (scaled, sized)):
        at = w.index[these]
        found += [(i, None) for i in at[:_NAMED].tolist()]  # the first few, to be named
        found.append((len(objects), len(at) - min(len(at), _NAMED)))  # and how many more
    return int((framed & ~turned & ~sized).sum())


_NAMED = 4  # primitives a listing names (``_listing``: the rest are counted)


def _prims(objects, found):
    """The primitives of (index, primitive or None) entries in object order, the first
    _NAMED made (the rest are counted: a rows' entry (len(objects), n) stands for n more)."""
    more = sum(n for i, n in found if i == len(objects))
    found = sorted((e for e in found if e[0] < len(objects)), key=lambda e: e[0])
    out = [p if p is not None or k >= _NAMED else objects[i].node for k, (i, p) in enumerate(found)]
    return out + [None] * more


def analyze(scene: Scene) -> Effects:
    s = scene.settings
    users = scene.objects.material_users()  # (material, first object using it), in file order
    reflections, depth, refl_fact = _reflections(scene, users)
    specular, spec_fact = _specular(scene, users)
    per_light, shadow_fact, light_effects = _shadows(scene)
    kinds, rotated, csg, smooth, geometry, generic_geometry = _geometry(scene)
    soft, soft_fact = _soft(scene, per_light)
    ambient, ao, amb_fact, ao_fact = _ambient(scene, users)
    opt_in = [Effect("soft shadows", soft, soft_fact), Effect("ambient", ambient, amb_fact),
              Effect("ambient occlusion", ao, ao_fact)]

    def runtime_effects(specialize: bool):
        return [_runtime_effect("reflections", reflections, refl_fact, specialize),
                _runtime_effect("specular", specular, spec_fact, specialize),
                _runtime_effect("shadows", any(per_light), shadow_fact, specialize)] + light_effects + opt_in

    common = []
    if scene.lights:
        common.append(Effect("lights", True, f"{_count(len(scene.lights), 'light')}: "
                             + _listing([where(l.span) for l in scene.lights], 4)))
    else:
        common.append(Effect("lights", False, "no lights: hits shade black"))
    n = s.samples
    rest = [Effect("supersampling", n > 1, f"{n}x{n} samples ({s.pattern}), {n * n} primary rays per pixel"
                   if n > 1 else "1 primary ray per pixel"),
            Effect("f64", s.precision == "f64", f"precision f64 ({where(s.span)})"
                   if s.precision == "f64" else "f32 kernels")]
    return Effects(
        shadows=any(per_light), specular=specular, reflections=reflections, reflection_depth=depth,
        kinds=kinds, rotated=rotated, csg=csg, smooth=smooth,
        lights=len(scene.lights), samples=n, f64=s.precision == "f64",
        report=tuple(runtime_effects(True) + common + geometry + rest), shadow_lights=per_light,
        generic_report=tuple(runtime_effects(False) + common + generic_geometry + rest),
        soft=soft, ambient=ambient, ao=ao,
    )
