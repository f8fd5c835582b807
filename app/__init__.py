"""sdfc: a compiler for signed-distance scene descriptions.

Python API::

    scene = sdfc.load("examples/easy_scene.sdf")   # in the source tree
    rgb = sdfc.render(scene, width=320, height=240)   # float32 H x W x 3, unclamped

On Dask (``pip install 'sdfc[dask]'``; docs/distributed.md)::

    rgb = sdfc.render_bands("examples/easy_scene.sdf", workers=2, width=8000, height=6000)
    sdfc.render_sequence("examples/easy_scene.sdf", "out/f_####.png", [{"samples": n} for n in (1, 2, 3)],
                         client=client, resume=True)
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


def _job(path, threads, plan_options, overrides):
    from sdfc.distributed import SceneJob

    opts = {k: plan_options.pop(k) for k in ("mode", "target", "tables", "decide", "specialize")
            if k in plan_options}
    return SceneJob.from_path(path, plan_options=opts, threads=threads, **overrides, **plan_options)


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

    job = _job(path, threads, dict(options), {})
    rgb, _ = _render_bands(job, client=client, workers=workers, scheduler=scheduler, bands=bands,
                           output=output, progress=progress)
    return rgb


def render_sequence(path, output, frames, *, client=None, workers=None, scheduler=None, resume=False,
                    progress=None, threads=1, first=0, **options):
    """Render frame ``first + k`` of a sequence, the scene at ``path`` with ``frames[k]``
    (a dict of render settings) applied, on Dask, each written atomically to ``output``
    with its ``####`` replaced by the frame number; ``resume`` skips frames whose file
    exists. ``client``/``scheduler``/``workers``, ``options`` and ``progress`` as in
    ``render_bands``. Returns a report (``written``, ``skipped``, per-unit ``results``)."""
    from sdfc.distributed import render_frames

    job = _job(path, threads, dict(options), {})
    return render_frames(job, list(frames), output, client=client, workers=workers, scheduler=scheduler,
                         resume=resume, progress=progress, first=first)
