"""Frame sequences of an animated script, compiled once.

    seq = sdfc.Sequence("examples/anim_turntable.sdf", width=320, height=240)
    for frame, rendered in seq.render_frames():      # the script's 'frames A..B'
        ...                                           # rendered.rgb: float32 H x W x 3
    rgb = sdfc.render_frame("examples/anim_turntable.sdf", 17)     # one frame, anywhere

A sequence evaluates its script once per frame (``time`` = frame / fps) and compiles
its kernels once, from its reference frame (the script's first frame, whatever frames
are rendered): what varies is read per frame from the parameter block
(compiler/params.py), so every frame of a sequence, in any process, has one kernel
cache key. ``render_frame(path, k)`` is the unit of work for rendering a sequence's
frames in several processes: it compiles (or loads from the cache) and renders frame k.
"""
from __future__ import annotations

import time as _time
from typing import Iterable, Iterator, Optional, Tuple

from sdfc.compiler import pipeline
from sdfc.compiler.frame import frame_spec
from sdfc.language.errors import SdfcError
from sdfc.language.model import SETTING_NAMES, Scene

from .api import PLAN_OPTIONS, Rendered, _render_interruptible

#: The options of a Sequence that are the plan's rather than render settings.
PLAN_KEYS = ("mode", "target", "specialize", *PLAN_OPTIONS)


class Sequence:
    """An animated script's frames. ``options``: render settings by name (width=320,
    samples=1, fps=30, ...) and the plan's options (mode, target, specialize, tables,
    decide, cone, ...). ``include_path``: folders the script may include from besides
    its own (``--include-path``).

    The script and its includes are read once, into a ``SceneJob`` (sdfc/distributed.py),
    and every frame is evaluated from those texts: a file edited during a render changes
    no frame, and a Dask worker given the same job (``Sequence.of_job``) evaluates,
    plans and compiles exactly what this process does."""

    def __init__(self, path, *, include_path=(), stats: bool = False, use_cache: Optional[bool] = None,
                 **options):
        from .distributed import SceneJob

        plan_options = {k: options.pop(k) for k in list(options) if k in PLAN_KEYS}
        unknown = [k for k in options if k not in SETTING_NAMES]
        if unknown:
            raise SdfcError(f"unknown setting '{unknown[0]}'")
        job = SceneJob.from_path(path, plan_options=plan_options, use_cache=use_cache,
                                 include_path=include_path, portable=False, **options)
        self._setup(job, stats)

    @classmethod
    def of_job(cls, job, stats: bool = False) -> "Sequence":
        """The sequence of a shipped ``SceneJob`` (on a worker: nothing read from its disk)."""
        seq = cls.__new__(cls)
        seq._setup(job, stats)
        return seq

    def _setup(self, job, stats: bool) -> None:
        self.job = job
        self.path = job.path
        self.overrides = dict(job.overrides)
        self.reference = None
        first = job.scene()
        self.settings = first.settings
        self.reference_frame = self.settings.frame_first
        self.reference = first if self.reference_frame == 0 else self.scene(self.reference_frame)
        self.stats = stats
        self.use_cache = job.use_cache
        self.plan = pipeline.plan_for(self.reference, stats=stats, **dict(job.plan_options))
        self._compiled = None

    # -- frames and times ---------------------------------------------------------------
    @property
    def animated(self) -> bool:
        """The script reads ``time`` or ``frame``."""
        return self.reference.animation is not None

    @property
    def frames(self) -> range:
        """The script's frame range (``frames A..B``, both ends included)."""
        return range(self.settings.frame_first, self.settings.frame_last + 1)

    def time_of(self, frame: int) -> float:
        return frame / self.settings.fps

    def scene(self, frame: Optional[int] = None, *, time: Optional[float] = None) -> Scene:
        """The script evaluated at ``frame`` (or at ``time`` seconds)."""
        if frame is not None and frame < 0:
            raise SdfcError(f"frames are numbered from 0, got {frame}")
        scene = self.job.scene(frame=frame, time=time, fps=self.settings.fps)
        ref = self.reference
        if ref is not None:
            same = len(scene.objects) == len(ref.objects) and all(
                a.kind == b.kind for a, b in zip(scene.objects, ref.objects)) and len(scene.lights) == len(ref.lights)
            if not same:
                raise SdfcError(f"{self.path}: frame {frame} has other objects than frame {self.reference_frame}")
        return scene

    # -- compiling and rendering ------------------------------------------------------------
    def compiled(self) -> pipeline.CompiledScene:
        """The sequence's kernels: compiled (or loaded from the cache) on first use, once."""
        if self._compiled is None:
            self._compiled = pipeline.compile_scene(self.reference, self.plan, use_cache=self.use_cache)
        return self._compiled

    def render_frame(self, frame: Optional[int] = None, *, time: Optional[float] = None, threads: int = 0,
                     progress=None) -> Rendered:
        """Frame ``frame`` (default: the first), or the frame at ``time`` seconds, with
        time = ``time`` exactly. ``progress(done, total)`` as for ``api.render_scene``."""
        from sdfc.runtime.library import Runtime

        if frame is None and time is None:
            frame = self.reference_frame
        t0 = _time.perf_counter()
        scene = self.scene(frame, time=time)
        t1 = _time.perf_counter()
        cs = self.compiled()
        t2 = _time.perf_counter()
        s = scene.settings
        spec = frame_spec(cs, s.width, s.height, scene=scene)
        res = _render_interruptible(Runtime.load(), spec, threads, self.stats, progress)
        t3 = _time.perf_counter()
        timings = {"evaluate": t1 - t0, "compile": t2 - t1, "render": t3 - t2}
        anim = scene.animation
        return Rendered(res.pixels, cs.plan, res.stats if self.stats else None, res.steps, res.lowlane,
                        timings=timings, frame=anim.frame if anim else (frame if frame is not None else 0),
                        time=anim.time if anim else (time or 0.0))

    def render_frames(self, frames: Optional[Iterable[int]] = None, *, threads: int = 0
                      ) -> Iterator[Tuple[int, Rendered]]:
        """(frame, Rendered) for each of ``frames`` (default: the script's range), in order."""
        for k in (self.frames if frames is None else frames):
            yield k, self.render_frame(k, threads=threads)

    __iter__ = render_frames


def render_frame(path, frame: int, *, threads: int = 0, **options):
    """Frame ``frame`` of the script at ``path`` as float32 H x W x 3 (see ``Sequence``):
    the unit of work for spreading a sequence's frames over processes."""
    return Sequence(path, **options).render_frame(frame, threads=threads).rgb


def parse_frames(text: str) -> range:
    """'A..B' (both included) or 'N' as a range of frame numbers; clear errors for the rest."""
    first, sep, last = text.partition("..")
    try:
        a = int(first)
        b = int(last) if sep else a
    except ValueError:
        raise SdfcError(f"--frames expects FIRST..LAST (both included, e.g. 0..119) or one frame, got '{text}'") from None
    if a < 0:
        raise SdfcError(f"--frames {text}: frames are numbered from 0")
    if b < a:
        raise SdfcError(f"--frames {text}: the range is reversed (FIRST..LAST, both included, FIRST <= LAST)")
    return range(a, b + 1)


def frame_path(pattern: str, frame: int) -> str:
    """The output name of a frame: the last run of '#' in ``pattern`` replaced by the
    frame number, zero-padded to its length ('frame_####.png', 17 -> 'frame_0017.png')."""
    import re

    runs = list(re.finditer(r"#+", pattern))
    if not runs:
        return pattern
    m = runs[-1]
    return pattern[:m.start()] + str(frame).zfill(m.end() - m.start()) + pattern[m.end():]
