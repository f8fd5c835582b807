"""Rendering across processes and machines on Dask distributed.

A render is cut into *units* that any worker can run on its own: ``Band`` (rows of one
big image, rendered with ``sdfc_render_region`` on the whole frame's tile grid, so the
bands assemble into the single-process image bit for bit) and ``Frame`` (one whole image
of a sequence: the scene with that frame's setting changes, or an animated script at
that frame). The client ships a ``SceneJob`` -- the script's text, the text of every
file it includes, the ``--include-path`` folders, the setting overrides and the plan
options -- never compiled code; each worker process evaluates and compiles a scene once
and keeps it (``_WorkerScenes``: an in-memory cache keyed like the on-disk kernel cache,
by the build's ``KernelInputs``, in front of that cache), so a sequence whose frames
differ only in frame inputs compiles once per worker, and an animation's frames go to
the worker's ``animation.Sequence`` of the job, compiled once per sequence.

The client collects results as they finish, assembles bands and writes every image
itself, atomically (``image_io.write_image``), exactly once per unit: a unit that Dask
runs again after its worker died reports to the same future, and the future reports
once. ``--resume`` skips frames whose files exist. Nothing here starts a server that
listens beyond the loopback interface: ``local_client`` starts a ``LocalCluster`` whose
scheduler, nannies, workers and HTTP endpoint all bind 127.0.0.1 (the HTTP port is
chosen free, so clusters side by side never fight over 8787); ``connect`` reaches a
scheduler the user started.

    with local_client(2) as client:
        rgb = render_bands(SceneJob.from_path("big.sdf", width=8000, height=6000), client=client)
        render_animation(SceneJob.from_path("anim.sdf"), "out/frame_####.png", client=client)
"""
from __future__ import annotations

import contextlib
import hashlib
import math
import os
import time
from collections import OrderedDict
from dataclasses import dataclass, field, replace
from typing import Callable, Dict, Iterable, List, Optional, Sequence, Tuple

import numpy as np

from sdfc.language.errors import SdfcError

#: Seconds a client waits for a scheduler before ``connect`` gives up.
CONNECT_TIMEOUT = 5.0

#: Compiled scenes a worker keeps (least recently used dropped first).
WORKER_SCENES = 8

Progress = Callable[[int, int, Optional[float]], None]  # (units done, units total, ETA s)


def _need_dask():
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise SdfcError("rendering on Dask needs the 'distributed' package: pip install 'sdfc[dask]'") from None
    return distributed


# -- what goes over the wire -----------------------------------------------------------------

@dataclass(frozen=True)
class SceneJob:
    """A scene as the client ships it: text, not code.

    ``path`` is the script's name as the client opened it (includes resolve against its
    folder, and messages name it); ``includes`` holds ``(path, text)`` of every file the
    script includes, under the path the include opens; ``overrides`` the setting changes
    (``--set``, ``--width``, ...); ``plan_options`` the keyword arguments of
    ``pipeline.plan_for`` with the layout pinned by the client (so a measured choice or
    ``--target native`` is the client's, and every worker builds the same code).
    ``threads``: render threads per unit on a worker. ``include_path``: the folders
    (``--include-path``) whose files the script may include besides its own folder's,
    spelt like ``path`` (both absolute, or both relative to the client's working folder),
    so a worker applies the same include policy to the shipped texts wherever it runs.
    """

    path: str
    text: str
    includes: Tuple[Tuple[str, str], ...] = ()
    overrides: Tuple[Tuple[str, object], ...] = ()
    plan_options: Tuple[Tuple[str, object], ...] = ()
    threads: int = 1
    use_cache: Optional[bool] = None  # the on-disk kernel cache (None: the worker's default)
    include_path: Tuple[str, ...] = ()
    key: str = field(default="", compare=False)

    @classmethod
    def from_path(cls, path, *, plan_options: Optional[dict] = None, threads: int = 1,
                  use_cache: Optional[bool] = None, include_path: Iterable = (), portable: bool = True,
                  **overrides) -> "SceneJob":
        """Reads the script and every file it includes (by evaluating it once, which also
        reports any error here, on the client, before anything is sent). ``portable``:
        the job may run on other hosts (Dask workers), so ``--target auto`` pins the
        baseline; a job this process runs itself (a local Sequence) passes False."""
        path = str(path)
        spell = os.path.abspath if os.path.isabs(path) else os.path.relpath
        dirs = tuple(spell(str(d)) for d in include_path)
        encoding = "utf-8" if path.lower().endswith(".json") else "utf-8-sig"
        try:
            with open(path, encoding=encoding) as fh:
                text = fh.read()
        except OSError as exc:
            raise SdfcError(f"cannot read '{path}': {exc.strerror}") from None
        except UnicodeDecodeError:
            raise SdfcError(f"cannot read '{path}': not UTF-8 text") from None
        read: Dict[str, str] = {}
        job = cls(path, text, (), tuple(sorted(overrides.items())), (), threads, use_cache, dirs)
        scene = job.scene(read=read)
        job = replace(job, includes=tuple(sorted(read.items())))
        return job.pinned(scene, plan_options or {}, portable=portable)

    def pinned(self, scene, plan_options: dict, *, portable: bool = True) -> "SceneJob":
        """This job with the client's plan: layout, tables and target fixed."""
        from sdfc.compiler import pipeline

        opts = dict(plan_options)
        plan = pipeline.plan_for(scene, portable=portable, **opts)
        opts.update(mode=plan.layout, target=plan.target, tables=plan.tables, decide="static")
        job = replace(self, plan_options=tuple(sorted(opts.items())))
        return replace(job, key=job.digest())

    def digest(self) -> str:
        h = hashlib.sha256()
        for part in (self.path, self.text, repr(self.includes), repr(self.overrides),
                     repr(self.plan_options), repr(self.include_path)):
            h.update(part.encode())
            h.update(b"\0")
        return h.hexdigest()

    def scene(self, read: Optional[dict] = None, changes: Sequence[Tuple[str, object]] = (), *,
              frame: Optional[int] = None, time: Optional[float] = None, fps: Optional[float] = None):
        """The scene model (evaluated from the shipped texts, never from the disk, except
        on the client while collecting them into ``read``), with ``changes`` applied.
        ``frame``/``time``: an animated script at that frame or time (``fps``: the frame
        rate when known, else the script's or the overrides' own), as ``language.load``."""
        from sdfc.language import apply_overrides, parse_string
        from sdfc.language.paper_json import parse_paper_json

        fps = fps if fps is not None else dict(self.overrides).get("fps")
        at = dict(frame=frame, time=time, fps=fps)
        if self.path.lower().endswith(".json"):
            scene = parse_paper_json(self.text, self.path)
        elif read is not None:
            scene = parse_string(self.text, self.path, self.include_path, read=read, **at)
        else:
            scene = parse_string(self.text, self.path, self.include_path, files=dict(self.includes), **at)
        overrides = dict(self.overrides)
        overrides.update(changes)
        return apply_overrides(scene, overrides) if overrides else scene


@dataclass(frozen=True)
class Band:
    """Rows ``y0 .. y0 + h`` of the job's image."""

    index: int
    y0: int
    h: int


@dataclass(frozen=True)
class Frame:
    """One whole image, written to ``output`` by the client: the job's scene with
    ``changes`` (setting name, value) applied, or, when ``animated``, the job's animated
    script at its frame ``index`` (at ``time`` seconds exactly when given, as
    ``--time``), rendered by the worker's ``animation.Sequence`` of the job.
    ``codes``: (display, exposure) when the output holds 8-bit codes, which the worker
    then ships instead of float pixels (a quarter of the bytes). ``written``: (display,
    exposure) when the worker writes ``output`` itself (a folder the workers and the
    client share) and ships no pixels."""

    index: int
    changes: Tuple[Tuple[str, object], ...] = ()
    output: str = ""
    animated: bool = False
    time: Optional[float] = None
    codes: Optional[Tuple[str, float]] = None
    written: Optional[Tuple[str, float]] = None


@dataclass
class UnitResult:
    """What a worker sends back: the pixels and where its time went."""

    unit: object
    rgb: np.ndarray  # float32 radiance, or uint8 codes for a Frame with ``codes``
    worker: str
    pid: int
    compiled: bool  # this unit paid a compile (or a load from the disk cache)
    seconds: Dict[str, float]


# -- the worker side ----------------------------------------------------------------------

class _WorkerScenes:
    """One worker process's compiled scenes. Three levels: the job's evaluated scene by
    ``job.key``, that scene with a frame's setting changes, planned and keyed, by
    ``(job.key, changes)``, and the compiled kernels by the kernel cache's own key
    (``cache.kernel_key`` over the build's ``KernelInputs``), so frames whose changes are
    frame inputs only share one compile; a miss goes through ``pipeline.compile_scene``
    and so through the on-disk cache. An animated job's frames go to its
    ``animation.Sequence`` (by ``job.key``), which compiles the sequence's kernels once
    and evaluates each frame from the shipped texts."""

    def __init__(self, size: int = WORKER_SCENES):
        import threading

        self.size = size
        self.scenes: "OrderedDict[tuple, tuple]" = OrderedDict()
        self.kernels: "OrderedDict[str, object]" = OrderedDict()
        self.sequences: "OrderedDict[str, object]" = OrderedDict()
        self.bases: "OrderedDict[str, object]" = OrderedDict()  # job.key -> its evaluated scene
        # A worker with several threads runs units side by side: one compile per scene.
        self.lock = threading.Lock()

    def _lru(self, table: OrderedDict, key, make):
        if key in table:
            table.move_to_end(key)
            return table[key], False
        value = table[key] = make()
        while len(table) > self.size:
            table.popitem(last=False)
        return value, True

    def prepared(self, job: SceneJob, changes=()):
        """(FrameSpec, compiled now?) for the job's scene with ``changes``."""
        from sdfc.compiler import cache, codegen, jit, pipeline
        from sdfc.compiler.frame import frame_spec
        from sdfc.language import apply_overrides

        def evaluate():
            # The script is evaluated once per job; a frame's changes are settings, applied
            # to that scene (as job.scene(changes=...) would, without parsing it again).
            base, _ = self._lru(self.bases, job.key, job.scene)
            scene = apply_overrides(base, dict(changes)) if changes else base
            plan = pipeline.resolve_plan(pipeline.plan_for(scene, **dict(job.plan_options)), runnable=True)
            inputs = codegen.kernel_inputs(scene, plan)
            return scene, plan, cache.kernel_key(inputs, jit.TARGETS[plan.target])

        with self.lock:
            (scene, plan, kkey), _ = self._lru(self.scenes, (job.key, tuple(changes)), evaluate)
            cs, compiled = self._lru(self.kernels, kkey,
                                     lambda: pipeline.compile_scene(scene, plan, use_cache=job.use_cache))
        if cs.scene is not scene:  # same kernels, this scene's frame inputs
            cs = replace(cs, scene=scene, plan=plan)
        s = scene.settings
        return frame_spec(cs, s.width, s.height), compiled

    def sequence(self, job: SceneJob):
        """(the job's Sequence with its kernels compiled, compiled now?)."""
        from sdfc.animation import Sequence

        with self.lock:
            seq, _ = self._lru(self.sequences, job.key, lambda: Sequence.of_job(job))
            compiled = seq._compiled is None
            seq.compiled()
        return seq, compiled


_scenes = _WorkerScenes()


def render_unit(job: SceneJob, unit) -> UnitResult:
    """Runs one unit on whichever process calls it (a Dask worker, or this one)."""
    from sdfc.runtime.library import Runtime

    t0 = time.perf_counter()
    if isinstance(unit, Frame) and unit.animated:
        seq, compiled = _scenes.sequence(job)
        t1 = time.perf_counter()
        rendered = seq.render_frame(unit.index if unit.time is None else None, time=unit.time,
                                    threads=job.threads)
        rgb, t1 = rendered.rgb, t1 + rendered.timings["evaluate"]
    else:
        changes = unit.changes if isinstance(unit, Frame) else ()
        spec, compiled = _scenes.prepared(job, changes)
        t1 = time.perf_counter()
        region = (0, unit.y0, spec.width, unit.h) if isinstance(unit, Band) else None
        rgb = Runtime.load().render(spec, threads=job.threads, region=region).rgb
    t2 = time.perf_counter()
    if isinstance(unit, Frame) and unit.written is not None:
        from sdfc.image_io import write_image

        write_image(unit.output, rgb, *unit.written)  # atomically: a retry replaces it whole
        rgb = np.zeros((0, 0, 3), np.uint8)
    elif isinstance(unit, Frame) and unit.codes is not None:
        from sdfc.image_io import to_8bit

        rgb = to_8bit(rgb, *unit.codes)
    t3 = time.perf_counter()
    try:
        from distributed import get_worker

        worker = get_worker().address
    except (ImportError, ValueError):
        worker = "local"
    return UnitResult(unit, rgb, worker, os.getpid(), compiled,
                      {"prepare": t1 - t0, "render": t2 - t1, "encode": t3 - t2})


# -- the client side ----------------------------------------------------------------------

def check_address(scheduler: str) -> None:
    """An ``SdfcError`` for an address no scheduler can have (before anything is loaded)."""
    _need_dask()
    from distributed.comm.addressing import parse_address, parse_host_port

    if not isinstance(scheduler, str) or "://" not in scheduler and ":" not in scheduler:
        raise SdfcError(f"--scheduler: expected an address like tcp://HOST:PORT, got '{scheduler}'")
    try:  # checked here: a Client given a malformed address fails late and noisily
        scheme, location = parse_address(scheduler)
        if scheme in ("tcp", "tls"):
            host, port = parse_host_port(location)
            if not host or not 0 < int(port) < 65536:
                raise ValueError("needs a host and a port in 1..65535")
    except (ValueError, TypeError) as exc:
        raise SdfcError(f"--scheduler: bad address '{scheduler}': {exc}") from None


def connect(scheduler: str, timeout: float = CONNECT_TIMEOUT):
    """A client of the scheduler at ``scheduler`` (``tcp://HOST:PORT``), or an
    ``SdfcError`` within ``timeout`` seconds when it cannot be reached."""
    distributed = _need_dask()
    check_address(scheduler)
    try:
        return distributed.Client(scheduler, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if "Timed out" in reason or isinstance(exc, TimeoutError):
            reason = f"no answer within {timeout:g} s"
        raise SdfcError(f"cannot reach the Dask scheduler at {scheduler}: {reason}") from None
    except (ValueError, TypeError) as exc:
        raise SdfcError(f"--scheduler: bad address '{scheduler}': {exc}") from None


@contextlib.contextmanager
def local_client(workers: int, threads_per_worker: int = 1):
    """A ``LocalCluster`` of ``workers`` processes, everything on 127.0.0.1 (nothing
    listens beyond loopback), and a client of it; both closed on exit."""
    distributed = _need_dask()
    if workers < 1:
        raise SdfcError(f"--workers must be at least 1, got {workers}")
    cluster = distributed.LocalCluster(
        n_workers=workers, threads_per_worker=threads_per_worker, processes=True,
        host="127.0.0.1", dashboard_address="127.0.0.1:0", silence_logs=40,
    )
    try:
        client = distributed.Client(cluster, set_as_default=False)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


@contextlib.contextmanager
def client_for(client=None, workers: Optional[int] = None, scheduler: Optional[str] = None):
    """The client to use: the caller's, one of ``scheduler``, or a local cluster of
    ``workers`` processes (default 2)."""
    if client is not None:
        yield client
    elif scheduler:
        c = connect(scheduler)
        try:
            yield c
        finally:
            c.close()
    else:
        with local_client(workers or 2) as c:
            yield c


class _Eta:
    """Units done over units total, and the time left at the rate so far."""

    def __init__(self, total: int, progress: Optional[Progress]):
        self.total, self.progress, self.done = total, progress, 0
        self.start = time.perf_counter()
        if progress is not None:
            progress(0, total, None)

    def step(self) -> None:
        self.done += 1
        if self.progress is not None:
            elapsed = time.perf_counter() - self.start
            eta = elapsed / self.done * (self.total - self.done)
            self.progress(self.done, self.total, eta)


def _run(client, job: SceneJob, units: List, on_result: Callable[[UnitResult], None],
         progress: Optional[Progress]) -> List[UnitResult]:
    """Submits every unit, hands each result to ``on_result`` once, as it arrives."""
    import uuid

    distributed = _need_dask()
    eta = _Eta(len(units), progress)
    if not units:
        return []
    run = uuid.uuid4().hex[:8]  # keys of this run only: two runs of one job never share tasks
    futures = [client.submit(render_unit, job, u, key=f"sdfc-{type(u).__name__.lower()}-{u.index}-{run}",
                             pure=False) for u in units]
    results = []
    try:
        for fut in distributed.as_completed(futures, loop=client.loop):
            res = fut.result()
            fut.release()
            on_result(res)
            results.append(res)
            eta.step()
    except distributed.KilledWorker as exc:
        raise SdfcError(f"a unit failed on every worker that tried it (each one died): {exc}") from None
    except distributed.client.FutureCancelledError as exc:  # the cluster went away
        raise SdfcError(f"the Dask cluster cancelled the render: {exc}") from None
    finally:
        for fut in futures:
            fut.cancel()
    return results


def _run_here(job: SceneJob, units: List, on_result, progress) -> List[UnitResult]:
    """The same units one after another in this process (a sequence without a cluster)."""
    eta = _Eta(len(units), progress)
    results = []
    for u in units:
        res = render_unit(job, u)
        on_result(res)
        results.append(res)
        eta.step()
    return results


def band_rows(height: int, bands: int, tile: int) -> List[Tuple[int, int]]:
    """``bands`` row ranges ``(y0, h)`` covering the image, their edges on multiples of
    ``tile`` (so every tile of a band is a tile of the whole frame); fewer when the image
    has fewer tile rows."""
    rows = math.ceil(height / tile)
    bands = max(1, min(bands, rows))
    edges = [min(height, round(rows * k / bands) * tile) for k in range(bands + 1)]
    return [(a, b - a) for a, b in zip(edges, edges[1:]) if b > a]


@dataclass
class Report:
    """What a distributed render did: one entry per unit, the files written, timings."""

    results: List[UnitResult]
    written: List[str] = field(default_factory=list)
    skipped: List[str] = field(default_factory=list)
    seconds: float = 0.0


def render_bands(job: SceneJob, *, client=None, workers: Optional[int] = None,
                 scheduler: Optional[str] = None, bands: Optional[int] = None,
                 output: Optional[str] = None, progress: Optional[Progress] = None):
    """One image from bands rendered on the cluster: float32 H x W x 3, bit-identical to
    ``render_scene``'s; written atomically to ``output`` when given. Returns
    ``(rgb, Report)``."""
    from sdfc.compiler import pipeline

    from sdfc import image_io

    if output:
        image_io.check_writable(output)
    scene = job.scene()
    s = scene.settings
    plan = pipeline.plan_for(scene, **dict(job.plan_options))
    t0 = time.perf_counter()
    with client_for(client, workers, scheduler) as c:
        n = bands or 4 * max(1, len(c.scheduler_info()["workers"]))
        units = [Band(i, y0, h) for i, (y0, h) in enumerate(band_rows(s.height, n, plan.tile))]
        image = np.zeros((s.height, s.width, 3), dtype=np.float32)
        filled = np.zeros(len(units), dtype=bool)

        def place(res: UnitResult):
            u = res.unit
            if filled[u.index]:
                raise SdfcError(f"band {u.index} arrived twice")
            image[u.y0:u.y0 + u.h] = res.rgb
            filled[u.index] = True

        results = _run(c, job, units, place, progress)
    if not filled.all():
        raise SdfcError(f"{int((~filled).sum())} bands were never rendered")
    report = Report(results, seconds=time.perf_counter() - t0)
    if output:
        image_io.write_image(output, image, s.display, s.exposure)
        report.written.append(output)
    return image, report


def frame_path(pattern: str, index: int) -> str:
    """``out/frame_####.png`` with the run of ``#`` replaced by the zero-padded index
    (``animation.frame_path``); a sequence's name needs exactly one run in its file name."""
    import re

    from sdfc.animation import frame_path as numbered

    runs = re.findall(r"#+", os.path.basename(pattern))
    if len(runs) != 1:
        raise SdfcError(f"a sequence's output name needs one run of '#' for the frame number "
                        f"(like frame_####.png), got '{pattern}'")
    return numbered(pattern, index)


def _codes(path: str, display: str, exposure: float) -> Optional[Tuple[str, float]]:
    """What a Frame ships back for ``path``: 8-bit codes (display, exposure) unless the
    file holds floats."""
    from sdfc import image_io

    return None if image_io.holds_floats(path) else (display, exposure)


def _render_frame_units(job: SceneJob, units: List[Frame], skipped: List[str],
                        display: Dict[int, Tuple[str, float]], *, client, workers, scheduler, progress,
                        on_written, here: bool) -> Report:
    """Renders ``units`` and writes each to its ``output`` atomically as it arrives,
    exactly once. ``display``: the (display, exposure) of each unit's index;
    ``skipped``: the outputs left alone (``--resume``), for the report."""
    from sdfc import image_io

    t0 = time.perf_counter()
    written: List[str] = []

    def write(res: UnitResult):
        path = res.unit.output
        if path in written:
            raise SdfcError(f"frame {res.unit.index} arrived twice")
        if res.unit.written is not None:  # the worker wrote it: the client must see it
            if not os.path.isfile(path):
                raise SdfcError(f"frame {res.unit.index} was written by the worker at {res.worker} to '{path}', "
                                "which this machine does not see: --worker-writes needs an output folder "
                                "shared by the workers and the client")
        else:
            image_io.write_image(path, res.rgb, *display[res.unit.index])
        written.append(path)
        if on_written is not None:
            on_written(path)

    if units and here:
        results = _run_here(job, units, write, progress)
    elif units:
        with client_for(client, workers, scheduler) as c:
            results = _run(c, job, units, write, progress)
    else:
        results = []
    return Report(results, written, skipped, time.perf_counter() - t0)


def render_frames(job: SceneJob, frames: Sequence[Dict[str, object]], output: str, *, client=None,
                  workers: Optional[int] = None, scheduler: Optional[str] = None, resume: bool = False,
                  progress: Optional[Progress] = None, on_written: Optional[Callable[[str], None]] = None,
                  first: int = 0, here: bool = False, worker_writes: bool = False) -> Report:
    """Frame ``first + k`` is the job's scene with ``frames[k]`` (setting -> value)
    applied, written atomically to ``frame_path(output, first + k)`` by this process as
    soon as it arrives (by the worker, with ``worker_writes``: the output folder must be
    one the workers and this process share). ``resume``: frames whose file exists are not
    rendered. ``here``: no cluster, the frames one after another in this process."""
    from sdfc import image_io

    paths = [frame_path(output, first + k) for k in range(len(frames))]
    if len(set(paths)) != len(paths):
        raise SdfcError(f"'{output}' has too few '#' for {len(frames)} frames")
    for p in paths[:1]:
        image_io.check_writable(p)
    units, skipped, display = [], [], {}
    for k, (changes, path) in enumerate(zip(frames, paths)):
        if resume and os.path.exists(path):
            skipped.append(path)
            continue
        s = job.scene(changes=tuple(changes.items())).settings  # every frame checked here, first
        display[first + k] = (s.display, s.exposure)
        units.append(Frame(first + k, tuple(sorted(changes.items())), path,
                           codes=None if here else _codes(path, s.display, s.exposure),
                           written=(s.display, s.exposure) if worker_writes and not here else None))
    return _render_frame_units(job, units, skipped, display, client=client, workers=workers,
                               scheduler=scheduler, progress=progress, on_written=on_written, here=here)


def render_animation(job: SceneJob, output: str, frames: Optional[Iterable[int]] = None, *,
                     time: Optional[float] = None, client=None, workers: Optional[int] = None,
                     scheduler: Optional[str] = None, resume: bool = False, progress: Optional[Progress] = None,
                     on_written: Optional[Callable[[str], None]] = None, worker_writes: bool = False) -> Report:
    """Frames of the job's animated script on Dask, one unit each: ``frames`` (default:
    the script's ``frames A..B``), or the one frame at ``time`` seconds. Frame k is
    written atomically to ``output`` with its last run of ``#`` replaced by k
    (``animation.frame_path``; one frame may go to a plain name), by this process, as
    soon as it arrives, bit-identical to ``animation.Sequence(...).render_frame(k)``.
    Every worker compiles the sequence's kernels once (``Sequence.of_job``) and keeps
    them for all its frames. ``resume``: frames whose file exists are not rendered.
    ``worker_writes``: each worker writes its frames itself, atomically, to ``output``
    in a folder the workers and this process share; no pixels come back."""
    from sdfc import image_io
    from sdfc.animation import frame_path as numbered
    from sdfc.language import frame_and_time

    s = job.scene().settings  # render settings do not vary over time
    if time is not None:
        if frames is not None:
            raise SdfcError("give frames or a time, not both")
        shown = frame_and_time(None, time, s.fps)[0]
        picked = [(shown, float(time))]
    else:
        picked = [(int(k), None) for k in (range(s.frame_first, s.frame_last + 1) if frames is None else frames)]
    if not picked:
        raise SdfcError("no frames to render")
    if any(k < 0 for k, _ in picked):
        raise SdfcError(f"frames are numbered from 0, got {min(k for k, _ in picked)}")
    if len(picked) > 1 and "#" not in output:
        raise SdfcError(f"-o {output}: {len(picked)} frames need a run of '#' in the output name for "
                        "the frame number (e.g. frame_####.png)")
    paths = [numbered(output, k) for k, _ in picked]
    if len(set(paths)) != len(paths):
        raise SdfcError(f"'{output}': two of the frames have the same output name")
    image_io.check_writable(paths[0])
    codes = _codes(paths[0], s.display, s.exposure)
    shown = (s.display, s.exposure) if worker_writes else None
    units = [Frame(k, (), path, animated=True, time=at, codes=codes, written=shown)
             for (k, at), path in zip(picked, paths)]
    skipped = [u.output for u in units if resume and os.path.exists(u.output)]
    units = [u for u in units if u.output not in skipped]
    return _render_frame_units(job, units, skipped, {k: (s.display, s.exposure) for k, _ in picked},
                               client=client, workers=workers, scheduler=scheduler, progress=progress,
                               on_written=on_written, here=False)
