"""The Python API behind ``sdfc.render`` and the CLI: plan, compile, run, in one place."""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Dict, Optional

import numpy as np

from sdfc.compiler import pipeline
from sdfc.compiler.frame import frame_spec
from sdfc.language.model import Scene


@dataclass
class Rendered:
    rgb: np.ndarray  # float32 H x W x 3, linear, unclamped average of the samples
    plan: object
    stats: Optional[Dict] = None
    steps: Optional[np.ndarray] = None
    lowlane: Optional[np.ndarray] = None
    aov: Dict[str, np.ndarray] = field(default_factory=dict)  # RenderResult.aov
    timings: Dict[str, float] = field(default_factory=dict)


def _render_watched(runtime, spec, threads, collect, progress, aov=()):
    """Run the render while a helper thread reports (tiles done, tile count) to
    ``progress`` every 0.1 s; the ctypes call releases the GIL, so the thread runs."""
    import ctypes
    import threading

    counter = (ctypes.c_int32 * 2)()
    done = threading.Event()

    def watch():
        while not done.wait(0.1):
            progress(counter[0], counter[1])

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    try:
        return runtime.render(spec, threads=threads, collect=collect, progress=counter, aov=aov)
    finally:
        done.set()
        watcher.join()
        progress(counter[1], counter[1])


def kernel_scene(scene: Scene) -> Scene:
    """The scene without its display settings (display, exposure), which change only how
    the image is written: scenes that differ in them share plans and cached kernels."""
    from sdfc.language.model import DISPLAY_SETTINGS, Settings

    neutral = {name: getattr(Settings(), name) for name in DISPLAY_SETTINGS}
    if all(getattr(scene.settings, k) == v for k, v in neutral.items()):
        return scene
    return scene.with_settings(**neutral)


def render_scene(scene: Scene, *, threads: int = 0, stats: bool = False, mode: Optional[str] = None,
                 target: Optional[str] = None, specialize: bool = True, plan=None, progress=None,
                 aov=(), **plan_fields) -> Rendered:
    """Plan, compile and render. ``progress(done, total)``, if given, is called from a
    helper thread about ten times a second with the tiles finished so far. ``aov``:
    primary-hit outputs (depth, normal, object; steps needs ``stats``), in ``.aov``."""
    from sdfc.runtime.library import AOV_ARRAYS, Runtime

    s = scene.settings
    scene = kernel_scene(scene)
    t0 = time.perf_counter()
    if plan is None:
        plan = pipeline.plan_for(scene, mode=mode, target=target, specialize=specialize, stats=stats,
                                 **plan_fields)
    else:
        plan = plan.with_(stats=stats, specialize=specialize, precision=s.precision)
    t1 = time.perf_counter()
    cs = pipeline.compile_scene(scene, plan)
    t2 = time.perf_counter()
    spec = frame_spec(cs, s.width, s.height)
    runtime_aov = tuple(a for a in aov if a in AOV_ARRAYS)
    if progress is None:
        res = Runtime.load().render(spec, threads=threads, collect=stats, aov=runtime_aov)
    else:
        res = _render_watched(Runtime.load(), spec, threads, stats, progress, runtime_aov)
    t3 = time.perf_counter()
    timings = {"plan": t1 - t0, **cs.timings, "compile": t2 - t1, "render": t3 - t2}
    return Rendered(res.rgb, cs.plan, res.stats if stats else None, res.steps, res.lowlane, res.aov, timings)


def render(scene: Scene, width: Optional[int] = None, height: Optional[int] = None, **options) -> np.ndarray:
    """Render to a float32 H x W x 3 array. ``options``: threads, mode, target, stats,
    and any render setting by name (samples=3, hit_epsilon=1e-4, ...)."""
    from sdfc.language.model import SETTING_NAMES

    changes = {k: options.pop(k) for k in list(options) if k in SETTING_NAMES}
    if width is not None:
        changes["width"] = width
    if height is not None:
        changes["height"] = height
    if changes:
        scene = scene.with_settings(**changes)
    return render_scene(scene, **options).rgb
