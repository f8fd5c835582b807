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

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .model import Scene

__all__ = [
    "load", "parse_string", "to_sdf", "check_settings", "apply_overrides", "coerce_setting",
    "scene_difference", "scene_changes", "strip_spans", "SdfcError",
]

#: Names this package re-exports, each from the module that defines it, imported on first
#: use (PEP 562): importing the package (``sdfc --version`` does, for version.py) loads
#: none of the front end, and a paper JSON scene loads no lexer or evaluator.
_FROM = {
    "Problem": "checks", "check_settings": "checks", "settings_problems": "checks",
    "scene_changes": "compare", "scene_difference": "compare", "strip_spans": "compare",
    "evaluate_source": "evaluate", "to_sdf": "export", "Source": "lexer",
    "SETTING_NAMES": "model", "Scene": "model", "Settings": "model",
    "SdfcError": "errors", "did_you_mean": "errors", "format_diagnostic": "errors",
}


def __getattr__(name: str):
    module = _FROM.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_FROM))


def parse_string(text: str, filename: str = "<string>", include_path=(), *, frame=None, time=None,
                 fps=None, files=None, read=None) -> Scene:
    """Evaluate ``.sdf`` text; includes are relative to ``filename``'s folder and must lie
    under it or under a folder of ``include_path`` (the include policy, evaluate.py).
    ``frame``/``time``: the animation built-ins (default 0; give either, the other
    follows from ``fps``, by default the script's own). ``files`` (path -> text) stands
    in for the disk for included files, ``read`` collects every included file's text
    the same way (``evaluate.evaluate_source``)."""
    from .evaluate import evaluate_source
    from .lexer import Source

    src = Source(filename, text)
    if frame is None and time is None:
        return evaluate_source(src, include_path, files=files, read=read)
    if fps is None:
        fps = evaluate_source(src, include_path, files=files).settings.fps
    frame, time = frame_and_time(frame, time, fps)
    return evaluate_source(src, include_path, time=time, frame=frame, files=files, read=read)


def frame_and_time(frame, time, fps: float):
    """(frame, time) from either: time = frame / fps, frame = the one showing at time."""
    import math

    from .errors import SdfcError

    if time is None:
        return int(frame), int(frame) / fps
    time = float(time)
    if not math.isfinite(time) or time < 0:
        raise SdfcError(f"a time must be a finite number of seconds >= 0, got {time}")
    return (int(math.floor(time * fps + 1e-9)) if frame is None else int(frame)), time



def load(path, include_path=(), *, frame=None, time=None, **overrides) -> Scene:
    """Load a ``.sdf`` script or a paper ``.json`` scene, then apply setting overrides.
    ``frame``/``time``: evaluate an animated script at that frame or time (see
    ``parse_string``; an ``fps`` override sets the rate)."""
    from .errors import SdfcError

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
        scene = parse_string(text, path, include_path, frame=frame, time=time, fps=overrides.get("fps"))
    return apply_overrides(scene, overrides) if overrides else scene


def _setting_types() -> dict:
    """Each setting's field type by name, as text ('float', 'Vec3', ...)."""
    from dataclasses import fields

    from .model import Settings

    global _TYPES
    if _TYPES is None:
        _TYPES = {f.name: str(f.type) for f in fields(Settings)}
    return _TYPES


_TYPES = None


def coerce_setting(name: str, value):
    """A setting value from the command line (text) or Python, as its field's type."""
    from .errors import SdfcError, did_you_mean
    from .model import SETTING_NAMES

    if name not in SETTING_NAMES:
        raise SdfcError(f"unknown setting '{name}'{did_you_mean(name, SETTING_NAMES)}")
    typ = _setting_types()[name]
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
    from .errors import SdfcError
    from .expressions import ExprEvaluator, Scope, type_name
    from .lexer import Source
    from .parser import parse_expression

    typ = _setting_types()[name]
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
    from dataclasses import replace

    from .checks import Problem, settings_problems
    from .errors import SdfcError, format_diagnostic

    changes = {name: coerce_setting(name, value) for name, value in overrides.items()}
    settings = replace(scene.settings, **changes)
    try:
        found = settings_problems(settings)
    except Problem as p:
        raise SdfcError(p.message) from None
    warnings = tuple(format_diagnostic("warning", msg, None) for prop, msg in found if prop in changes)
    return replace(scene, settings=settings, warnings=scene.warnings + warnings)
