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
from typing import TYPE_CHECKING

from .errors import SdfcError, did_you_mean, format_diagnostic

__all__ = [
    "load", "parse_string", "to_sdf", "check_settings", "apply_overrides", "coerce_setting",
    "scene_difference", "scene_changes", "strip_spans", "SdfcError",
]

if TYPE_CHECKING:
    from .model import Scene

# Imported when first used (PEP 562), so importing one submodule (``sdfc.language.version``
# for ``sdfc --version``, ``model`` for the command line's options) loads no parser.
_LAZY = {
    "Problem": "checks", "check_settings": "checks", "settings_problems": "checks",
    "scene_changes": "compare", "scene_difference": "compare", "strip_spans": "compare",
    "evaluate_source": "evaluate", "to_sdf": "export", "Source": "lexer",
    "SETTING_NAMES": "model", "Scene": "model", "Settings": "model",
}


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def parse_string(text: str, filename: str = "<string>") -> "Scene":
    """Evaluate ``.sdf`` text; includes are relative to ``filename``'s folder."""
    from .evaluate import evaluate_source
    from .lexer import Source

    return evaluate_source(Source(filename, text))


def load(path, **overrides) -> "Scene":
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


def coerce_setting(name: str, value):
    """A setting value from the command line (text) or Python, as its field's type."""
    from .model import SETTING_NAMES, Settings

    if name not in SETTING_NAMES:
        raise SdfcError(f"unknown setting '{name}'{did_you_mean(name, SETTING_NAMES)}")
    typ = next(str(f.type) for f in fields(Settings) if f.name == name)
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


def apply_overrides(scene: "Scene", overrides: dict) -> "Scene":
    """Replace settings by name (``--set name=value``), checked like the script's own."""
    from .checks import Problem, settings_problems

    changes = {name: coerce_setting(name, value) for name, value in overrides.items()}
    settings = replace(scene.settings, **changes)
    try:
        found = settings_problems(settings)
    except Problem as p:
        raise SdfcError(p.message) from None
    warnings = tuple(format_diagnostic("warning", msg, None) for prop, msg in found if prop in changes)
    return replace(scene, settings=settings, warnings=scene.warnings + warnings)
