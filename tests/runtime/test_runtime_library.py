"""The Python binding's own behaviour: loading once, the paper's 8-bit quantization."""
from __future__ import annotations

import numpy as np

from sdfc.runtime.library import Runtime, grid_offsets, to_rgb8


def test_runtime_is_loaded_once():
    assert Runtime.load() is Runtime.load()


def test_to_rgb8_truncates_like_the_paper():
    v = np.float32([-1.0, 0.0, 0.5, 0.999, 1.0, 2.0, np.nan, 1.0 / 255.0, np.inf])
    assert to_rgb8(v).tolist() == [0, 0, 127, 254, 255, 255, 0, 1, 255]
    assert to_rgb8(np.zeros((2, 3, 3), np.float32)).dtype == np.uint8


def test_grid_offsets_are_the_papers_grid():
    assert grid_offsets(2) == ([0.0, 1.0, 0.0, 1.0], [0.0, 0.0, 1.0, 1.0])
    assert grid_offsets(1) == ([0.0], [0.0])
