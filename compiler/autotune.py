"""The measuring autotuner (``--decide measure``): time each layout, keep the fastest.

Where the static decider (compiler/decider.py) applies rules fitted on the paper's
scenes, this renders a micro-image of the scene in each candidate layout
(compiler/layouts.py, ``MEASURED``), times it on one thread and keeps the fastest,
caching the choice per scene under ``<cache>/decide/`` (the kernel cache's root:
$SDFC_CACHE_DIR, else $XDG_CACHE_HOME/sdfc, else ~/.cache/sdfc). The timing itself is
the pipeline's (``compiler/pipeline.time_layouts``, handed in as ``timer``), so this
module compiles nothing and the pipeline stays the one place that does. A stale or
unreadable cache entry costs speed, never correctness: every layout renders the same
image.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import stat
import time
from typing import Callable, Dict, Optional, Tuple

from sdfc.language import files
from sdfc.language.errors import SdfcError
from sdfc.language.model import Scene
from sdfc.language.version import __version__

from .cache import cache_root
from .layouts import LAYOUTS, MEASURED
from .plan import Plan

MICRO_PIXELS = 80 * 60  # a measuring render has about this many pixels
MICRO_RUNS = 3


def decide_dir():
    return cache_root() / "decide"


def decide_key(scene: Scene, width: int, height: int, plan: Plan) -> str:
    """Hash of the scene model (spans and file name left out: a moved file keeps its
    choice), the image size and the plan fields that change the machine code. The
    vector width is left out: it follows from the layout chosen, after the choice."""
    import llvmlite

    from sdfc.language import strip_spans

    text = "\n".join([
        "sdfc-decide-2", __version__, llvmlite.__version__, repr(strip_spans(scene)),
        f"{width}x{height}", plan.target, plan.precision, str(plan.mixed_threshold),
        str(plan.object_min), str(int(plan.specialize)),
    ])
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _read_cached(path) -> Optional[dict]:
    """A whole, well-formed measurement, else None (then it is measured again and the
    file rewritten): a damaged or foreign file, a FIFO or a link to a device never
    reaches the caller and never blocks."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOFOLLOW", 0))
        try:
            st = os.fstat(fd)
            if not stat.S_ISREG(st.st_mode) or st.st_size > (1 << 20):
                return None
            with os.fdopen(os.dup(fd), "rb") as fh:
                data = json.loads(fh.read())
        finally:
            os.close(fd)
    except (OSError, ValueError, RecursionError):
        return None
    return data if _well_formed(data) else None


def _well_formed(data) -> bool:
    def finite(x):
        return type(x) in (int, float) and math.isfinite(x) and x >= 0

    if not isinstance(data, dict) or data.get("layout") not in LAYOUTS:
        return False
    times, micro = data.get("times"), data.get("micro")
    if not isinstance(times, dict) or not times or data["layout"] not in times:
        return False
    if not all(isinstance(k, str) and finite(v) for k, v in times.items()):
        return False
    return (isinstance(micro, list) and len(micro) == 2
            and all(type(m) is int and 0 < m <= 1 << 16 for m in micro))


def _write_cached(path, data: dict) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        files.write_text(str(path), json.dumps(data, indent=1), force=True, follow_symlinks=False)
    except (OSError, SdfcError):
        pass  # an unwritable cache costs the next run a measurement, nothing else


def micro_size(width: int, height: int) -> Tuple[int, int]:
    """The measuring image: the frame's aspect, about MICRO_PIXELS pixels (never larger)."""
    if width * height <= MICRO_PIXELS:
        return width, height
    k = (MICRO_PIXELS / (width * height)) ** 0.5
    return max(8, round(width * k)), max(6, round(height * k))


Timer = Callable[..., Dict[str, float]]  # (scene, plan, layouts, runs) -> seconds per layout


def measured_layout(scene: Scene, width: int, height: int, plan: Plan, timer: Timer):
    """(layout, reasons): the fastest layout on a micro-image, from the cache if known."""
    width = width or scene.settings.width
    height = height or scene.settings.height
    path = decide_dir() / f"{decide_key(scene, width, height, plan)}.json"
    data = _read_cached(path)
    cached = data is not None
    if data is None:
        mw, mh = micro_size(width, height)
        times = timer(scene.with_settings(width=mw, height=mh), plan, MEASURED, MICRO_RUNS)
        data = {"layout": min(times, key=times.get), "times": times, "micro": [mw, mh],
                "size": [width, height], "created": time.time()}
        _write_cached(path, data)
    times = data["times"]
    layout = data["layout"]
    mw, mh = data["micro"]
    line = ", ".join(f"{k} {v * 1e3:.1f} ms" for k, v in sorted(times.items(), key=lambda kv: kv[1]))
    how = f"cached in {path}" if cached else f"measured now, cached in {path}"
    return layout, [f"layout {layout}: fastest on a {mw}x{mh} micro-image ({line}); {how}"]
