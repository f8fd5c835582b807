"""What accuracy costs: the knobs, the reference a render is judged against, the error.

The one place that says which ``Settings`` fields are accuracy knobs and which values a
sweep tries, how the ground truth is rendered and how an image's error is measured, so
the study (bench/accuracy.py, docs/accuracy.md) and ``sdfc tradeoff`` agree on all three.

Conventions, relied on by both:

- a sweep changes one knob at a time from the scene's own settings; a "knob" may move
  more than one field together (supersampling moves ``samples`` and ``pattern``);
- the ground truth is the converged image: f64 kernels, hit and shadow thresholds at
  1e-7 of t, a step cap no ray reaches, 8 x 8 samples per pixel placed at the centres
  of an 8 x 8 grid of cells (the midpoint rule for the pixel's box filter), ten times
  the scene's ``max_distance`` and ``reflection_depth`` 8;
- the matched reference is the same converged render at the scene's own ``samples``,
  ``pattern`` and ``max_distance`` (``MATCHED_FIELDS``): error against it is what the
  marching and shading knobs alone cost, without the (usually larger) aliasing of the
  sample pattern or the horizon the scene's far limit draws;
- errors are taken on the displayed values, linear RGB clipped to [0, 1].
"""
from __future__ import annotations

import math
import statistics
import time
from dataclasses import dataclass, field, replace
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from sdfc.language.model import Scene

#: Settings of the converged image (``max_distance`` is scaled from the scene's own).
TRUTH = {
    "precision": "f64",
    "hit_epsilon": 1e-7,
    "shadow_epsilon": 1e-7,
    "max_steps": 1_000_000,
    "normal_method": "central",
    "normal_epsilon": 1e-6,
    "reflection_depth": 8,
}
TRUTH_SAMPLES = 8
TRUTH_DISTANCE_FACTOR = 10.0
#: Fields the matched reference takes from the scene; a setting that changes one of
#: them has no matched error.
MATCHED_FIELDS = ("samples", "pattern", "max_distance")


@dataclass(frozen=True)
class Knob:
    """One accuracy knob: the values a full sweep and a short sweep try.

    Each value is a dict of ``Settings`` changes; for single-field knobs it is
    ``{name: v}``."""

    name: str
    values: Tuple[Dict, ...]
    short: Tuple[Dict, ...]
    what: str


def _one(name, values, short, what) -> Knob:
    return Knob(name, tuple({name: v} for v in values), tuple({name: v} for v in short), what)


def _sampling(pairs):
    return tuple({"samples": n, "pattern": p} for n, p in pairs)


KNOBS: Tuple[Knob, ...] = (
    _one("hit_epsilon", (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7), (1e-3, 1e-4, 1e-5, 1e-6),
         "relative hit threshold: a hit when d <= hit_epsilon * t"),
    _one("max_steps", (16, 32, 64, 128, 256, 1000, 10000), (32, 128, 1000, 10000),
         "march steps per ray before it is shaded on its nearest object"),
    _one("max_distance", (25.0, 50.0, 100.0, 200.0, 400.0), (50.0, 100.0, 200.0),
         "rays stop at this distance"),
    Knob("sampling",
         _sampling([(1, "grid"), (2, "grid"), (3, "grid"), (4, "grid"), (1, "rotated"), (2, "rotated"),
                    (3, "rotated"), (4, "rotated"), (2, "random"), (3, "random"), (4, "random")]),
         _sampling([(1, "grid"), (2, "grid"), (3, "grid"), (2, "rotated"), (2, "random")]),
         "samples x samples rays per pixel, placed by pattern"),
    _one("normal_method", ("central", "tetra", "forward"), ("central", "tetra", "forward"),
         "finite differences for the normal: 6, 4 or 4 distance taps"),
    _one("normal_epsilon", (1e-5, 1e-4, 1e-3, 1e-2), (1e-5, 1e-4, 1e-3),
         "step of those differences, in scene units"),
    _one("shadow_t_start", (1e-5, 1e-4, 1e-3, 1e-2, 5e-2), (1e-5, 1e-4, 1e-3, 1e-2),
         "shadow rays start this far from the surface"),
    _one("shadow_epsilon", (1e-2, 1e-3, 1e-4, 1e-5), (1e-3, 1e-4, 1e-5),
         "relative occlusion threshold of shadow rays"),
    _one("t_start", (1e-6, 1e-5, 1e-4, 1e-3), (1e-5, 1e-4, 1e-3),
         "primary and mirror rays start at this t"),
    _one("reflection_depth", (0, 1, 2, 3, 5), (0, 1, 2, 3),
         "mirror bounces"),
    _one("precision", ("f32", "f64"), ("f32", "f64"),
         "kernel arithmetic (f64: <4 x double> per ymm on avx2)"),
)
KNOB_NAMES = tuple(k.name for k in KNOBS)


def applicable_knobs(scene: Scene) -> Tuple[Knob, ...]:
    """The knobs that can change this scene's image: the shadow knobs need a light that
    casts shadows, reflection_depth a material that reflects."""
    from sdfc.compiler.effects import analyze

    eff = analyze(scene.with_settings(reflection_depth=max(1, scene.settings.reflection_depth)))
    skip = set()
    if not eff.shadows:
        skip |= {"shadow_t_start", "shadow_epsilon"}
    if not eff.reflections:
        skip.add("reflection_depth")
    return tuple(k for k in KNOBS if k.name not in skip)


def knob(name: str) -> Knob:
    for k in KNOBS:
        if k.name == name:
            return k
    raise KeyError(name)


@dataclass(frozen=True)
class Config:
    """One render of a sweep: a knob (or 'preset'/'default'), a label, the changes."""

    knob: str
    label: str
    changes: Tuple[Tuple[str, object], ...]

    @property
    def change_dict(self) -> Dict:
        return dict(self.changes)


def format_value(v) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def label_of(changes: Dict) -> str:
    if set(changes) == {"samples", "pattern"}:
        n = changes["samples"]
        return f"{n}x{n} {changes['pattern']}"
    return " ".join(f"{k}={format_value(v)}" for k, v in changes.items()) or "default"


def is_default(scene: Scene, changes: Dict) -> bool:
    return all(getattr(scene.settings, k) == v for k, v in changes.items())


def sweep_configs(scene: Scene, knobs: Sequence[Knob] = KNOBS, short: bool = False,
                  presets: Optional[Dict[str, Dict]] = None) -> List[Config]:
    """The scene's own settings first (knob 'default'), then every knob value that
    differs from them, then the presets that differ from them."""
    out = [Config("default", "default", ())]
    for k in knobs:
        for ch in (k.short if short else k.values):
            if not is_default(scene, ch):
                out.append(Config(k.name, label_of(ch), tuple(ch.items())))
    for name, ch in (presets or {}).items():
        if not is_default(scene, ch):
            out.append(Config("preset", name, tuple(ch.items())))
    return out


# -- references ---------------------------------------------------------------------


def truth_scene(scene: Scene) -> Scene:
    s = scene.settings
    return scene.with_settings(**TRUTH, max_distance=s.max_distance * TRUTH_DISTANCE_FACTOR)


def midpoint_offsets(n: int):
    """Sample offsets (runtime units, [0, n) per axis) at the centres of an n x n grid."""
    u = [a + 0.5 for b in range(n) for a in range(n)]
    v = [b + 0.5 for b in range(n) for a in range(n)]
    return u, v


def compile_frame(scene: Scene, *, mode: Optional[str] = None, target: Optional[str] = None,
                  specialize: bool = True, width: Optional[int] = None):
    """(compiled scene, frame spec) planned as ``render_scene`` plans it (``width``: force
    the vector width); rendering the spec again and again costs no compile or load."""
    from sdfc.compiler import pipeline
    from sdfc.compiler.frame import frame_spec

    s = scene.settings
    plan = pipeline.plan_for(scene, mode=mode, target=target, specialize=specialize,
                             **({"width": width} if width else {}))
    cs = pipeline.compile_scene(scene, plan)
    return cs, frame_spec(cs, s.width, s.height)


def render_truth(scene: Scene, threads: int = 0, samples: int = TRUTH_SAMPLES) -> np.ndarray:
    """The converged image (see the module docstring), float32 H x W x 3."""
    from sdfc.runtime.library import Runtime

    sc = truth_scene(scene).with_settings(samples=samples, pattern="grid")
    _, spec = compile_frame(sc)
    su, sv = midpoint_offsets(samples)
    return Runtime.load().render(replace(spec, sample_u=su, sample_v=sv), threads=threads).rgb


def matched_scene(scene: Scene) -> Scene:
    return truth_scene(scene).with_settings(**{f: getattr(scene.settings, f) for f in MATCHED_FIELDS})


def has_matched_error(changes: Dict) -> bool:
    return not set(changes) & set(MATCHED_FIELDS)


def render_matched_reference(scene: Scene, threads: int = 0) -> np.ndarray:
    """The converged render at the scene's own samples, pattern and max_distance."""
    from sdfc.api import render_scene

    return render_scene(matched_scene(scene), threads=threads).rgb


# -- error ----------------------------------------------------------------------------


@dataclass(frozen=True)
class ImageError:
    psnr: float  # dB, peak 1; inf when identical
    max_abs: float
    share_off: float  # pixels with any channel off by more than 1/255

    @property
    def rmse(self) -> float:
        return 10.0 ** (-self.psnr / 20.0) if math.isfinite(self.psnr) else 0.0


def displayed(rgb: np.ndarray) -> np.ndarray:
    return np.clip(np.nan_to_num(np.asarray(rgb, dtype=np.float64), nan=0.0), 0.0, 1.0)


def image_error(rgb: np.ndarray, ref: np.ndarray) -> ImageError:
    a, b = displayed(rgb), displayed(ref)
    if a.shape != b.shape:
        raise ValueError(f"image {a.shape} and reference {b.shape} differ in size")
    diff = np.abs(a - b)
    mse = float(np.mean(diff * diff))
    psnr = math.inf if mse == 0.0 else 10.0 * math.log10(1.0 / mse)
    return ImageError(psnr, float(diff.max()), float(np.mean(diff.max(axis=2) > 1.0 / 255.0)))


# -- one measured render --------------------------------------------------------------


@dataclass
class Measurement:
    config: Config
    times: List[float] = field(default_factory=list)  # process CPU seconds, one per run
    wall: List[float] = field(default_factory=list)  # wall-clock seconds, one per run
    rgb: Optional[np.ndarray] = None
    plan: str = ""  # layout/width the render used
    rays: int = 0
    steps: int = 0
    exhausted: int = 0
    primary_rays: int = 0
    primary_steps: int = 0

    @property
    def ms(self) -> float:
        return statistics.median(self.times) * 1e3

    @property
    def wall_ms(self) -> float:
        return statistics.median(self.wall) * 1e3

    @property
    def steps_per_ray(self) -> float:
        return self.steps / max(1, self.rays)

    @property
    def primary_steps_per_ray(self) -> float:
        return self.primary_steps / max(1, self.primary_rays)


def count_steps(m: Measurement, scene: Scene, threads: int, **options) -> None:
    """Fill the counters of ``m`` from one stats build of its configuration."""
    from sdfc.api import render_scene

    res = render_scene(scene.with_settings(**m.config.change_dict), threads=threads, stats=True, **options)
    st = res.stats
    m.rays = st["rays_primary"] + st["rays_shadow"] + st["rays_reflection"]
    m.steps = st["steps"]
    m.exhausted = st["exhausted"]
    m.primary_rays = st["rays_primary"]
    m.primary_steps = int(res.steps.sum()) if res.steps is not None else 0


def measure_all(scene: Scene, configs: Sequence[Config], runs: int, threads: int = 1,
                progress=None, **options) -> List[Measurement]:
    """Counters (a stats build), one warm-up and ``runs`` timed renders of every
    configuration. Each configuration is compiled once and its frame rendered again and
    again, so a time is the runtime's render alone. The timed renders are interleaved
    (run r of every configuration before run r + 1 of any), so a burst of load on a
    shared machine spreads over all of them; the time kept is the process's CPU time,
    which another process's load inflates far less than wall time (both are kept).
    ``options`` (mode, target, specialize) plan every build."""
    from sdfc.runtime.library import Runtime

    rt = Runtime.load()
    out = [Measurement(c) for c in configs]
    frames = []
    for i, m in enumerate(out):
        sc = scene.with_settings(**m.config.change_dict)
        count_steps(m, scene, threads, **options)
        cs, spec = compile_frame(sc, **options)
        m.plan = f"{cs.plan.layout}/w{cs.plan.width}"
        m.rgb = rt.render(spec, threads=threads).rgb
        frames.append((cs, spec))
        if progress:
            progress(f"  counted {i + 1}/{len(configs)} {m.config.knob} {m.config.label}")
    for r in range(runs):
        for m, (_, spec) in zip(out, frames):
            w0, c0 = time.perf_counter(), time.process_time()
            rt.render(spec, threads=threads)
            m.times.append(time.process_time() - c0)
            m.wall.append(time.perf_counter() - w0)
        if progress:
            progress(f"  timed run {r + 1}/{runs}")
    return out


def pareto_front(points: Sequence[Tuple[float, float]]) -> List[int]:
    """Indices of the points (time, psnr) no other point beats on both: no faster-and-
    at-least-as-accurate or as-fast-and-more-accurate point exists; sorted by time."""
    order = sorted(range(len(points)), key=lambda i: (points[i][0], -points[i][1]))
    front, best = [], -math.inf
    for i in order:
        if points[i][1] > best:
            front.append(i)
            best = points[i][1]
    return front
