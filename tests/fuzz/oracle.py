"""What a fuzz case must do, for the tests (tests/fuzz/test_fuzz.py) and the long
campaign (bench/fuzz.py) alike: write the case's files, load the scene, and classify.

Outcomes:

- ``ok``: a scene, every number in it finite and within ``checks.MAX_MAGNITUDE``, and
  the model check (``checks.scene_problems``) agrees it is valid;
- ``error``: an ``SdfcError`` whose first line is ``FILE:LINE:COL: error: ...`` (with a
  source line and a caret after it when the file can be shown) or ``sdfc: error: ...``;
- ``internal``: any other exception (RecursionError, ValueError, ...) or a badly formed
  message: a defect;
- ``nonfinite``: a scene that checked ok but holds a value that is not finite or past
  the bound (or that the model check rejects): a defect;
- ``hang``: over ``HANG_SECONDS`` of CPU (SIGPROF interrupts the load), or blocked
  for ``BLOCK_SECONDS`` of wall time (SIGALRM; CPU time, because the machine the
  campaign runs on is shared and wall time would count other people's work): a defect.

``render_case`` renders a scene that checked ok at a tiny size and counts NaN/Inf pixels.
"""
from __future__ import annotations

import dataclasses
import math
import os
import re
import signal
import time
from typing import Dict, Optional

HANG_SECONDS = 5.0
BLOCK_SECONDS = 300.0  # wall time: at a load of 15 on 2 cores, 5 s of CPU took 60 s
_HEAD = re.compile(r"^(?:.+:\d+:\d+: error: .+|sdfc: error: .+)$")


class Hang(Exception):
    pass


@dataclasses.dataclass
class Case:
    kind: str  # "sdf" or "json"
    main: bytes  # the main file's bytes
    files: Dict[str, bytes] = dataclasses.field(default_factory=dict)  # relative path -> bytes (includes)


@dataclasses.dataclass
class Result:
    outcome: str
    detail: str = ""
    seconds: float = 0.0
    scene: object = None


def write_case(case: Case, folder: str) -> str:
    for rel, data in case.files.items():
        path = os.path.join(folder, rel)
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with open(path, "wb") as fh:
            fh.write(data)
    main = os.path.join(folder, "main." + case.kind)
    with open(main, "wb") as fh:
        fh.write(case.main)
    return main


def _numbers(value, out, depth=0):
    """Every float in a model value (dataclasses, tuples), iteratively enough."""
    stack = [value]
    while stack:
        v = stack.pop()
        if type(v) is float:
            out.append(v)
        elif type(v) is int:
            out.append(float(v))
        elif type(v) in (tuple, list):
            stack.extend(v)
        elif dataclasses.is_dataclass(v) and not isinstance(v, type):
            stack.extend(getattr(v, f.name) for f in dataclasses.fields(v) if f.name not in ("span", "warnings"))
    return out


def _alarm(signum, frame):
    raise Hang()


def check_case(case: Case, folder: str, hang_seconds: float = HANG_SECONDS) -> Result:
    from sdfc.language import SdfcError, checks, load

    main = write_case(case, folder)
    old = signal.signal(signal.SIGALRM, _alarm), signal.signal(signal.SIGPROF, _alarm)
    signal.setitimer(signal.ITIMER_PROF, hang_seconds)
    signal.setitimer(signal.ITIMER_REAL, max(hang_seconds, BLOCK_SECONDS))
    cpu = time.process_time()
    try:
        scene = load(main)
    except Hang:
        return Result("hang", f"over {hang_seconds} s of CPU or blocked ({time.process_time() - cpu:.1f} s of CPU)",
                      time.process_time() - cpu)
    except SdfcError as err:
        seconds = time.process_time() - cpu
        try:
            text = str(err)
        except Exception as exc:  # noqa: BLE001 - formatting the message must not fail either
            return Result("internal", f"formatting: {type(exc).__name__}: {exc}", seconds)
        first = text.split("\n", 1)[0]
        if not _HEAD.match(first) or "Traceback" in text:
            return Result("internal", f"badly formed message: {first[:200]!r}", seconds)
        return Result("error", first[:200], seconds)
    except Exception as exc:  # noqa: BLE001 - this is what the fuzzer looks for
        return Result("internal", f"{type(exc).__name__}: {str(exc)[:200]}", time.process_time() - cpu)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.signal(signal.SIGALRM, old[0])
        signal.signal(signal.SIGPROF, old[1])
    seconds = time.process_time() - cpu
    bound = getattr(checks, "MAX_MAGNITUDE", math.inf)  # (getattr: also runs against older sdfc)
    bad = [x for x in _numbers(scene, []) if not (math.isfinite(x) and abs(x) <= bound)]
    if bad:
        return Result("nonfinite", f"value {bad[0]!r} in a scene that checked ok", seconds, scene)
    try:
        getattr(checks, "scene_problems", lambda s: None)(scene)
    except checks.Problem as p:
        return Result("nonfinite", f"the model check rejects what load accepted: {p.message}", seconds, scene)
    return Result("ok", "", seconds, scene)


def render_case(scene, width: int = 8, height: int = 6) -> Optional[Result]:
    """Render at a tiny size: ``error`` (SdfcError), ``internal``, or ``ok`` with the
    count of non-finite pixels in ``detail`` (``nanpixels`` when there are any)."""
    import numpy as np

    from sdfc import api
    from sdfc.language import SdfcError

    t = time.perf_counter()
    try:
        small = scene.with_settings(width=width, height=height, samples=1)
        rgb = api.render_scene(small, threads=1).rgb
    except SdfcError as err:
        return Result("error", str(err).split("\n", 1)[0][:200], time.perf_counter() - t)
    except Exception as exc:  # noqa: BLE001
        return Result("internal", f"render: {type(exc).__name__}: {str(exc)[:200]}", time.perf_counter() - t)
    n = int((~np.isfinite(rgb)).sum())
    return Result("nanpixels" if n else "ok", f"{n} non-finite pixel values" if n else "", time.perf_counter() - t)
