"""The Python API behind ``sdfc.render`` and the CLI: plan, compile, run, in one place."""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Dict, Optional

from sdfc.compiler import pipeline
from sdfc.compiler.frame import frame_spec
from sdfc.compiler.plan import RELAX_RANGE
from sdfc.language.errors import SdfcError, did_you_mean
from sdfc.language.model import Scene


@dataclass(eq=False)  # a record: never compared
class Rendered:
    # float32 H x W x 3, linear, unclamped average of the samples: runtime.library.Pixels
    # (the C buffer, read as numpy by ``rgb``) or a numpy array
    pixels: object
    plan: object
    stats: Optional[Dict] = None
    steps: Optional[object] = None  # numpy arrays, as RenderResult's
    lowlane: Optional[object] = None
    aov: Dict[str, object] = field(default_factory=dict)  # RenderResult.aov
    timings: Dict[str, float] = field(default_factory=dict)
    cache_hit: bool = False  # the kernels came from the kernel cache (no LLVM ran)
    frame: Optional[int] = None  # of an animated sequence (app/animation.py)
    time: Optional[float] = None

    @property
    def rgb(self):
        """The image as a numpy float32 H x W x 3 array."""
        from sdfc.runtime.library import as_array

        return as_array(self.pixels)


def _render_interruptible(runtime, spec, threads, collect, progress, aov=(), while_rendering=None):
    """Run the render in a helper thread (the ctypes call releases the GIL) while this
    thread waits, so Ctrl-C reaches Python at once: it sets the runtime's cancel flag,
    the workers stop handing out tiles, and KeyboardInterrupt goes on up with no image.
    ``progress(done, total)``, if given, is called about ten times a second.
    ``while_rendering()``, if given, runs once in this thread as soon as the render has
    started: work that must follow it anyway (loading the image library) overlaps it.
    It is a warm-up: an exception from it is dropped (the real work reports it later)."""
    import ctypes
    import threading

    from sdfc.runtime.library import RenderCancelled

    counter = (ctypes.c_int32 * 2)()
    cancel = (ctypes.c_int32 * 1)()
    outcome = {}

    running = threading.Event()

    def work():
        running.set()
        try:
            outcome["result"] = runtime.render(spec, threads=threads, collect=collect, progress=counter,
                                               aov=aov, cancel=cancel)
        except BaseException as exc:  # noqa: BLE001 - handed to the waiting thread
            outcome["error"] = exc

    worker = threading.Thread(target=work, name="sdfc-render", daemon=True)
    try:
        # start() inside: a Ctrl-C while start() waits for the thread to run must still
        # cancel the render, or the process would exit (or hang in its exit handlers)
        # with the runtime still tracing in that thread.
        worker.start()
        if while_rendering is not None:
            try:
                while_rendering()
            except Exception:  # noqa: BLE001 - a warm-up; what failed fails again where it matters
                pass
        while worker.is_alive():
            worker.join(0.1)
            if progress is not None and worker.is_alive():
                progress(counter[0], counter[1])
    except KeyboardInterrupt:
        cancel[0] = 1
        # running is set by the thread itself, after the threading module marks it
        # started: then join() is allowed; if start() was interrupted before the thread
        # existed, it never is.
        if running.wait(timeout=5.0):
            worker.join()  # the runtime sees the flag before its next tile
        raise
    if "error" in outcome:
        if isinstance(outcome["error"], RenderCancelled):
            raise KeyboardInterrupt
        raise outcome["error"]
    if progress is not None:
        progress(counter[1], counter[1])
    return outcome["result"]


def kernel_scene(scene: Scene) -> Scene:
    """The scene without its display settings (display, exposure), which change only how
    the image is written: scenes that differ in them share plans and cached kernels."""
    from sdfc.language.model import DISPLAY_SETTINGS, Settings

    neutral = {name: getattr(Settings(), name) for name in DISPLAY_SETTINGS}
    if all(getattr(scene.settings, k) == v for k, v in neutral.items()):
        return scene
    return scene.with_settings(**neutral)


#: What ``render_scene`` (and so ``sdfc.render``) takes besides render settings.
RENDER_OPTIONS = ("threads", "stats", "mode", "target", "specialize", "plan", "progress", "aov", "warn",
                  "while_rendering")
#: Plan fields it passes to the decider (None: decide).
PLAN_OPTIONS = ("decide", "tables", "object_min", "mixed_threshold", "tile", "cone", "skip_origin", "segments",
                "relax", "plane_steps")
MAX_THREADS = 1024


def _check_int(name: str, value, low: int, high: int):
    if type(value) is not int:
        raise SdfcError(f"{name} must be a whole number, got {value!r}"[:200])
    if not low <= value <= high:
        raise SdfcError(f"{name} must be between {low} and {high}, got {value}")


def _check_choice(name: str, value, choices):
    if value is not None and value not in choices:
        hint = did_you_mean(str(value), choices) if isinstance(value, str) else ""
        raise SdfcError(f"{name} must be one of {', '.join(choices)}, got {value!r}{hint}"[:300])


def check_options(options: dict) -> None:
    """The options of ``render_scene``, checked for API callers as the CLI's flags are."""
    from sdfc.compiler.layouts import NAMES
    from sdfc.compiler.plan import DECIDE_MODES, TARGET_CHOICES

    known = RENDER_OPTIONS + PLAN_OPTIONS
    for name in options:
        if name not in known:
            from sdfc.language.model import SETTING_NAMES

            hint = did_you_mean(name, known + SETTING_NAMES)
            raise SdfcError(f"unknown option '{name}'{hint}")
    if "threads" in options:
        _check_int("threads", options["threads"], 0, MAX_THREADS)
    _check_choice("mode", options.get("mode"), (*NAMES, "auto"))
    _check_choice("target", options.get("target"), TARGET_CHOICES)
    _check_choice("decide", options.get("decide"), DECIDE_MODES)
    for name in ("stats", "specialize", "cone", "skip_origin", "segments", "plane_steps"):
        if name in options and type(options[name]) is not bool:
            raise SdfcError(f"{name} must be True or False, got {options[name]!r}"[:200])
    relax = options.get("relax")
    if relax is not None and (type(relax) not in (int, float) or not (relax == 0 or RELAX_RANGE[0] <= relax
                                                                        <= RELAX_RANGE[1])):
        raise SdfcError(f"relax must be 0 (off) or a step factor from {RELAX_RANGE[0]:g} to "
                        f"{RELAX_RANGE[1]:g}, got {relax!r}"[:200])
    if options.get("tables") is not None and type(options["tables"]) is not bool:
        raise SdfcError(f"tables must be True, False or None, got {options['tables']!r}"[:200])
    for name, low, high in (("object_min", 1, 1 << 20), ("mixed_threshold", 0, 64), ("tile", 1, 256)):
        if options.get(name) is not None:
            _check_int(name, options[name], low, high)
    if options.get("progress") is not None and not callable(options["progress"]):
        raise SdfcError("progress must be a function progress(done, total)")
    if options.get("while_rendering") is not None and not callable(options["while_rendering"]):
        raise SdfcError("while_rendering must be a function of no arguments")


def check_scene_model(scene) -> None:
    """The one validation every scene gets before it is compiled, however it was made
    (script, JSON, ``with_settings`` or model classes by hand): ``checks.scene_problems``
    plus the march budget (``checks.march_budget``)."""
    from sdfc.language import checks

    if not isinstance(scene, Scene):
        raise SdfcError(f"expected a Scene (from sdfc.load), got {type(scene).__name__}")
    checks.check_scene(scene)
    try:
        checks.march_budget(scene.settings, len(scene.lights))
    except checks.Problem as p:
        raise SdfcError(p.message) from None


def render_scene(scene: Scene, *, threads: int = 0, stats: bool = False, mode: Optional[str] = None,
                 target: Optional[str] = None, specialize: bool = True, plan=None, progress=None,
                 aov=(), warn=None, while_rendering=None, **plan_fields) -> Rendered:
    """Plan, compile and render. ``progress(done, total)``, if given, is called about ten
    times a second with the tiles finished so far. ``aov``: primary-hit outputs (depth,
    normal, object; steps needs ``stats``), in ``.aov``. Every option and the scene are
    validated first (``check_options``, ``check_scene_model``). Ctrl-C (KeyboardInterrupt)
    during the render stops it within about a tile's time and propagates; nothing is
    returned. ``while_rendering()``: run once while the render runs (``_render_interruptible``)."""
    from sdfc.runtime.library import AOV_ARRAYS, Runtime

    check_options({"threads": threads, "stats": stats, "mode": mode, "target": target,
                   "specialize": specialize, "progress": progress, "aov": aov,
                   "while_rendering": while_rendering, **plan_fields})
    check_scene_model(scene)
    if mode == "auto":
        mode = None
    s = scene.settings
    scene = kernel_scene(scene)
    t0 = time.perf_counter()
    if plan is None:
        plan = pipeline.plan_for(scene, mode=mode, target=target, specialize=specialize, stats=stats,
                                 **plan_fields)
    else:
        plan = plan.with_(stats=stats, specialize=specialize, precision=s.precision)
    t1 = time.perf_counter()
    cs = pipeline.compile_scene(scene, plan, warn=warn)
    t2 = time.perf_counter()
    spec = frame_spec(cs, s.width, s.height)
    runtime_aov = tuple(a for a in aov if a in AOV_ARRAYS)
    res = _render_interruptible(Runtime.load(), spec, threads, stats, progress, runtime_aov, while_rendering)
    t3 = time.perf_counter()
    timings = {"plan": t1 - t0, **cs.timings, "compile": t2 - t1, "render": t3 - t2}
    return Rendered(res.pixels, cs.plan, res.stats if stats else None, res.steps, res.lowlane, res.aov, timings,
                    cs.cache_hit)


def render(scene: Scene, width: Optional[int] = None, height: Optional[int] = None, **options):
    """Render to a float32 H x W x 3 array. ``options``: threads, mode, target, stats,
    and any render setting by name (samples=3, hit_epsilon=1e-4, ...)."""
    from sdfc.language.model import SETTING_NAMES

    if not isinstance(scene, Scene):
        raise SdfcError(f"expected a Scene (from sdfc.load), got {type(scene).__name__}")
    changes = {k: options.pop(k) for k in list(options) if k in SETTING_NAMES}
    if width is not None:
        changes["width"] = width
    if height is not None:
        changes["height"] = height
    check_options(options)
    if changes:
        scene = scene.with_settings(**changes)
    return render_scene(scene, **options).rgb
