"""Sub-pixel sample positions, in the runtime's units: offsets in [0, samples) per axis.

``grid`` is the paper's pattern (integer offsets, no half-pixel shift), so sample (a, b)
of pixel (i, j) sits at u = N i + a, v = N j + b. ``rotated`` is the grid turned by
atan(1/2) about the pixel centre (each row and column of the N x N grid then covers a
distinct sub-row), and ``random`` is stratified jitter from a fixed seed: both images
stay deterministic.
"""
from __future__ import annotations

import math


def sample_offsets(samples: int, pattern: str):
    n = samples
    if pattern == "grid":
        pts = [(float(a), float(b)) for b in range(n) for a in range(n)]
    elif pattern == "rotated":
        ang = math.atan(0.5)
        c, s = math.cos(ang), math.sin(ang)
        pts = []
        for b in range(n):
            for a in range(n):
                x, y = (a + 0.5) / n - 0.5, (b + 0.5) / n - 0.5
                rx, ry = c * x - s * y, s * x + c * y
                pts.append((((rx + 0.5) % 1.0) * n, ((ry + 0.5) % 1.0) * n))
    elif pattern == "random":
        import random  # only for this pattern: a start-up import otherwise

        rng = random.Random(0x5DFC)
        pts = [(a + rng.random(), b + rng.random()) for b in range(n) for a in range(n)]
    else:
        raise ValueError(pattern)
    return [p[0] for p in pts], [p[1] for p in pts]
