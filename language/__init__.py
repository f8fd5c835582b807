"""The sdfc front end: ``.sdf`` scripts (and the paper's JSON scenes) -> the scene model.

    scene = load("examples/easy_scene.sdf", width=320)   # overrides are Settings fields
    scene = parse_string("sphere { radius 1 material { color (1, 0, 0) } }")
    text = to_sdf(scene)                                  # what `sdfc import` writes

Every failure is an ``SdfcError`` with a span (file, line, column) when it has a place
in a file; warnings are formatted strings in ``Scene.warnings``. The pipeline is
``lexer`` -> ``parser`` -> ``evaluate`` (using ``expressions``, ``transforms``,
``checks``); ``export`` goes back from the model to text.
"""
from __future__ import annotations

from dataclasses import fields, replace

from .checks import Problem, check_settings, settings_problems
from .compare import scene_difference, strip_spans
from .errors import SdfcError, did_you_mean, format_diagnostic
from .evaluate import evaluate_source
from .export import to_sdf
from .lexer import Source
from .model import SETTING_NAMES, Scene, Settings

__all__ = [
    "load", "parse_string", "to_sdf", "check_settings", "apply_overrides", "coerce_setting",
    "scene_difference", "strip_spans", "SdfcError",
]


def parse_string(text: str, filename: str = "<string>", include_path=()) -> Scene:
    """Evaluate ``.sdf`` text; includes are relative to ``filename``'s folder and must lie
    under it or under a folder of ``include_path`` (the include policy, evaluate.py)."""
    return evaluate_source(Source(filename, text), include_path)


def load(path, include_path=(), **overrides) -> Scene:
    """Load a ``.sdf`` script or a paper ``.json`` scene, then apply setting overrides."""
    path = str(path)
    if path.lower().endswith(".json"):
        from .paper_json import load_paper_json

        scene = load_paper_json(path)
    else:
        from .files import FileProblem, read_text

        try:
            text = read_text(path)
        except FileProblem as exc:
            raise SdfcError(f"cannot read '{path}': {exc}") from None
        scene = parse_string(text, path, include_path)
    return apply_overrides(scene, overrides) if overrides else scene


_TYPES = {f.name: str(f.type) for f in fields(Settings)}


def coerce_setting(name: str, value):
    """A setting value from the command line (text) or Python, as its field's type."""
    if name not in SETTING_NAMES:
        raise SdfcError(f"unknown setting '{name}'{did_you_mean(name, SETTING_NAMES)}")
    typ = _TYPES[name]
    if not isinstance(value, str):
        if typ == "float" and type(value) is int:
            return float(value)
        if typ == "Vec3" and isinstance(value, (list, tuple)):
            return tuple(float(c) if type(c) is int else c for c in value)
        return value
    return parse_setting_value(name, value)


def parse_setting_value(name: str, text: str):
    """A setting's value written as text, read by the language's own expression parser
    (``(0.2, 0.3, 0.5)``, ``1e-4``, ``2 * pi``, ``f64``), so ``--set`` accepts exactly
    what a ``render`` block does. Three bare comma-separated numbers are a vector too."""
    from .blocks import PROPS, VEC, WORD
    from .expressions import ExprEvaluator, Scope, type_name
    from .parser import parse_expression

    typ = _TYPES[name]
    shown = text if len(text) <= 60 else text[:57] + "..."
    want = {"int": "a whole number", "float": "a number", "Vec3": "a vector like (0, 0, 0)", "str": "a name"}[typ]
    stripped = text.strip()
    if PROPS["render"][name] == WORD:
        if not stripped.isidentifier():
            raise SdfcError(f"{name} must be {want}, got '{shown}'")
        return stripped
    if PROPS["render"][name] == VEC and "," in stripped and not stripped.startswith("("):
        stripped = f"({stripped})"
    src = Source(f"<{name}>", stripped)
    try:
        node = parse_expression(src)
        value = ExprEvaluator(lambda: "").value(node, Scope(), src)
    except SdfcError:
        raise SdfcError(f"{name} must be {want}, got '{shown}'") from None
    if typ == "Vec3":
        if type(value) is not tuple:
            raise SdfcError(f"{name} must be {want}, got {type_name(value)} '{shown}'")
        return value
    if type(value) is not float:
        raise SdfcError(f"{name} must be {want}, got {type_name(value)} '{shown}'")
    if typ == "int":
        if value != int(value):
            raise SdfcError(f"{name} must be {want}, got '{shown}'")
        return int(value)
    return value


def apply_overrides(scene: Scene, overrides: dict) -> Scene:
    """Replace settings by name (``--set name=value``), checked like the script's own."""
    changes = {name: coerce_setting(name, value) for name, value in overrides.items()}
    settings = replace(scene.settings, **changes)
    try:
        found = settings_problems(settings)
    except Problem as p:
        raise SdfcError(p.message) from None
    warnings = tuple(format_diagnostic("warning", msg, None) for prop, msg in found if prop in changes)
    return replace(scene, settings=settings, warnings=scene.warnings + warnings)
