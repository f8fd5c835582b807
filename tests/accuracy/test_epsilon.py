"""Shrinking the hit threshold never makes the image worse, and the sweep's own
machinery (references, error, Pareto front) behaves on a small scene."""
import math

import numpy as np
import pytest

from accuracy_scenes import small_scene
from sdfc import accuracy as A
from sdfc.api import render_scene

EPSILONS = (3e-2, 1e-2, 1e-3, 1e-4, 1e-5)


@pytest.fixture(scope="module")
def scene():
    return small_scene(width=64, height=48, samples=1)


@pytest.fixture(scope="module")
def matched(scene):
    return A.render_matched_reference(scene, threads=2)


def test_error_does_not_grow_as_epsilon_shrinks(scene, matched):
    psnr = [A.image_error(render_scene(scene.with_settings(hit_epsilon=eps), threads=2).rgb, matched).psnr
            for eps in EPSILONS]
    # 0.25 dB of slack: at converged thresholds f32 rounding moves single pixels.
    for coarse, fine, a, b in zip(EPSILONS, EPSILONS[1:], psnr, psnr[1:]):
        assert b >= a - 0.25, f"PSNR fell from {a:.2f} dB at {coarse:g} to {b:.2f} dB at {fine:g}: {psnr}"
    assert psnr[-1] > psnr[0] + 10.0, psnr


def test_matched_reference_is_converged(scene, matched):
    """The reference does not move when its own thresholds shrink further."""
    finer = A.matched_scene(scene).with_settings(hit_epsilon=A.TRUTH["hit_epsilon"] / 10)
    assert A.image_error(render_scene(finer, threads=2).rgb, matched).psnr > 60.0


def test_truth_is_the_box_filter_of_the_matched_reference():
    """8 x 8 midpoint truth against 8 x 8 rotated-grid matched reference: two estimates of
    the same pixel integral, so they agree far better than either does with 1 sample."""
    sc = small_scene(width=32, height=24, samples=8, pattern="rotated")
    truth = A.render_truth(sc, threads=2)
    other = A.render_matched_reference(sc, threads=2)
    one = A.render_matched_reference(sc.with_settings(samples=1), threads=2)
    assert A.image_error(other, truth).psnr > A.image_error(one, truth).psnr + 6.0


def test_image_error_measures():
    ref = np.zeros((2, 2, 3), np.float32)
    img = ref.copy()
    img[0, 0, 1] = 0.5
    img[1, 1] = 2.0  # clipped to 1: what is displayed
    e = A.image_error(img, ref)
    assert e.max_abs == 1.0 and e.share_off == 0.5
    assert math.isclose(e.psnr, 10 * math.log10(12 / (0.25 + 3)))
    assert A.image_error(ref, ref).psnr == math.inf


def test_pareto_front():
    pts = [(1.0, 20.0), (2.0, 19.0), (2.0, 25.0), (3.0, 25.0), (4.0, 30.0)]
    assert A.pareto_front(pts) == [0, 2, 4]
