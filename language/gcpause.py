"""``paused_gc``: the cyclic garbage collector off while a stage builds many objects.

The front end and the compiler allocate hundreds of thousands of small, acyclic objects
for a big scene (tokens, syntax nodes, model values, kernel objects, rows); every few
hundred allocations the collector runs, and each of its full passes rescans everything
alive, so a stage that builds n objects spends time growing faster than n in it
(10^5 spheres: ``prepare_objects`` 1.7 s with the collector, 0.6 s without). Reference
counting frees what these stages drop either way; what cycles they leave are collected
when the collector runs again after the stage.
"""
from __future__ import annotations

import gc
from contextlib import contextmanager


@contextmanager
def paused_gc():
    """No cyclic collection inside the block; as it was before, after it (nests)."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()
