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


def parse_string(text: str, filename: str = "<string>", *, files=None, read=None) -> Scene:
    """Evaluate ``.sdf`` text; includes are relative to ``filename``'s folder. ``files``
    (path -> text) stands in for the disk for included files, ``read`` collects every
    included file's text the same way (``evaluate.evaluate_source``)."""
    return evaluate_source(Source(filename, text), files, read)


def load(path, **overrides) -> Scene:
    """Load a ``.sdf`` script or a paper ``.json`` scene, then apply setting overrides."""
    path = str(path)
    if path.lower().endswith(".json"):
        from .paper_json import load_paper_json

        scene = load_paper_json(path)
    else:
        try:
            with open(path, encoding="utf-8-sig") as fh:
                text = fh.read()
        except OSError as exc:
            raise SdfcError(f"cannot read '{path}': {exc.strerror}") from None
        except UnicodeDecodeError:
            raise SdfcError(f"cannot read '{path}': not UTF-8 text") from None
        scene = parse_string(text, path)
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
    text = value.strip()
    try:
        if typ == "int":
            number = float(text)
            if number != int(number):
                raise ValueError
            return int(number)
        if typ == "float":
            return float(text)
        if typ == "Vec3":
            parts = text.strip("()").split(",")
            if len(parts) != 3:
                raise ValueError
            return tuple(float(p) for p in parts)
    except (ValueError, OverflowError):
        want = {"int": "a whole number", "float": "a number", "Vec3": "three numbers like 0,0,0"}[typ]
        raise SdfcError(f"{name} must be {want}, got '{value}'") from None
    return text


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
