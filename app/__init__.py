"""sdfc: a compiler for signed-distance scene descriptions.

Python API::

    scene = sdfc.load("examples/easy_scene.sdf")   # in the source tree
    rgb = sdfc.render(scene, width=320, height=240)   # float32 H x W x 3, unclamped

On Dask (``pip install 'sdfc[dask]'``; docs/distributed.md)::

    rgb = sdfc.render_bands("examples/easy_scene.sdf", workers=2, width=8000, height=6000)
    sdfc.render_sequence("examples/easy_scene.sdf", "out/f_####.png", [{"samples": n} for n in (1, 2, 3)],
                         client=client, resume=True)
    sdfc.render_sequence("examples/anim_turntable.sdf", "out/t_####.png", client=client)  # its frames
"""
from sdfc.language.version import __version__  # noqa: F401 - the one place it is written


def load(path, **overrides):
    """Parse and check a ``.sdf`` script or a paper ``.json`` scene into the scene model."""
    from sdfc.language import load as _load

    return _load(path, **overrides)


def render(scene, **options):
    """Render a scene (from ``load``) to a float32 H x W x 3 array (linear, unclamped)."""
    from sdfc.api import render as _render

    return _render(scene, **options)


def Sequence(path, **options):  # noqa: N802 - a class, imported on first use
    """The frames of an animated script, compiled once (``sdfc.animation.Sequence``)."""
    from sdfc.animation import Sequence as _Sequence

    return _Sequence(path, **options)


def render_frame(path, frame, **options):
    """Frame ``frame`` of an animated script as float32 H x W x 3 (``sdfc.animation``)."""
    from sdfc.animation import render_frame as _render_frame

    return _render_frame(path, frame, **options)


def _job(path, threads, options):
    from sdfc.animation import PLAN_KEYS
    from sdfc.distributed import SceneJob

    opts = {k: options.pop(k) for k in PLAN_KEYS if k in options}
    return SceneJob.from_path(path, plan_options=opts, threads=threads, **options)


def render_bands(path, *, output=None, bands=None, client=None, workers=None, scheduler=None,
                 progress=None, threads=1, **options):
    """Render the scene at ``path`` on Dask as ``bands`` bands of rows (default: 4 per
    worker) and assemble them: the float32 H x W x 3 image, bit-identical to ``render``'s,
    also written atomically to ``output`` when given. ``client``: a
    ``distributed.Client`` to use; else ``scheduler`` (``tcp://HOST:PORT``), else a local
    cluster of ``workers`` processes (default 2). ``options``: mode, target, tables,
    specialize, and render settings by name (width=8000, samples=3, ...).
    ``progress(done, total, eta_seconds)`` is called as bands finish."""
    from sdfc.distributed import render_bands as _render_bands

    job = _job(path, threads, dict(options))
    rgb, _ = _render_bands(job, client=client, workers=workers, scheduler=scheduler, bands=bands,
                           output=output, progress=progress)
    return rgb


def render_sequence(path, output, frames=None, *, client=None, workers=None, scheduler=None, resume=False,
                    progress=None, threads=1, first=0, worker_writes=False, **options):
    """Render a sequence on Dask, one unit per frame, each written atomically to
    ``output`` with its ``####`` replaced by the frame number. ``frames``: frame numbers
    of the animated script at ``path`` (default: its ``frames A..B``; every worker
    compiles the sequence's kernels once), or a list of dicts of render settings, frame
    ``first + k`` being the scene with ``frames[k]`` applied. ``resume`` skips frames
    whose file exists. ``client``/``scheduler``/``workers``, ``options`` (also
    ``include_path``) and ``progress`` as in ``render_bands``. ``worker_writes``: each
    worker writes its frames itself (the output folder must be shared by the workers and
    this process), no pixels come back. Returns a report (``written``, ``skipped``,
    per-unit ``results``)."""
    from sdfc.distributed import render_animation, render_frames
    from sdfc.language.errors import SdfcError

    frames = None if frames is None else list(frames)
    job = _job(path, threads, dict(options))
    where = dict(client=client, workers=workers, scheduler=scheduler, resume=resume, progress=progress,
                 worker_writes=bool(worker_writes))
    if frames is None or frames and all(type(k) is int for k in frames):
        if first:
            raise SdfcError("first numbers the frames of a list of settings; an animation's frames are its own")
        return render_animation(job, output, frames, **where)
    if not all(isinstance(k, dict) for k in frames):
        raise SdfcError("frames must be frame numbers (ints) or dicts of render settings, not a mix")
    return render_frames(job, frames, output, first=first, **where)
