"""sdfc: a compiler for signed-distance scene descriptions.

Python API::

    scene = sdfc.load("examples/easy_scene.sdf")   # in the source tree
    rgb = sdfc.render(scene, width=320, height=240)   # float32 H x W x 3, unclamped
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
