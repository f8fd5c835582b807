"""Full renders of paper scenes against the paper's reference images, with the seed
check's thresholds (PSNR >= 38 dB, <= 1% of pixels off by more than 8/255, mean <= 0.5)."""
import numpy as np
import pytest

from paths import seed_reference, seed_scene
from sdfc import image_io
from sdfc.api import render_scene
from sdfc.language import load


def score(img8, ref8):
    d = np.abs(img8.astype(np.int32) - ref8.astype(np.int32))
    mse = float(np.mean(d.astype(np.float64) ** 2))
    psnr = float("inf") if mse == 0 else 10 * np.log10(255.0**2 / mse)
    return psnr, float(np.mean(d.max(axis=2) > 8)), float(d.mean())


@pytest.mark.parametrize("name", ["sphere_scene", "easy_scene", "example_scene0", "room_scene_no_reflections"])
def test_matches_paper_reference(name):
    scene = load(str(seed_scene(name)))
    ref = image_io.read_image(str(seed_reference(name)))
    res = render_scene(scene, threads=2)
    assert res.rgb.shape == (480, 640, 3) and res.rgb.dtype == np.float32
    assert np.all(np.isfinite(res.rgb))
    psnr, bad8, mean = score(image_io.quantize(res.rgb), ref)
    assert psnr >= 38.0 and bad8 <= 0.01 and mean <= 0.5, (psnr, bad8, mean)


def test_python_api_renders_array():
    import sdfc

    scene = sdfc.load(str(seed_scene("sphere_scene")))
    rgb = sdfc.render(scene, width=64, height=48, samples=1, threads=1)
    assert rgb.shape == (48, 64, 3) and rgb.dtype == np.float32
    assert rgb.max() > 0.1  # the sphere is lit
