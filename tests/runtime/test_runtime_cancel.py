"""sdfc_render_cancellable: a set cancel flag stops the workers handing out tiles; an
unset one renders exactly what sdfc_render does."""
from __future__ import annotations

import ctypes
import threading

import numpy as np
import pytest

from sdfc.runtime.library import RenderCancelled


def test_an_unset_flag_renders_the_same_image(runtime, paper_frame):
    spec = paper_frame("easy_scene", width=96, height=64)
    cancel = (ctypes.c_int32 * 1)()
    a = runtime.render(spec, threads=2)
    b = runtime.render(spec, threads=2, cancel=cancel)
    assert np.array_equal(a.rgb.view(np.uint32), b.rgb.view(np.uint32))


def test_a_flag_set_before_the_render_runs_no_tile(runtime, paper_frame):
    spec = paper_frame("easy_scene", width=96, height=64, tile=8)
    cancel = (ctypes.c_int32 * 1)(1)
    progress = (ctypes.c_int32 * 2)()
    with pytest.raises(RenderCancelled):
        runtime.render(spec, threads=2, progress=progress, cancel=cancel)
    assert progress[0] == 0 and progress[1] == 12 * 8


@pytest.mark.parametrize("threads", [1, 2])
def test_a_flag_set_mid_render_stops_handing_out_tiles(runtime, paper_frame, threads):
    # 640x480 in 4x4 tiles: 19,200 tiles; the flag goes up once the first is done.
    spec = paper_frame("easy_scene", tile=4)
    cancel = (ctypes.c_int32 * 1)()
    progress = (ctypes.c_int32 * 2)()
    started = threading.Event()

    def canceller():
        while progress[0] < 1 and not started.is_set():
            started.wait(0.0005)
        cancel[0] = 1

    t = threading.Thread(target=canceller)
    t.start()
    try:
        with pytest.raises(RenderCancelled):
            runtime.render(spec, threads=threads, progress=progress, cancel=cancel)
    finally:
        started.set()
        t.join()
    total = progress[1]
    assert total == 160 * 120
    assert 1 <= progress[0] < total // 2  # it stopped, long before the end
